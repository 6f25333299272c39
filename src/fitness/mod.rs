//! The paper's path fitness (section 2.2, Eqs. 2-14; where the paper leaves
//! a detail open, the reading taken is stated at the term): F = w1*f_len +
//! w2*f_safe + w3*f_smooth + P_loop over the m samples of the B-spline, plus
//! the d_min repair of control points.
//!
//! Evaluation works in passes over the m samples held in arrays of the
//! caller's workspace (no allocation, nothing cleared): build them from
//! the precomputed spline basis, look up the ground, add the terrain and
//! obstacle penalties (each obstacle only to the runs of samples whose
//! bounding box its reach touches), then segment lengths, turn cosines
//! and angles. Short independent passes keep the processor busy where
//! one pass per sample would wait on its own chain of lookups; each sum runs
//! over the samples in order in two alternating accumulators (`PairSum`),
//! so the result equals a one-pass evaluation that sums the same way, bit
//! for bit (a test checks this).
//!
//! The parts: this file holds the problem ([`PathProblem`]: decision
//! vector, bounds, d_min repair) and the paper's weights; `safety.rs` the
//! per-sample safety terms (Eqs. 4-10) and the obstacle culling by runs
//! of samples; `passes.rs` the staged evaluation, its early stop against
//! a bound and its AVX2 build.
//!
//! ```
//! use dhole::optim::Problem as _;
//!
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper.toml");
//! let cfg = dhole::config::load(std::path::Path::new(path)).unwrap();
//! let site = dhole::plan::Site::new(&cfg).unwrap();
//! let problem = site.problem(&cfg);
//!
//! // The free control points evenly spaced on the straight line.
//! let n = cfg.planner.control_points;
//! let x: Vec<f64> = (1..=n)
//!     .flat_map(|k| {
//!         let t = k as f64 / (n + 1) as f64;
//!         (0..3).map(move |i| cfg.start[i] + t * (cfg.goal[i] - cfg.start[i]))
//!     })
//!     .collect();
//! assert_eq!(x.len(), problem.dim());
//!
//! let terms = problem.terms(&x);
//! assert!(terms.total.is_finite());
//! // A straight path is no loop, has no turns and is D long.
//! assert_eq!(terms.loop_penalty, 0.0);
//! assert!(terms.smoothness < 1e-6);
//! assert!((terms.length - cfg.straight_line()).abs() < 1e-6 * terms.length);
//! // F is the weighted sum of the terms (Eq. 2).
//! let w = cfg.planner.weights;
//! let sum = w[0] * terms.length + w[1] * terms.safety + w[2] * terms.smoothness;
//! assert!((terms.total - sum).abs() <= 1e-9 * terms.total);
//! // `cost` is the same number.
//! assert_eq!(problem.cost(&x), terms.total);
//! ```

mod passes;
mod safety;
#[cfg(test)]
mod tests;

use crate::config::MissionConfig;
use crate::optim::{Problem, Workspace};
use crate::path::SampleTable;
use crate::terrain::{Cylinder, Surface};
use safety::Obstacle;

/// Eq. 4: weight of the squared shortfall below h_safe.
const W_LOW: f64 = 500.0;
/// Eq. 5: weight of the squared shortfall below 1.2 h_safe.
const W_MARGIN: f64 = 10.0;
/// Eq. 6: weight of the squared excess above terrain + 1.5 h_safe.
const W_HIGH: f64 = 20.0;
/// Eq. 7: weight of the squared shortfall below an obstacle's top + h_safe.
const W_COLLIDE: f64 = 1500.0;
/// Eq. 8: weight of flying over an obstacle near its axis.
const W_OVER: f64 = 100.0;
/// Eq. 9: weight of passing within the proximity band of a cylinder.
const W_NEAR: f64 = 50.0;
/// Eq. 10: penalty for a sample outside the map.
const P_BOUNDARY: f64 = 10_000.0;
/// Eq. 13: scale of the squared turn angle.
const W_TURN: f64 = 50.0;
/// Eq. 14: scale of the loop penalty.
const W_LOOP: f64 = 1000.0;
/// Eq. 14: turns above 120 degrees count towards a loop: cos(120 deg) = -0.5.
const COS_SHARP_TURN: f64 = -0.5;
/// Eq. 14: a loop when more than this share of the points turn sharply.
const SHARP_TURN_SHARE: f64 = 0.1;

/// The fitness and each of its terms (unweighted; `total` applies the weights).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FitnessTerms {
    /// F (Eq. 2).
    pub total: f64,
    /// f_len: path length over the samples, metres (Eq. 3).
    pub length: f64,
    /// f_safe: mean safety penalty per sample (Eq. 10).
    pub safety: f64,
    /// f_smooth: mean of 50 theta^2 over interior samples (Eq. 13).
    pub smoothness: f64,
    /// P_loop (Eq. 14), added unweighted.
    pub loop_penalty: f64,
}

/// Fixed parameters of the fitness.
#[derive(Debug, Clone)]
pub struct FitnessParams {
    /// w1, w2, w3.
    pub weights: [f64; 3],
    /// h_safe, metres.
    pub h_safe: f64,
    /// Proximity band width of Eq. 9, metres.
    pub band: f64,
    /// R_max of Eq. 14.
    pub(crate) r_max: f64,
    /// d_min between adjacent control points, metres.
    pub d_min: f64,
    /// Map extent [x, y], metres.
    pub size: [f64; 2],
}

impl FitnessParams {
    /// The parameters a mission file sets.
    pub fn from_config(cfg: &MissionConfig) -> FitnessParams {
        let p = &cfg.planner;
        FitnessParams {
            weights: p.weights,
            h_safe: p.h_safe,
            band: p.obstacle_band,
            r_max: p.r_max,
            d_min: p.d_min,
            size: [cfg.map.size_x, cfg.map.size_y],
        }
    }
}

/// The path-planning problem: decision vector = n_c free control points
/// (x, y, z each), start and goal fixed.
pub struct PathProblem<S> {
    surface: S,
    obstacles: Vec<Obstacle>,
    /// 1 / band (infinite without a band; Eq. 9 then never applies).
    per_band: f64,
    params: FitnessParams,
    start: [f64; 3],
    goal: [f64; 3],
    n_free: usize,
    table: SampleTable,
    straight: f64,
    /// Whether partial sums bound the fitness from below (no negative weight).
    can_stop_early: bool,
    /// Whether evaluations run the AVX2 build of the passes (the CPU has
    /// it; see [`PathProblem::terms_below`]).
    #[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    avx2: bool,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// The mission's geofence, when it has one.
    fence: Option<crate::mission::fence::penalty::FencePenalty>,
}

impl<S: Surface> PathProblem<S> {
    /// Build the problem. `samples` = m; `z_bounds` = altitude search range.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        surface: S,
        obstacles: &[Cylinder],
        params: FitnessParams,
        start: [f64; 3],
        goal: [f64; 3],
        n_free: usize,
        samples: usize,
        z_bounds: [f64; 2],
    ) -> Self {
        let lower: Vec<f64> = (0..n_free).flat_map(|_| [0.0, 0.0, z_bounds[0]]).collect();
        let upper: Vec<f64> = (0..n_free)
            .flat_map(|_| [params.size[0], params.size[1], z_bounds[1]])
            .collect();
        let straight = dist(start, goal);
        PathProblem {
            obstacles: obstacles
                .iter()
                .map(|c| Obstacle::new(c, &params))
                .collect(),
            per_band: 1.0 / params.band,
            surface,
            start,
            goal,
            n_free,
            table: SampleTable::new(n_free + 2, samples),
            straight,
            can_stop_early: params.weights.iter().all(|w| *w >= 0.0),
            avx2: crate::util::cpu::avx2(),
            lower,
            upper,
            params,
            fence: None,
        }
    }

    /// The problem with a geofence the whole curve must keep to.
    pub(crate) fn with_fence(
        mut self,
        fence: Option<crate::mission::fence::penalty::FencePenalty>,
    ) -> Self {
        self.fence = fence;
        self
    }

    /// From a mission file and a surface (grid or analytic).
    pub fn from_config(cfg: &MissionConfig, surface: S, obstacles: &[Cylinder]) -> Self {
        let p = &cfg.planner;
        PathProblem::new(
            surface,
            obstacles,
            FitnessParams::from_config(cfg),
            cfg.start,
            cfg.goal,
            p.control_points,
            p.samples,
            [cfg.map.z_min, cfg.map.z_max],
        )
        .with_fence(cfg.fence_penalty())
    }

    /// The surface heights are read from.
    pub fn surface(&self) -> &S {
        &self.surface
    }

    /// Fitness parameters.
    pub fn params(&self) -> &FitnessParams {
        &self.params
    }

    /// Write [start, C1..Cnc, goal] for x into `buf` (exactly n_c + 2 long).
    #[inline(always)]
    fn fill_polygon<'b>(&self, x: &[f64], buf: &'b mut [[f64; 3]]) -> &'b [[f64; 3]] {
        let n = buf.len();
        buf[0] = self.start;
        for (c, v) in buf[1..n - 1].iter_mut().zip(x.chunks_exact(3)) {
            *c = [v[0], v[1], v[2]];
        }
        buf[n - 1] = self.goal;
        buf
    }

    /// The full polygon [start, C1..Cnc, goal] for x.
    pub fn polygon(&self, x: &[f64]) -> Vec<[f64; 3]> {
        let mut poly = vec![self.start];
        poly.extend(x.chunks_exact(3).map(|v| [v[0], v[1], v[2]]));
        poly.push(self.goal);
        poly
    }

    /// The m path samples for x (allocates; not for the hot loop).
    pub fn samples(&self, x: &[f64]) -> Vec<[f64; 3]> {
        let poly = self.polygon(x);
        (0..self.table.len())
            .map(|i| self.table.point(i, &poly))
            .collect()
    }
}

impl<S: Surface> Problem for PathProblem<S> {
    fn dim(&self) -> usize {
        3 * self.n_free
    }

    fn lower(&self) -> &[f64] {
        &self.lower
    }

    fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// d_min repair: walk [start, C1..Cnc, goal] from the start, stretching
    /// each free point along its link to d_min from its predecessor; the last
    /// free point is then pushed to d_min away from the fixed goal.
    fn repair(&self, x: &mut [f64]) {
        let d_min = self.params.d_min;
        if d_min <= 0.0 {
            return;
        }
        let mut prev = self.start;
        for c in x.chunks_exact_mut(3).take(self.n_free) {
            let s = stretch(prev, [c[0], c[1], c[2]], d_min, self.goal);
            c.copy_from_slice(&s);
            prev = s;
        }
        if let Some(c) = x[..3 * self.n_free].chunks_exact_mut(3).next_back() {
            let s = stretch(self.goal, [c[0], c[1], c[2]], d_min, self.start);
            c.copy_from_slice(&s);
        }
        // Stretching can leave the box; the box wins (it is the search
        // space). `f64::clamp`'s two tests, without its check of the box
        // or a bounds check per coordinate, and stored whether or not
        // they change anything, so that the loop vectorises (a store only
        // where a test holds does not).
        let bounds = self.lower.iter().zip(&self.upper);
        for (v, (&lo, &hi)) in x.iter_mut().zip(bounds) {
            let above = if *v < lo { lo } else { *v };
            *v = if above > hi { hi } else { above };
        }
    }

    fn cost(&self, x: &[f64]) -> f64 {
        self.terms(x).total
    }

    fn cost_below(&self, x: &[f64], bound: f64) -> f64 {
        self.cost_below_in(x, bound, &mut Workspace::default())
    }

    fn cost_below_in(&self, x: &[f64], bound: f64, work: &mut Workspace) -> f64 {
        self.terms_below(x, bound, work).total
    }
}

/// `c` moved along the line from `anchor` to exactly `d_min` away when it
/// is closer; a point on top of the anchor moves towards `toward`.
fn stretch(anchor: [f64; 3], c: [f64; 3], d_min: f64, toward: [f64; 3]) -> [f64; 3] {
    let d2 = dist2(anchor, c);
    if apart(d2, d_min) {
        return c;
    }
    let d = d2.sqrt();
    let (dir, n) = if d > 1e-12 {
        ([c[0] - anchor[0], c[1] - anchor[1], c[2] - anchor[2]], d)
    } else {
        let v = [
            toward[0] - anchor[0],
            toward[1] - anchor[1],
            toward[2] - anchor[2],
        ];
        (v, dist(anchor, toward).max(1e-12))
    };
    [
        anchor[0] + dir[0] / n * d_min,
        anchor[1] + dir[1] / n * d_min,
        anchor[2] + dir[2] / n * d_min,
    ]
}

/// `d2.sqrt() >= d_min`, told by the square alone when it is over: most
/// points of a repair are well beyond d_min, and the square spares them
/// the latency of the root. A d2 above d_min^2 as rounded is above the
/// exact square too (at least the next number after it when it rounded
/// down), so its correctly rounded root is at least d_min.
#[inline]
fn apart(d2: f64, d_min: f64) -> bool {
    d2 > d_min * d_min || d2.sqrt() >= d_min
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    dist2(a, b).sqrt()
}

fn dist2(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}
