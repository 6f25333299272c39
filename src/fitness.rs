//! The paper's path fitness (section 2.2, Eqs. 2-14, as fixed by the reading
//! notes): F = w1*f_len + w2*f_safe + w3*f_smooth + P_loop over the m samples
//! of the B-spline, plus the d_min repair of control points.
//!
//! Evaluation works in passes over the m samples held in arrays of the
//! caller's workspace (no allocation, nothing cleared): build them from
//! the precomputed spline basis, look up the ground, add the terrain and
//! obstacle penalties (each obstacle only to the runs of samples whose
//! bounding box its reach touches), then segment lengths, turn cosines
//! and angles. Short independent passes keep the processor busy where
//! one pass per sample waited on its own chain of lookups; each sum runs
//! over the samples in order in two alternating accumulators (`PairSum`),
//! so the result equals a one-pass evaluation that sums the same way, bit
//! for bit (a test checks this).

use crate::config::MissionConfig;
use crate::optim::{Problem, Workspace};
use crate::path::SampleTable;
use crate::terrain::{Cylinder, Surface};
use crate::util::fastmath::{at_least, at_most};
use std::hint::select_unpredictable;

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

/// Samples whose terrain penalties are added up before the next check
/// against the bound (even, for [`PairSum`]). Of runs of 8 to 64, 32
/// took the fewest instructions over the four optimizers with a bound:
/// shorter runs check too often, longer ones stop too late.
const CHUNK: usize = 32;
/// Samples whose bounding box is checked against each obstacle's reach.
/// Of 8, 12, 16 and 32, 16 took the fewest instructions over IDOA, GA,
/// ACO_R and PSO runs together (12 was within 1 % of it for each),
/// with RUN_GROUP such that the paper's 100 samples are one group.
const OBSTACLE_RUN: usize = 16;
/// Runs of samples each obstacle is checked against at once (at most 32,
/// the bits of the mask of runs it touches).
const RUN_GROUP: usize = 8;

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
    pub r_max: f64,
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
    fence: Option<crate::mission::fence_penalty::FencePenalty>,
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
    pub fn with_fence(
        mut self,
        fence: Option<crate::mission::fence_penalty::FencePenalty>,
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
        .with_fence(crate::mission::fence_penalty::for_config(cfg))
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

    /// Safety penalty of one sample: Eqs. 4-9 and the boundary penalty.
    pub fn point_penalty(&self, p: [f64; 3]) -> f64 {
        let ground = self.surface.height(p[0], p[1]);
        self.add_obstacle_penalties(p, self.terrain_penalty(p, ground))
    }

    /// Eqs. 4-6 for a sample above ground at `ground` metres, plus the
    /// boundary penalty. Written without branches: which of Eqs. 4-6
    /// applies changes from sample to sample (branches would be
    /// mispredicted); at most one of `low` and `margin` is non-zero, and the
    /// zero terms leave the sum bit for bit what the branches give.
    #[inline(always)]
    fn terrain_penalty(&self, [x, y, z]: [f64; 3], ground: f64) -> f64 {
        let hs = self.params.h_safe;
        let delta = z - ground;
        let low = at_least(hs - delta, 0.0);
        let margin = select_unpredictable(delta >= hs, at_least(1.2 * hs - delta, 0.0), 0.0);
        let excess = at_least(delta - 1.5 * hs, 0.0);
        let mut pen = W_LOW * low * low + W_MARGIN * margin * margin;
        pen += W_HIGH * excess * excess;
        let [sx, sy] = self.params.size;
        let inside = (x >= 0.0) & (x <= sx) & (y >= 0.0) & (y <= sy);
        pen += select_unpredictable(inside, 0.0, P_BOUNDARY);
        pen
    }

    /// `pen` plus Eqs. 7-9 for each obstacle in turn.
    #[inline(always)]
    fn add_obstacle_penalties(&self, p: [f64; 3], pen: f64) -> f64 {
        self.obstacles
            .iter()
            .fold(pen, |sum, o| sum + self.obstacle_penalty(o, p))
    }

    /// Eqs. 7-9 added to `pen[i]` for every sample, as
    /// [`PathProblem::add_obstacle_penalties`] adds them, a run of samples
    /// at a time: an obstacle whose reach misses the run's bounding box
    /// is skipped (its terms are all zero there), and the rest run over
    /// the run's samples in a loop without branches, which vectorises.
    /// Each obstacle is tested against the boxes of up to [`RUN_GROUP`]
    /// runs at once (straight-line code over the runs, which vectorises,
    /// then a loop over the runs it touches). Each sample still takes the
    /// obstacles' penalties in obstacle order, so the sums are the same.
    ///
    /// The skip is exact in floating point: rounding is monotone, so no
    /// sample's squared distance is below the box's.
    #[inline(always)]
    fn add_obstacle_runs(&self, [xs, ys, zs]: [&[f64]; 3], pen: &mut [f64]) {
        let group_len = RUN_GROUP * OBSTACLE_RUN;
        for start in (0..xs.len()).step_by(group_len) {
            let end = (start + group_len).min(xs.len());
            // Run r's box [x0, x1] x [y0, y1]; runs past the end stay empty.
            let mut boxes = [[0.0; RUN_GROUP]; 4];
            let mut valid = 0u32;
            for (r, run) in runs(end - start, OBSTACLE_RUN).enumerate() {
                let run = start + run.start..start + run.end;
                (boxes[0][r], boxes[1][r]) = extent(&xs[run.clone()]);
                (boxes[2][r], boxes[3][r]) = extent(&ys[run]);
                valid |= 1 << r;
            }
            let [x0, x1, y0, y1] = &boxes;
            for o in &self.obstacles {
                let mut touched = 0u32;
                for r in 0..RUN_GROUP {
                    let ex = at_least(at_least(x0[r] - o.x, o.x - x1[r]), 0.0);
                    let ey = at_least(at_least(y0[r] - o.y, o.y - y1[r]), 0.0);
                    // Not `<=`: a run with a NaN coordinate is not skipped,
                    // so its penalties are NaN, as the one-sample form's.
                    let beyond = ex * ex + ey * ey > o.reach2;
                    touched |= u32::from(!beyond) << r;
                }
                touched &= valid;
                while touched != 0 {
                    let from = start + OBSTACLE_RUN * touched.trailing_zeros() as usize;
                    touched &= touched - 1;
                    for i in from..(from + OBSTACLE_RUN).min(end) {
                        pen[i] += self.obstacle_penalty(o, [xs[i], ys[i], zs[i]]);
                    }
                }
            }
        }
    }

    /// Eqs. 7-9 for one obstacle (zero beyond its reach, radius + band).
    #[inline(always)]
    fn obstacle_penalty(&self, o: &Obstacle, [x, y, z]: [f64; 3]) -> f64 {
        let (dx, dy) = (x - o.x, y - o.y);
        let d2 = dx * dx + dy * dy;
        let d = d2.sqrt();
        // All three terms, then the one that applies, without branches:
        // which one applies (and whether any does) changes from sample to
        // sample on paths that cross obstacles, and mispredicted branches
        // cost more than the arithmetic.
        let collide = W_COLLIDE * (o.top - z) * (o.top - z);
        let s = 1.0 - d * o.per_radius;
        let over = W_OVER * s * s;
        let s = 1.0 - (d - o.radius) * self.per_band;
        let near = W_NEAR * s * s;
        let above = select_unpredictable(z < o.top, collide, over);
        let beside = select_unpredictable(self.params.band > 0.0, near, 0.0);
        let pen = select_unpredictable(d < o.radius, above, beside);
        select_unpredictable(d2 > o.reach2, 0.0, pen)
    }

    /// The fitness of x and each of its terms (x as given: no repair). It
    /// makes scratch of its own; evaluations in a loop use
    /// [`Problem::cost_below_in`] with a kept [`Workspace`].
    pub fn terms(&self, x: &[f64]) -> FitnessTerms {
        self.terms_below(x, f64::INFINITY, &mut Workspace::default())
    }

    /// The terms of x, or, as soon as its fitness is sure to reach `bound`,
    /// the terms known by then with the rest at their least (`total` is
    /// then a lower bound of the fitness, no less than `bound`). An
    /// infinite bound never stops early.
    ///
    /// Where the CPU has AVX2 this runs the AVX2 build of the passes over
    /// the samples, four lanes at a time instead of two. The operations
    /// and their order are the same (Rust never fuses a multiply and an
    /// add, or reorders a sum, on its own), so the result is the same to
    /// the bit; a test compares the two builds.
    fn terms_below(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FitnessTerms {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is true only when the CPU reported AVX2
            // (`cpu::avx2`), the one feature the call needs.
            return unsafe { self.terms_below_avx2(x, bound, work) };
        }
        self.terms_below_baseline(x, bound, work)
    }

    /// [`PathProblem::terms_in`] for the x86-64 baseline, a function of its
    /// own as the AVX2 build is (inlined beside that build's call, a run
    /// took 1.5 % more instructions).
    #[inline(never)]
    fn terms_below_baseline(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FitnessTerms {
        self.terms_in(x, bound, work)
    }

    /// [`PathProblem::terms_in`] compiled with AVX2. Everything it calls
    /// is inlined into it, the split of the workspace too: the passes
    /// need to see that their arrays are all m long, or every index is
    /// checked again.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn terms_below_avx2(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FitnessTerms {
        self.terms_in(x, bound, work)
    }

    /// [`PathProblem::terms_below`] in whichever build calls it.
    #[inline(always)]
    fn terms_in(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FitnessTerms {
        let m = self.table.len();
        let corners = 3 * (self.n_free + 2);
        let (poly, rest) = work.scratch(corners + 5 * m).split_at_mut(corners);
        let poly = self.fill_polygon(x, poly.as_chunks_mut().0);
        let bound = if self.can_stop_early {
            bound
        } else {
            f64::INFINITY
        };
        let (xs, rest) = rest.split_at_mut(m);
        let (ys, rest) = rest.split_at_mut(m);
        let (zs, rest) = rest.split_at_mut(m);
        let (a, b) = rest.split_at_mut(m);
        match self.terms_over(poly, [xs, ys, zs, a, b], bound) {
            Ok(terms) | Err(terms) => terms,
        }
    }

    /// The terms over the control polygon `poly`, with five m-long scratch
    /// arrays [x, y, z, a, b]. Each pass runs over all samples before the
    /// next and does one short thing, so the work on neighbouring samples
    /// overlaps (a single pass was bound by the latency of its chain of
    /// lookups), and every sum is a [`PairSum`] in sample order: the
    /// result is bit for bit that of a single pass summing the same way.
    ///
    /// With a bound, the first run of samples and a floor for the length
    /// ([`PathProblem::least_length`]), then the length, then the terrain
    /// penalties as they are added up, then the obstacle penalties give
    /// lower bounds of the fitness (the terms still to come are never
    /// negative); once one reaches `bound` the rest is not computed, and
    /// Err holds that bound. (Checking the turns a run
    /// at a time too saved nothing: few paths that get that far are sure to
    /// lose before the end.)
    #[inline(always)]
    fn terms_over(
        &self,
        poly: &[[f64; 3]],
        [xs, ys, zs, a, b]: [&mut [f64]; 5],
        bound: f64,
    ) -> Result<FitnessTerms, FitnessTerms> {
        let m = xs.len();
        let stop = |sums: Sums| {
            if bound < f64::INFINITY {
                let least = self.lower_bound(m, sums);
                if least.total >= bound {
                    return Err(least);
                }
            }
            Ok(())
        };
        let mut sums = Sums {
            length: 0.0,
            safety: 0.0,
            turn_sum: 0.0,
            sharp: 0,
        };
        let mut safety = PairSum::default();
        // a: ground height, then the safety penalty, per sample, a run of
        // samples at a time so that a path sure to lose stops early.
        let chunk = if bound < f64::INFINITY {
            CHUNK
        } else {
            m.max(1)
        };
        // With a bound, the first run of samples comes first, with a
        // floor for the length: many moves are sure to lose by then, and
        // need neither the rest of the curve nor its lengths.
        let head = if bound < f64::INFINITY && m > chunk {
            self.table
                .points_in(poly, [&mut *xs, &mut *ys, &mut *zs], 0..chunk);
            segment_lengths([xs, ys, zs], b, 1..chunk);
            sums.length = self.least_length([xs, ys, zs], b, poly, chunk);
            safety = self.terrain_run([xs, ys, zs], a, 0..chunk, safety);
            sums.safety = safety.total();
            stop(sums)?;
            chunk
        } else {
            0
        };
        self.table
            .points_in(poly, [&mut *xs, &mut *ys, &mut *zs], head..m);
        // b[i]: length of the segment from sample i - 1 to sample i.
        segment_lengths([xs, ys, zs], b, head.max(1)..m);
        sums.length = PairSum::of(b.get(1..).unwrap_or_default());
        stop(sums)?;
        for run in runs(m - head, chunk).map(|r| r.start + head..r.end + head) {
            safety = self.terrain_run([xs, ys, zs], a, run, safety);
            if bound < f64::INFINITY {
                sums.safety = safety.total();
                stop(sums)?;
            }
        }
        self.add_obstacle_runs([&*xs, &*ys, &*zs], a);
        if let Some(fence) = &self.fence {
            fence.add_to([&*xs, &*ys], a);
        }
        sums.safety = PairSum::of(a);
        stop(sums)?;
        // a[i]: cosine of the turn at sample i - 1 (Eq. 12), from the
        // steps into and out of it, the same differences the lengths were
        // taken from (worked out again: cheaper than keeping them); NaN
        // where a segment has zero length (no direction: contributes
        // nothing).
        for i in 2..m {
            let (x0, x1) = (xs[i - 1] - xs[i - 2], xs[i] - xs[i - 1]);
            let (y0, y1) = (ys[i - 1] - ys[i - 2], ys[i] - ys[i - 1]);
            let (z0, z1) = (zs[i - 1] - zs[i - 2], zs[i] - zs[i - 1]);
            let dot = x0 * x1 + y0 * y1 + z0 * z1;
            let cos = (dot / (b[i - 1] * b[i])).clamp(-1.0, 1.0);
            a[i] = if b[i - 1] > 0.0 && b[i] > 0.0 {
                cos
            } else {
                f64::NAN
            };
        }
        // b[i]: 50 theta^2 of the turn where it is under 60 degrees (the
        // common case, in a loop without branches that vectorises), then
        // the general acos for the rest; zero where there is no turn.
        let mut wide = false;
        for i in 2..m {
            let cos = a[i];
            let theta = crate::util::fastmath::acos_upper(cos);
            let upper = (0.5..1.0).contains(&cos);
            b[i] = select_unpredictable(upper, W_TURN * theta * theta, 0.0);
            sums.sharp += usize::from(cos < COS_SHARP_TURN);
            wide |= cos < 0.5;
        }
        // Most paths have no turn of 60 degrees or more: the test above
        // rides along in the vector loop and spares them this one.
        if wide {
            for i in 2..m {
                if a[i] < 0.5 {
                    let theta = crate::util::fastmath::acos(a[i]);
                    b[i] = W_TURN * theta * theta;
                }
            }
        }
        sums.turn_sum = PairSum::of(b.get(2..).unwrap_or_default());
        Ok(self.combine(m, sums))
    }

    /// The terrain penalties of samples `run` into `a` (ground heights
    /// first), and `safety` with them added.
    #[inline(always)]
    fn terrain_run(
        &self,
        [xs, ys, zs]: [&[f64]; 3],
        a: &mut [f64],
        run: std::ops::Range<usize>,
        safety: PairSum,
    ) -> PairSum {
        self.surface
            .heights(&xs[run.clone()], &ys[run.clone()], &mut a[run.clone()]);
        // Zipped: indexed, this loop took twice the instructions once the
        // obstacle pass tested runs in groups.
        let points = xs[run.clone()]
            .iter()
            .zip(&ys[run.clone()])
            .zip(&zs[run.clone()]);
        for (a, ((&x, &y), &z)) in a[run.clone()].iter_mut().zip(points) {
            *a = self.terrain_penalty([x, y, z], *a);
        }
        safety.add(&a[run])
    }

    /// A floor for the path length when only samples 0..k are known
    /// (b[1..k] their segment lengths): those segments, then a straight
    /// line from sample k - 1 to the last sample (worked out alone). The
    /// curve through the samples between is no shorter; the margin covers
    /// the rounding of this sum and of the whole one (a sum of n rounded
    /// lengths is within about (n + 3) epsilon of the exact sum), with
    /// room to spare.
    #[inline(always)]
    fn least_length(
        &self,
        [xs, ys, zs]: [&[f64]; 3],
        b: &[f64],
        poly: &[[f64; 3]],
        k: usize,
    ) -> f64 {
        let last = self.table.point(xs.len() - 1, poly);
        let rest = dist([xs[k - 1], ys[k - 1], zs[k - 1]], last);
        let margin = 4.0 * (xs.len() + 8) as f64 * f64::EPSILON;
        (PairSum::of(&b[1..k]) + rest) * (1.0 - margin)
    }

    /// A lower bound of the fitness from sums over part of the samples (no
    /// larger than the whole ones): [`PathProblem::combine`] with the loop
    /// penalty at its least while the turns may still make the path a
    /// loop. Every operation is monotone in the sums, so the bound holds
    /// in floating point too.
    #[inline(always)]
    fn lower_bound(&self, m: usize, sums: Sums) -> FitnessTerms {
        let sure = self.combine(m, sums);
        if sure.loop_penalty != 0.0 {
            return sure;
        }
        // A loop still to come is penalised by the stretch, which is
        // negative when rounding makes the path shorter than the straight
        // line.
        let least = at_most(W_LOOP * (sure.length / self.straight - 1.0), 0.0);
        FitnessTerms {
            total: sure.total + least,
            loop_penalty: least,
            ..sure
        }
    }

    /// Eqs. 2, 10, 13 and 14 from the sums over m samples.
    #[inline(always)]
    fn combine(&self, m: usize, sums: Sums) -> FitnessTerms {
        let Sums {
            length,
            safety,
            turn_sum,
            sharp,
        } = sums;
        let safety = safety / m as f64;
        let smoothness = if m > 2 {
            turn_sum / (m - 2) as f64
        } else {
            0.0
        };
        let ratio = length / self.straight;
        let looping = ratio > self.params.r_max || sharp as f64 > SHARP_TURN_SHARE * m as f64;
        let loop_penalty = if looping { W_LOOP * (ratio - 1.0) } else { 0.0 };
        let w = self.params.weights;
        FitnessTerms {
            total: w[0] * length + w[1] * safety + w[2] * smoothness + loop_penalty,
            length,
            safety,
            smoothness,
            loop_penalty,
        }
    }
}

/// A sum over two alternating accumulators (elements 0, 2, 4, ... and 1,
/// 3, 5, ...): half the chain of dependent additions of a sum in order,
/// and the pair of additions is one vector instruction. Adding a sequence
/// run by run, each run but the last of even length, gives the sum of the
/// whole; each accumulator only grows with non-negative terms, so the
/// total of a part is no more than that of the whole.
#[derive(Debug, Clone, Copy, Default)]
struct PairSum {
    even: f64,
    odd: f64,
}

impl PairSum {
    /// The sum of `v`.
    #[inline(always)]
    fn of(v: &[f64]) -> f64 {
        PairSum::default().add(v).total()
    }

    /// With the terms `v` added, `v[0]` in the even accumulator.
    #[inline(always)]
    fn add(self, v: &[f64]) -> PairSum {
        let pairs = v.chunks_exact(2);
        let last = pairs.remainder().first().copied();
        let (mut even, mut odd) = (self.even, self.odd);
        for p in pairs {
            even += p[0];
            odd += p[1];
        }
        if let Some(last) = last {
            even += last;
        }
        PairSum { even, odd }
    }

    #[inline(always)]
    fn total(self) -> f64 {
        self.even + self.odd
    }
}

/// A cylinder with what Eqs. 7-9 need of it worked out once (products by
/// reciprocals instead of divisions on the hot path).
#[derive(Debug, Clone, Copy)]
struct Obstacle {
    x: f64,
    y: f64,
    radius: f64,
    per_radius: f64,
    /// Top plus h_safe, metres.
    top: f64,
    /// Squared reach, (radius + band)^2.
    reach2: f64,
}

impl Obstacle {
    fn new(c: &Cylinder, params: &FitnessParams) -> Obstacle {
        let reach = c.radius + params.band;
        Obstacle {
            x: c.x,
            y: c.y,
            radius: c.radius,
            per_radius: 1.0 / c.radius,
            top: c.height + params.h_safe,
            reach2: reach * reach,
        }
    }
}

/// The sums an evaluation folds over the samples.
#[derive(Clone, Copy)]
struct Sums {
    /// Path length (Eq. 3).
    length: f64,
    /// Safety penalties (Eq. 10, before the mean).
    safety: f64,
    /// 50 theta^2 over the turns (Eq. 13, before the mean).
    turn_sum: f64,
    /// Turns sharper than 120 degrees (Eq. 14).
    sharp: usize,
}

impl<S: Surface + Sync> Problem for PathProblem<S> {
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
        // or a bounds check per coordinate (those were a fifth of the
        // repair's instructions), and stored whether or not they change
        // anything: a store only where a test holds kept the loop from
        // vectorising.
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
/// points of a repair are well beyond d_min, and waiting for the root was
/// most of the repair's time. A d2 above d_min^2 as rounded is above the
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

/// b[i] = the length of the segment from sample i - 1 to sample i, for i
/// in `range` (which starts at 1 or later).
#[inline(always)]
fn segment_lengths([xs, ys, zs]: [&[f64]; 3], b: &mut [f64], range: std::ops::Range<usize>) {
    let (from, to) = (range.start, range.end);
    if from >= to {
        return;
    }
    // Slices of one length, so that the loop needs no index checks and
    // vectorises.
    let b = &mut b[from..to];
    let n = b.len();
    let (x0, x1) = (&xs[from - 1..to - 1], &xs[from..to]);
    let (y0, y1) = (&ys[from - 1..to - 1], &ys[from..to]);
    let (z0, z1) = (&zs[from - 1..to - 1], &zs[from..to]);
    assert!([x0, x1, y0, y1, z0, z1].iter().all(|v| v.len() == n));
    for i in 0..n {
        let (dx, dy, dz) = (x1[i] - x0[i], y1[i] - y0[i], z1[i] - z0[i]);
        b[i] = (dx * dx + dy * dy + dz * dz).sqrt();
    }
}

/// 0..len in consecutive runs of `size` (the last may be shorter).
#[inline(always)]
fn runs(len: usize, size: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    (0..len)
        .step_by(size)
        .map(move |start| start..(start + size).min(len))
}

/// The least and the largest of `v` (not empty).
#[inline(always)]
fn extent(v: &[f64]) -> (f64, f64) {
    v.iter().fold((v[0], v[0]), |(lo, hi), &x| {
        (at_most(x, lo), at_least(x, hi))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Flat ground at height `z0`.
    struct Flat(f64);
    impl Surface for Flat {
        fn height(&self, _x: f64, _y: f64) -> f64 {
            self.0
        }
    }

    fn params() -> FitnessParams {
        FitnessParams {
            weights: [0.3, 0.4, 0.3],
            h_safe: 10.0,
            band: 3.0,
            r_max: 2.0,
            d_min: 5.0,
            size: [100.0, 100.0],
        }
    }

    /// One cylinder at (50, 50), r = 10, top 20 m; flat ground at 0.
    fn problem() -> PathProblem<Flat> {
        let o = [Cylinder {
            x: 50.0,
            y: 50.0,
            radius: 10.0,
            height: 20.0,
        }];
        PathProblem::new(
            Flat(0.0),
            &o,
            params(),
            [10.0, 10.0, 10.0],
            [90.0, 90.0, 10.0],
            2,
            100,
            [0.0, 100.0],
        )
    }

    /// Two free points over flat ground at -3 m with no obstacles.
    fn open_ground(start: [f64; 3], goal: [f64; 3]) -> PathProblem<Flat> {
        PathProblem::new(Flat(-3.0), &[], params(), start, goal, 2, 100, [0.0, 100.0])
    }

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "{a} != {b}");
    }

    #[test]
    fn terrain_terms_eqs_4_5_6() {
        let p = problem();
        // Eq. 4: delta = 4 < h_safe: 500 * 6^2.
        close(p.point_penalty([10.0, 10.0, 4.0]), 18_000.0);
        // Eq. 5: delta = 11 in [10, 12): 10 * 1^2.
        close(p.point_penalty([10.0, 10.0, 11.0]), 10.0);
        // Neither: delta = 13 in [12, 15].
        close(p.point_penalty([10.0, 10.0, 13.0]), 0.0);
        // Eq. 6: delta = 18 > 15: 20 * 3^2.
        close(p.point_penalty([10.0, 10.0, 18.0]), 180.0);
    }

    #[test]
    fn obstacle_terms_eqs_7_8_9_and_boundary() {
        let p = problem();
        // Eq. 7: d = 5 < r, z = 25 < 20 + 10: 1500 * 5^2; terrain term: delta 25 > 15: 20 * 10^2.
        close(p.point_penalty([55.0, 50.0, 25.0]), 37_500.0 + 2_000.0);
        // Eq. 8: d = 5 < r, z = 30 >= 30: 100 * (1 - 0.5)^2; terrain: 20 * 15^2.
        close(p.point_penalty([55.0, 50.0, 30.0]), 25.0 + 4_500.0);
        // Eq. 9: d = 11 in [r, r + 3]: 50 * (1 - 1/3)^2; delta 13: no terrain term.
        close(
            p.point_penalty([61.0, 50.0, 13.0]),
            50.0 * (2.0f64 / 3.0).powi(2),
        );
        // Outside the band: nothing.
        close(p.point_penalty([63.5, 50.0, 13.0]), 0.0);
        // Boundary: x < 0, delta 13.
        close(p.point_penalty([-1.0, 50.0, 13.0]), 10_000.0);
        close(p.point_penalty([50.0, 100.5, 13.0]), 10_000.0);
    }

    #[test]
    fn straight_path_has_length_d_no_turns_no_loop() {
        // Free points on the start-goal line, 13 m above flat ground at -3.
        let p = open_ground([10.0, 10.0, 10.0], [90.0, 90.0, 10.0]);
        let x = [30.0, 30.0, 10.0, 70.0, 70.0, 10.0];
        let t = p.terms(&x);
        let d = 80.0 * 2f64.sqrt();
        close(t.length, d);
        assert!(t.smoothness.abs() < 1e-9);
        close(t.loop_penalty, 0.0);
        close(t.safety, 0.0);
        close(t.total, 0.3 * d);
    }

    #[test]
    fn the_length_floor_never_passes_the_length_of_a_straight_path() {
        // On a straight path the floor from the first samples and a line
        // to the last is the whole length but for rounding: a move that
        // costs less than the bound must still be costed in full.
        use rand::Rng as _;
        let mut draws = crate::optim::rng(3);
        for _ in 0..2000 {
            let mut r = || 100.0 * draws.random::<f64>();
            let (start, goal) = ([r(), r(), r()], [r(), r(), r()]);
            let p = open_ground(start, goal);
            let on_line = |t: f64| (0..3).map(move |k| start[k] + t * (goal[k] - start[k]));
            let x: Vec<f64> = on_line(0.3).chain(on_line(0.6)).collect();
            let f = p.cost(&x);
            let above = f.next_up();
            assert_eq!(p.cost_below(&x, above).to_bits(), f.to_bits(), "{x:?}");
        }
    }

    #[test]
    fn loop_penalty_when_path_is_over_twice_the_straight_line() {
        let p = open_ground([10.0, 50.0, 10.0], [20.0, 50.0, 10.0]);
        // Out to x = 60 and back along the same line: L/D well above 2.
        let x = [60.0, 50.0, 10.0, 60.0, 50.0, 10.0];
        let t = p.terms(&x);
        let samples = p.samples(&x);
        let l: f64 = samples.windows(2).map(|w| dist(w[0], w[1])).sum();
        close(t.length, l);
        assert!(l / 10.0 > 2.0);
        close(t.loop_penalty, 1000.0 * (l / 10.0 - 1.0));
        // A path only a little longer than D is not a loop.
        let x = [13.0, 51.0, 10.0, 17.0, 51.0, 10.0];
        assert_eq!(p.terms(&x).loop_penalty, 0.0);
    }

    #[test]
    fn smoothness_is_mean_of_50_theta_squared_and_zero_segments_are_safe() {
        let p = open_ground([10.0, 10.0, 10.0], [90.0, 10.0, 10.0]);
        let x = [40.0, 40.0, 10.0, 60.0, 40.0, 10.0];
        let s = p.samples(&x);
        let mut sum = 0.0;
        for i in 1..s.len() - 1 {
            let a = nalgebra::Vector3::from(s[i]) - nalgebra::Vector3::from(s[i - 1]);
            let b = nalgebra::Vector3::from(s[i + 1]) - nalgebra::Vector3::from(s[i]);
            sum += 50.0 * a.angle(&b).powi(2);
        }
        close(p.terms(&x).smoothness, sum / 98.0);
        // Every free point on the start: zero-length segments give finite terms.
        let x = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0];
        assert!(p.terms(&x).total.is_finite());
    }

    #[test]
    fn repair_stretches_control_points_to_d_min() {
        let p = problem();
        let mut x = vec![11.0, 10.0, 10.0, 12.0, 10.0, 10.0];
        p.repair(&mut x);
        let poly = p.polygon(&x);
        for w in poly.windows(2) {
            assert!(dist(w[0], w[1]) >= 5.0 - 1e-9, "{:?}", poly);
        }
        // Already spaced points are left alone.
        let mut y = vec![30.0, 30.0, 10.0, 60.0, 60.0, 10.0];
        p.repair(&mut y);
        assert_eq!(y, vec![30.0, 30.0, 10.0, 60.0, 60.0, 10.0]);
    }

    #[test]
    fn repair_clamps_to_the_box_as_f64_clamp_does() {
        // Spaced points, so only the box acts: out of it on both sides,
        // and a negative zero at the lower bound, which stays negative.
        let p = problem();
        let x = [-0.0, 40.0, -7.0, 60.0, 140.0, -0.0];
        let mut y = x;
        p.repair(&mut y);
        for (i, (v, w)) in x.iter().zip(y).enumerate() {
            let want = v.clamp(p.lower()[i], p.upper()[i]);
            assert_eq!(w.to_bits(), want.to_bits(), "coordinate {i}");
        }
        assert_eq!(y[0].to_bits(), (-0.0f64).to_bits());
    }

    #[test]
    fn apart_is_the_root_test_around_d_min() {
        // Squares from 200 ulp under d_min^2 to 200 over, where the test by
        // the square hands over to the root.
        for d_min in [5.0f64, 0.1, 7.3, 1e-3, 123.456] {
            let sq = (d_min * d_min).to_bits();
            for k in -200i64..=200 {
                let d2 = f64::from_bits(sq.wrapping_add_signed(k));
                assert_eq!(apart(d2, d_min), d2.sqrt() >= d_min, "d_min {d_min} k {k}");
            }
            assert!(apart(4.0 * d_min * d_min, d_min));
            assert!(!apart(0.25 * d_min * d_min, d_min));
        }
    }

    fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
        [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
    }

    /// The fitness as one straightforward pass over the samples, each
    /// sum over the per-sample terms in sample order taken as
    /// [`PairSum`] takes it: what `terms` must equal bit for bit.
    fn one_pass<S: Surface>(p: &PathProblem<S>, x: &[f64]) -> FitnessTerms {
        let pts = p.samples(x);
        let m = pts.len();
        let safety: Vec<f64> = pts.iter().map(|&q| p.point_penalty(q)).collect();
        let (mut lengths, mut turns, mut sharp) = (vec![], vec![], 0usize);
        for i in 1..m {
            let v = sub(pts[i], pts[i - 1]);
            let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            lengths.push(len);
            if i >= 2 {
                let u = sub(pts[i - 1], pts[i - 2]);
                let ulen = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                let mut turn = 0.0;
                if ulen > 0.0 && len > 0.0 {
                    let cos =
                        ((u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (ulen * len)).clamp(-1.0, 1.0);
                    let theta = crate::util::fastmath::acos(cos);
                    turn = W_TURN * theta * theta;
                    sharp += usize::from(cos < COS_SHARP_TURN);
                }
                turns.push(turn);
            }
        }
        p.combine(
            m,
            Sums {
                length: PairSum::of(&lengths),
                safety: PairSum::of(&safety),
                turn_sum: PairSum::of(&turns),
                sharp,
            },
        )
    }

    /// missions/paper.toml and its terrain.
    fn paper_world() -> (MissionConfig, crate::plan::Site) {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper.toml");
        let cfg = crate::config::load(std::path::Path::new(path)).unwrap();
        let world = crate::plan::Site::new(&cfg).unwrap();
        (cfg, world)
    }

    #[test]
    fn cost_below_is_exact_under_the_bound_and_a_floor_from_it() {
        use rand::{Rng, SeedableRng};
        let (cfg, world) = paper_world();
        let p = world.problem(&cfg);
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut floors = 0;
        for _ in 0..300 {
            let mut x: Vec<f64> = (0..p.dim())
                .map(|i| rng.random_range(p.lower()[i]..=p.upper()[i]))
                .collect();
            p.repair(&mut x);
            let f = p.cost(&x);
            let below = f64::from_bits(f.to_bits() - 1);
            for bound in [0.0, f * 0.1, f * 0.5, below, f, f * 1.5, f64::INFINITY] {
                let g = p.cost_below(&x, bound);
                if f < bound {
                    assert_eq!(g.to_bits(), f.to_bits(), "bound {bound}");
                } else {
                    assert!(bound <= g && g <= f, "{g} not in [{bound}, {f}]");
                    floors += usize::from(g < f);
                }
            }
        }
        // Most random paths are sure to lose long before the end.
        assert!(floors > 600, "stopped early {floors} times");
        // A negative weight makes partial sums no bound: always exact.
        let mut neg = params();
        neg.weights = [0.5, 0.6, -0.1];
        let q = PathProblem::new(
            Flat(0.0),
            &[],
            neg,
            [10.0; 3],
            [90.0; 3],
            2,
            100,
            [0.0, 100.0],
        );
        let x = [30.0, 70.0, 1.0, 70.0, 30.0, 1.0];
        assert_eq!(q.cost_below(&x, 0.0).to_bits(), q.cost(&x).to_bits());
    }

    #[test]
    fn staged_evaluation_equals_one_pass_bit_for_bit() {
        use rand::SeedableRng;
        let (cfg, world) = paper_world();
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for samples in [100, 3, 200] {
            let mut cfg = cfg.clone();
            cfg.planner.samples = samples;
            let p = world.problem(&cfg);
            for x in random_paths(&p, &mut rng, 300) {
                assert_same_terms(&p, &x);
            }
        }
    }

    /// `n` random points in the box, every third bunched near the start
    /// (zero-length segments, sharp turns, loops).
    fn random_paths<S: Surface + Sync>(
        p: &PathProblem<S>,
        rng: &mut rand::rngs::StdRng,
        n: usize,
    ) -> Vec<Vec<f64>> {
        use rand::Rng;
        let point = |k: usize, rng: &mut rand::rngs::StdRng| {
            (0..p.dim())
                .map(|i| {
                    let (lo, hi) = (p.lower()[i], p.upper()[i]);
                    if k.is_multiple_of(3) {
                        lo + (hi - lo) * rng.random::<f64>() * 0.05
                    } else {
                        rng.random_range(lo..=hi)
                    }
                })
                .collect()
        };
        (0..n).map(|k| point(k, rng)).collect()
    }

    fn bits(t: FitnessTerms) -> [u64; 5] {
        [t.total, t.length, t.safety, t.smoothness, t.loop_penalty].map(f64::to_bits)
    }

    #[test]
    fn avx2_build_equals_the_baseline_bit_for_bit() {
        use rand::SeedableRng;
        if !crate::util::cpu::avx2() {
            eprintln!("AVX2 is off here: only the baseline build runs");
        }
        let (cfg, world) = paper_world();
        let wide = world.problem(&cfg);
        let mut plain = world.problem(&cfg);
        plain.avx2 = false;
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for x in random_paths(&wide, &mut rng, 500) {
            let (a, b) = (wide.terms(&x), plain.terms(&x));
            assert_eq!(bits(a), bits(b), "{a:?} vs {b:?}");
            // And stopped early: the same lower bound at the same point.
            for bound in [a.total * 0.5, a.total * 0.9, 150.0] {
                let (a, b) = (wide.cost_below(&x, bound), plain.cost_below(&x, bound));
                assert_eq!(a.to_bits(), b.to_bits(), "bound {bound}");
            }
        }
    }

    fn assert_same_terms<S: Surface>(p: &PathProblem<S>, x: &[f64]) {
        let (a, b) = (p.terms(x), one_pass(p, x));
        assert_eq!(bits(a), bits(b), "{a:?} vs {b:?}");
    }

    #[test]
    fn many_obstacles_are_all_counted() {
        // 150 small cylinders over the whole map, and paths that weave
        // through them: the runs' culling skips only obstacles out of reach.
        use rand::{Rng, SeedableRng};
        let cylinders: Vec<Cylinder> = (0..150)
            .map(|k| Cylinder {
                x: 4.0 + (k % 15) as f64 * 6.5,
                y: 4.0 + (k / 15) as f64 * 9.5,
                radius: 1.0 + (k % 4) as f64,
                height: 5.0 + (k % 7) as f64 * 4.0,
            })
            .collect();
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        // 300 samples: more runs than one obstacle is tested against at once.
        for samples in [100, 300] {
            let p = PathProblem::new(
                Flat(0.0),
                &cylinders,
                params(),
                [1.0, 1.0, 10.0],
                [99.0, 99.0, 10.0],
                6,
                samples,
                [0.0, 40.0],
            );
            for _ in 0..200 {
                let x: Vec<f64> = (0..p.dim())
                    .map(|i| rng.random_range(p.lower()[i]..=p.upper()[i]))
                    .collect();
                assert_same_terms(&p, &x);
            }
        }
    }
}
