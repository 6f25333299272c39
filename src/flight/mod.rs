//! The flight profile: an objective that sees the whole curve, decision
//! variables in the frame of the start–goal line, and the step that brings
//! the optimised curve to full clearance.
//!
//! The paper's fitness ([`crate::fitness`]) judges the spline at 100
//! parameters equally spaced in u and averages its safety penalty over
//! them; control points crowded near one end leave the rest of the curve
//! unseen. Here every term is measured along arc length:
//!
//! F = L + W_SAFE * S + W_SMOOTH * K + W_OUT * O
//!
//! - L: length of the curve, metres (chords between samples at most
//!   `spacing` metres of arc apart, see [`curve`]);
//! - S: integral over arc length of the squared shortfall below the
//!   required clearance (h_safe plus a buffer, ramped near the endpoints,
//!   see [`curve::required`]) above the terrain and, where the curve is
//!   over a cylinder's disc widened by the buffer, above its top (chords
//!   judged exactly), m^3;
//! - K: integral of squared curvature, approximated by the squared change
//!   of unit direction between chords over the arc they span, 1/m;
//! - O: integral of (1 + squared distance outside the map), m^3;
//! - plus, with a geofence, its penalty on every chord closer to a fence
//!   line than the margin (see [`crate::mission::fence::penalty`]).
//!
//! With an AGL ceiling (`planner.max_agl`), S also holds the integral of
//! the squared height above `max_agl - buffer - BAND_MARGIN` over the
//! terrain (obstacles do not raise the ceiling; the ground is the
//! undilated grid, see [`FlightProblem::with_band_ground`]), m^3
//! ([`band::over_ceiling`]).
//!
//! S also holds, for every chord steeper than the vehicle climbs or
//! descends, the square of the height it rises or falls beyond that slope
//! (m^2), so the curve stays within the climb limits.
//!
//! Each penalty is weighted by the length of curve it covers, so no
//! distribution of samples can dilute it.

pub mod band;
pub mod curve;
pub mod encoding;
pub mod guide;
pub mod lift;

use crate::optim::{Problem, Workspace};
use crate::path::bspline::{cubic_speed_bound, SpanPolynomials};
use crate::terrain::{Cylinder, Surface};
pub use encoding::Encoding;

/// Weight of the shortfall integral S, 1/m^2.
pub(crate) const W_SAFE: f64 = 100.0;
/// Weight of the bending integral K, metres.
pub(crate) const W_SMOOTH: f64 = 10.0;
/// Weight of the outside-the-map integral O, 1/m^2.
pub(crate) const W_OUT: f64 = 1000.0;
/// Added to the rise of the objective's surface over the band's ground,
/// metres: room for the rounding of two bilinear interpolations.
const RISE_SLACK_M: f64 = 1e-6;
/// Samples in a run whose bounding box is tested against each cylinder
/// before its chords are.
const RUN: usize = 16;
/// Samples whose ground is read, and whose safety is summed, before the
/// objective looks again whether the candidate can still beat its bound:
/// a multiple of the grid's runs of 32, so the heights are the same.
const GROUND_BLOCK: usize = 256;

/// K of the samples: the squared change of unit direction between chords
/// over the arc each spans (`seg[k]` the chord from sample k to k + 1,
/// the last one unused; chords of 1e-9 m or less are skipped). `work`
/// holds 4 x the samples: without a skipped chord the directions and
/// terms are computed in straight loops, which vectorise, and summed in
/// order, the same sum as chord by chord.
#[inline(always)]
fn bending(xs: &[f64], ys: &[f64], zs: &[f64], seg: &[f64], work: &mut [f64]) -> f64 {
    let m = seg.len();
    let chords = m.saturating_sub(1);
    if chords == 0 || seg[..chords].iter().any(|&s| s <= 1e-9) {
        return bending_skipping(xs, ys, zs, seg);
    }
    let (dx, rest) = work.split_at_mut(m);
    let (dy, rest) = rest.split_at_mut(m);
    let (dz, term) = rest.split_at_mut(m);
    for k in 0..chords {
        let inv = 1.0 / seg[k];
        dx[k] = (xs[k + 1] - xs[k]) * inv;
        dy[k] = (ys[k + 1] - ys[k]) * inv;
        dz[k] = (zs[k + 1] - zs[k]) * inv;
    }
    for k in 1..chords {
        let dd =
            (dx[k] - dx[k - 1]).powi(2) + (dy[k] - dy[k - 1]).powi(2) + (dz[k] - dz[k - 1]).powi(2);
        term[k] = dd / seg[k];
    }
    let mut bend = 0.0;
    for &b in &term[1..chords] {
        bend += b;
    }
    bend
}

/// [`bending`] chord by chord, skipping chords of 1e-9 m or less.
fn bending_skipping(xs: &[f64], ys: &[f64], zs: &[f64], seg: &[f64]) -> f64 {
    let mut bend = 0.0;
    let mut prev: Option<[f64; 3]> = None;
    for k in 0..seg.len().saturating_sub(1) {
        if seg[k] <= 1e-9 {
            continue;
        }
        let inv = 1.0 / seg[k];
        let d = [
            (xs[k + 1] - xs[k]) * inv,
            (ys[k + 1] - ys[k]) * inv,
            (zs[k + 1] - zs[k]) * inv,
        ];
        if let Some(p) = prev {
            let dd = (d[0] - p[0]).powi(2) + (d[1] - p[1]).powi(2) + (d[2] - p[2]).powi(2);
            bend += dd / seg[k];
        }
        prev = Some(d);
    }
    bend
}

/// The sample spacing of the flight objective for a map, metres: twice the
/// terrain grid step, but no coarser than h_safe / 3 and no finer than
/// 0.25 m (1 m on the paper's map: grid step 0.5 m, h_safe 10 m; 10 m over
/// a DEM gridded at 23 m with h_safe 30 m). Between two samples the ground
/// can rise above the chord by about its change of slope times a quarter
/// of the spacing; at h_safe / 3 that is well inside the margin on any
/// ground the grid resolves, and the final lift and the verdicts look at
/// the curve far more finely.
pub(crate) fn spacing_for(grid_step: f64, h_safe: f64) -> f64 {
    let s = (2.0 * grid_step).min(h_safe / 3.0);
    if s.is_finite() {
        s.max(0.25)
    } else {
        1.0
    }
}

/// The sample spacing the swarm searches a route at, metres: the
/// objective's own `spacing` while the straight start-goal line needs at
/// most [`SWARM_SAMPLES`] samples at it, coarser beyond so that it needs
/// about that many, and at most [`SWARM_SPACING_MAX`] times `spacing`.
/// The swarm only has to find the shape of the curve, which the control
/// points (hundreds of metres apart on a long route) set; the polish and
/// the final lift judge the curve at the full spacing and finer.
pub fn swarm_spacing(spacing: f64, distance: f64) -> f64 {
    let s = (distance / SWARM_SAMPLES).clamp(spacing, SWARM_SPACING_MAX * spacing);
    if s.is_finite() {
        s
    } else {
        spacing
    }
}

/// Samples of the straight line above which the swarm samples coarser
/// (see [`swarm_spacing`]): from 10 km on at a spacing of 10 m.
pub const SWARM_SAMPLES: f64 = 1000.0;
/// The coarsest the swarm samples, as a multiple of the full spacing
/// (tuned on benches/agl-band.py: at three times the plans came out
/// about 1 % longer on the median, at twice as long as at the full
/// spacing).
pub const SWARM_SPACING_MAX: f64 = 2.0;

/// Settings of the flight objective.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightParams {
    /// Clearance to keep above terrain and obstacle tops, metres.
    pub h_safe: f64,
    /// Extra clearance the objective asks for on top of h_safe, metres:
    /// room for the straight legs of the mission between waypoints and
    /// for the terrain grid's interpolation error.
    pub buffer: f64,
    /// Largest arc length between samples, metres.
    pub spacing: f64,
    /// Map extent [x, y], metres.
    pub size: [f64; 2],
    /// Steepest climb the vehicle flies, as dz / horizontal distance.
    pub max_climb_slope: f64,
    /// Steepest descent the vehicle flies, as -dz / horizontal distance.
    pub max_descent_slope: f64,
    /// Ceiling above the terrain, metres (infinite: none). The objective
    /// keeps the curve [`BAND_MARGIN`] plus the buffer below it.
    pub max_agl: f64,
}

/// How far below the AGL ceiling, beyond the buffer, the objective and the
/// lift keep the curve, metres: room for the grid's interpolation, which
/// makes the ground the objective reads differ a little from the DEM's,
/// and for the mission's legs, which stray from the curve by up to the
/// chord tolerance over sloping ground.
pub(crate) const BAND_MARGIN: f64 = 2.0;

/// The terms of the flight objective for one candidate.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct FlightTerms {
    /// F.
    pub total: f64,
    /// L, metres.
    pub length: f64,
    /// S, m^3.
    pub safety: f64,
    /// K, 1/m.
    pub smoothness: f64,
    /// O, m^3.
    pub outside: f64,
    /// The geofence's penalty, summed over the chords that come closer to
    /// a fence line than its margin (0 without a fence).
    #[serde(default)]
    pub fence: f64,
    /// Samples the curve was cut into.
    pub samples: usize,
}

/// The flight-profile path problem: decision vector as in [`Encoding`].
pub struct FlightProblem<S> {
    surface: S,
    /// The cylinders, each wider by the buffer: a curve that passes low
    /// beside one keeps the buffer from its side as well as from its top.
    wide: Vec<Cylinder>,
    enc: Encoding,
    spans: SpanPolynomials,
    params: FlightParams,
    start_clear: f64,
    goal_clear: f64,
    fence: Option<crate::mission::fence::penalty::FencePenalty>,
    /// The ground the AGL ceiling is measured over (see
    /// [`FlightProblem::with_band_ground`]) and the most `surface` stands
    /// above it; `surface` when None.
    band_ground: Option<(S, f64)>,
    /// Whether the AVX2 build of the objective runs (`cpu::avx2`).
    avx2: bool,
}

impl<S: Surface> FlightProblem<S> {
    /// The problem over `surface` with `cylinders`, start and goal as
    /// `enc` has them.
    pub fn new(surface: S, cylinders: &[Cylinder], enc: Encoding, params: FlightParams) -> Self {
        let clear = |p: [f64; 3]| p[2] - surface.height(p[0], p[1]);
        let start_clear = clear(enc.start());
        let goal_clear = clear(enc.goal());
        FlightProblem {
            spans: SpanPolynomials::new(enc.dim() / 3 + 2),
            surface,
            wide: cylinders
                .iter()
                .map(|c| Cylinder {
                    radius: c.radius + params.buffer,
                    ..*c
                })
                .collect(),
            enc,
            params,
            start_clear,
            goal_clear,
            fence: None,
            band_ground: None,
            avx2: crate::util::cpu::avx2(),
        }
    }

    /// The problem with the AGL ceiling measured over `ground` rather than
    /// over `surface`. `surface` is raised to its highest height near each
    /// point (so the clearance holds beside the curve too), which over a
    /// slope reads the ground metres too high; a ceiling measured over it
    /// would let the curve fly that much above the real one. `rise` is
    /// the most `surface` stands above `ground` anywhere (metres): only
    /// samples within it of the ceiling over `surface` read `ground`, the
    /// others cannot be above the ceiling.
    pub fn with_band_ground(mut self, ground: S, rise: f64) -> Self {
        self.band_ground = Some((ground, rise + RISE_SLACK_M));
        self
    }

    /// The problem with a geofence the whole curve must keep to: every
    /// chord between samples is judged against every fence line exactly.
    pub fn with_fence(
        mut self,
        fence: Option<crate::mission::fence::penalty::FencePenalty>,
    ) -> Self {
        self.fence = fence;
        self
    }

    /// The encoding of the decision variables.
    pub fn encoding(&self) -> &Encoding {
        &self.enc
    }

    /// The settings.
    pub fn params(&self) -> &FlightParams {
        &self.params
    }

    /// The control polygon [start, C1..Cn, goal] of x.
    pub fn polygon(&self, x: &[f64]) -> Vec<[f64; 3]> {
        self.enc.decode(x)
    }

    /// The objective's samples of the curve of x.
    pub fn samples(&self, x: &[f64]) -> Vec<[f64; 3]> {
        curve::sample(&self.polygon(x), self.params.spacing)
    }

    /// Every term of x.
    pub fn terms(&self, x: &[f64]) -> FlightTerms {
        self.terms_below(x, f64::INFINITY, &mut Workspace::default())
    }

    /// The terms of x, or, once the total is sure to reach `bound`, the
    /// terms known by then (the total is then a lower bound, at least
    /// `bound`).
    pub fn terms_below(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FlightTerms {
        self.terms_below_spaced(x, bound, work, self.params.spacing)
    }

    /// The same problem with its curve sampled `spacing` metres of arc
    /// apart instead of `params.spacing` (see [`Coarse`]).
    pub fn coarse(&self, spacing: f64) -> Coarse<'_, S> {
        Coarse {
            problem: self,
            spacing,
        }
    }

    /// [`FlightProblem::terms_below`] with samples at most `spacing`
    /// metres of arc apart.
    ///
    /// Where the CPU has AVX2 this runs the AVX2 build of the objective,
    /// four lanes at a time instead of two and rounding in one
    /// instruction instead of a library call. The operations and their
    /// order are the same (Rust never fuses a multiply and an add, or
    /// reorders a sum, on its own), so the result is the same to the bit;
    /// a test compares the two builds.
    fn terms_below_spaced(
        &self,
        x: &[f64],
        bound: f64,
        work: &mut Workspace,
        spacing: f64,
    ) -> FlightTerms {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is true only when the CPU reported AVX2
            // (`cpu::avx2`), the one feature the call needs.
            return unsafe { self.terms_avx2(x, bound, work, spacing) };
        }
        self.terms_baseline(x, bound, work, spacing)
    }

    /// [`FlightProblem::terms_in`] for the x86-64 baseline, a function of
    /// its own as the AVX2 build is, so that the dispatch holds two calls
    /// and neither body.
    #[inline(never)]
    fn terms_baseline(
        &self,
        x: &[f64],
        bound: f64,
        work: &mut Workspace,
        spacing: f64,
    ) -> FlightTerms {
        self.terms_in(x, bound, work, spacing)
    }

    /// [`FlightProblem::terms_in`] compiled with AVX2; the surface's
    /// heights and the helpers it calls are inlined into it.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn terms_avx2(&self, x: &[f64], bound: f64, work: &mut Workspace, spacing: f64) -> FlightTerms {
        self.terms_in(x, bound, work, spacing)
    }

    /// [`FlightProblem::terms_below_spaced`] in whichever build calls it.
    #[inline(always)]
    fn terms_in(&self, x: &[f64], bound: f64, work: &mut Workspace, spacing: f64) -> FlightTerms {
        let poly = self.enc.decode(x);
        // Steps per span so that no step covers more than `spacing` of arc.
        let mut steps: Vec<([[f64; 3]; 4], usize)> = Vec::with_capacity(self.spans.len());
        let mut m = 1usize;
        for s in 0..self.spans.len() {
            let c = self.spans.coefficients(s, &poly);
            let n = (cubic_speed_bound(&c) / spacing).ceil();
            let n = if n.is_finite() {
                (n.max(1.0) as usize).min(curve::MAX_SAMPLES)
            } else {
                1
            };
            m += n;
            steps.push((c, n));
        }
        if m > curve::MAX_SAMPLES {
            // Only a candidate far outside any sensible path gets here.
            return FlightTerms {
                total: f64::INFINITY,
                samples: m,
                ..Default::default()
            };
        }
        let buf = work.scratch(10 * m);
        let (xs, rest) = buf.split_at_mut(m);
        let (ys, rest) = rest.split_at_mut(m);
        let (zs, rest) = rest.split_at_mut(m);
        let (ground, rest) = rest.split_at_mut(m);
        let (band_ground, rest) = rest.split_at_mut(m);
        let (seg, dirs) = rest.split_at_mut(m);
        [xs[0], ys[0], zs[0]] = poly[0];
        // Each coordinate of a span in a loop of its own over the span's
        // parameters (kept in `ground` until the heights are read), which
        // vectorises; every sample is the same sum as
        // `crate::path::bspline::cubic_point`'s.
        let mut i = 1;
        for (c, n) in &steps {
            let dt = 1.0 / *n as f64;
            let ts = &mut ground[i..i + n];
            for (k, t) in ts.iter_mut().enumerate() {
                *t = (k + 1) as f64 * dt;
            }
            for (a, out) in [&mut *xs, &mut *ys, &mut *zs].into_iter().enumerate() {
                let (c0, c1, c2, c3) = (c[0][a], c[1][a], c[2][a], c[3][a]);
                for (o, &t) in out[i..i + n].iter_mut().zip(ts.iter()) {
                    *o = c0 + t * (c1 + t * (c2 + t * c3));
                }
            }
            i += n;
        }
        // Chords first (vectorises), then their sum in order.
        for k in 0..m - 1 {
            let (dx, dy, dz) = (xs[k + 1] - xs[k], ys[k + 1] - ys[k], zs[k + 1] - zs[k]);
            seg[k] = (dx * dx + dy * dy + dz * dz).sqrt();
        }
        seg[m - 1] = 0.0;
        let mut length = 0.0;
        for &d in &seg[..m - 1] {
            length += d;
        }
        let mut t = FlightTerms {
            length,
            total: length,
            samples: m,
            ..Default::default()
        };
        if length.is_nan() || length >= bound {
            return t;
        }

        // Bending first: it needs no terrain, and a candidate whose length
        // and bending already reach the bound is not costed over the
        // ground. The total below still adds the terms in the order
        // L, S, O, fence, K.
        let bend = bending(xs, ys, zs, seg, dirs);
        let smooth = W_SMOOTH * bend;
        t.smoothness = bend;
        // Each term is >= 0 and rounding is monotone, so every partial sum
        // below is a lower bound of the total.
        let lower = length + smooth;
        if lower.is_nan() || lower >= bound {
            t.total = lower;
            return t;
        }

        // Terrain and map: each interior sample stands for half of each
        // chord beside it. The ground is read a block at a time, and the
        // candidate is abandoned once its safety so far reaches the bound.
        let ceiling = band::ceiling(&self.params);
        let rise = self.band_ground.as_ref().map_or(0.0, |b| b.1);
        let target = self.params.h_safe + self.params.buffer;
        let (start_clear, goal_clear) = (self.start_clear, self.goal_clear);
        let [sx, sy] = self.params.size;
        let mut safety = 0.0;
        let mut outside = 0.0;
        let mut s = 0.0;
        let mut block = 1;
        while block < m - 1 {
            let end = (block + GROUND_BLOCK).min(m - 1);
            self.surface
                .heights(&xs[block..end], &ys[block..end], &mut ground[block..end]);
            // The band's ground, for the whole block at once when any of
            // its samples may be above the ceiling (a sample more than
            // `rise` below it over `surface` is below it over the band's
            // ground too; without a ceiling none is).
            let near_ceiling = (block..end).any(|k| zs[k] - ground[k] + rise > ceiling);
            if near_ceiling {
                match &self.band_ground {
                    Some((g, _)) => g.heights(
                        &xs[block..end],
                        &ys[block..end],
                        &mut band_ground[block..end],
                    ),
                    None => band_ground[block..end].copy_from_slice(&ground[block..end]),
                }
            }
            for k in block..end {
                s += seg[k - 1];
                let ds = 0.5 * (seg[k - 1] + seg[k]);
                let need = curve::required(
                    s,
                    length,
                    self.params.h_safe,
                    self.params.buffer,
                    start_clear,
                    goal_clear,
                );
                let short = (need - (zs[k] - ground[k])).max(0.0);
                safety += ds * short * short;
                if zs[k] - ground[k] + rise > ceiling {
                    let agl = zs[k] - band_ground[k];
                    safety += ds * band::over_ceiling(agl, ceiling);
                }
                let ox = (-xs[k]).max(xs[k] - sx).max(0.0);
                let oy = (-ys[k]).max(ys[k] - sy).max(0.0);
                if ox > 0.0 || oy > 0.0 {
                    outside += ds * (1.0 + ox * ox + oy * oy);
                }
            }
            let lower = (length + W_SAFE * safety) + smooth;
            if lower >= bound {
                t.safety = safety;
                t.total = lower;
                return t;
            }
            block = end;
        }
        // Climb and descent limits, per chord.
        let (up, down) = (self.params.max_climb_slope, self.params.max_descent_slope);
        for k in 0..m - 1 {
            let dz = zs[k + 1] - zs[k];
            let dh = ((xs[k + 1] - xs[k]).powi(2) + (ys[k + 1] - ys[k]).powi(2)).sqrt();
            let excess = (dz - up * dh).max(-dz - down * dh).max(0.0);
            safety += excess * excess;
        }
        // Cylinders, on the chords of each run whose box reaches them and
        // whose lowest sample is below their top plus the target.
        let mut run_start = 0;
        while run_start < m - 1 {
            let run_end = (run_start + RUN).min(m - 1);
            let (mut x0, mut x1, mut y0, mut y1, mut z0) = (
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
            );
            for k in run_start..=run_end {
                x0 = x0.min(xs[k]);
                x1 = x1.max(xs[k]);
                y0 = y0.min(ys[k]);
                y1 = y1.max(ys[k]);
                z0 = z0.min(zs[k]);
            }
            for c in &self.wide {
                let ex = (x0 - c.x).max(c.x - x1).max(0.0);
                let ey = (y0 - c.y).max(c.y - y1).max(0.0);
                let beyond = ex * ex + ey * ey >= c.radius * c.radius;
                if beyond || z0 >= c.height + target {
                    continue;
                }
                for k in run_start..run_end {
                    let a = [xs[k], ys[k], zs[k]];
                    let b = [xs[k + 1], ys[k + 1], zs[k + 1]];
                    if let Some((t0, t1)) = crate::terrain::obstacles::chord_inside(a, b, c) {
                        let za = a[2] + t0 * (b[2] - a[2]);
                        let zb = a[2] + t1 * (b[2] - a[2]);
                        let short = (c.height + target - za.min(zb)).max(0.0);
                        safety += (t1 - t0) * seg[k] * short * short;
                    }
                }
            }
            run_start = run_end;
        }
        let fenced = self.fence.as_ref().map_or(0.0, |f| f.chords(xs, ys));
        t.safety = safety;
        t.outside = outside;
        t.fence = fenced;
        t.total = length + W_SAFE * safety + W_OUT * outside + fenced + smooth;

        t
    }
}

/// A flight problem whose objective cuts the curve into samples farther
/// apart than its own spacing: the same terms, measured more coarsely, at
/// a cost in proportion to the samples. The swarm of a long route searches
/// on it, and the polish then refines its best point on the problem
/// itself (see [`swarm_spacing`]).
pub struct Coarse<'a, S> {
    problem: &'a FlightProblem<S>,
    spacing: f64,
}

impl<S> Coarse<'_, S> {
    /// Largest arc length between the samples it cuts the curve into,
    /// metres.
    pub fn spacing(&self) -> f64 {
        self.spacing
    }
}

impl<S: Surface> Problem for Coarse<'_, S> {
    fn dim(&self) -> usize {
        self.problem.dim()
    }

    fn lower(&self) -> &[f64] {
        self.problem.lower()
    }

    fn upper(&self) -> &[f64] {
        self.problem.upper()
    }

    fn cost(&self, x: &[f64]) -> f64 {
        self.cost_below_in(x, f64::INFINITY, &mut Workspace::default())
    }

    fn cost_below(&self, x: &[f64], bound: f64) -> f64 {
        self.cost_below_in(x, bound, &mut Workspace::default())
    }

    fn cost_below_in(&self, x: &[f64], bound: f64, work: &mut Workspace) -> f64 {
        self.problem
            .terms_below_spaced(x, bound, work, self.spacing)
            .total
    }
}

impl<S: Surface> Problem for FlightProblem<S> {
    fn dim(&self) -> usize {
        self.enc.dim()
    }

    fn lower(&self) -> &[f64] {
        self.enc.lower()
    }

    fn upper(&self) -> &[f64] {
        self.enc.upper()
    }

    fn cost(&self, x: &[f64]) -> f64 {
        self.terms(x).total
    }

    fn cost_below(&self, x: &[f64], bound: f64) -> f64 {
        self.terms_below(x, bound, &mut Workspace::default()).total
    }

    fn cost_below_in(&self, x: &[f64], bound: f64, work: &mut Workspace) -> f64 {
        self.terms_below(x, bound, work).total
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Flat;
    impl Surface for Flat {
        fn height(&self, _x: f64, _y: f64) -> f64 {
            0.0
        }
    }

    fn problem(cyl: &[Cylinder]) -> FlightProblem<Flat> {
        let enc = Encoding::new(
            [10.0, 50.0, 12.0],
            [90.0, 50.0, 12.0],
            5,
            [100.0; 2],
            [0.0, 100.0],
        );
        let params = FlightParams {
            h_safe: 10.0,
            buffer: 0.5,
            spacing: 1.0,
            size: [100.0; 2],
            max_climb_slope: 1.7,
            max_descent_slope: 1.7,
            max_agl: f64::INFINITY,
        };
        FlightProblem::new(Flat, cyl, enc, params)
    }

    #[test]
    fn avx2_build_equals_the_baseline_bit_for_bit() {
        use crate::terrain::grid::Grid;
        use rand::{Rng, SeedableRng};
        if !crate::util::cpu::avx2() {
            eprintln!("AVX2 is off here: only the baseline build runs");
        }
        // Rolling ground, a raised copy of it as the surface, a band, a
        // cylinder and samples off the map: every term of the objective.
        struct Hills;
        impl Surface for Hills {
            fn height(&self, x: f64, y: f64) -> f64 {
                30.0 * (x / 37.0).sin() * (y / 23.0).cos() + 0.01 * x * y / 10.0
            }
        }
        let ground = Grid::sample(&Hills, [400.0, 300.0], 7.0);
        let raised = Grid::from_rows([400.0, 300.0], 7.0, |j, out| {
            for (i, o) in out.iter_mut().enumerate() {
                *o = Hills.height(i as f64 * 7.0, j as f64 * 7.0) + 3.0;
            }
        });
        let enc = Encoding::new(
            [10.0, 150.0, 60.0],
            [390.0, 140.0, 70.0],
            8,
            [400.0, 300.0],
            [-50.0, 200.0],
        );
        let params = FlightParams {
            h_safe: 20.0,
            buffer: 0.6,
            spacing: 2.0,
            size: [400.0, 300.0],
            max_climb_slope: 0.8,
            max_descent_slope: 0.5,
            max_agl: 60.0,
        };
        let cyl = [Cylinder {
            x: 200.0,
            y: 150.0,
            radius: 15.0,
            height: 90.0,
        }];
        let mut wide =
            FlightProblem::new(&raised, &cyl, enc, params).with_band_ground(&ground, 3.5);
        wide.avx2 = crate::util::cpu::avx2();
        let mut plain = FlightProblem::new(&raised, &cyl, wide.encoding().clone(), params)
            .with_band_ground(&ground, 3.5);
        plain.avx2 = false;
        let bits = |t: FlightTerms| {
            [
                t.total,
                t.length,
                t.safety,
                t.smoothness,
                t.outside,
                t.fence,
            ]
            .map(f64::to_bits)
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let mut work = Workspace::default();
        for _ in 0..300 {
            let x: Vec<f64> = (0..wide.dim())
                .map(|i| rng.random_range(wide.lower()[i]..=wide.upper()[i]))
                .collect();
            let (a, b) = (wide.terms(&x), plain.terms(&x));
            assert_eq!(bits(a), bits(b), "{a:?} vs {b:?}");
            assert_eq!(a.samples, b.samples);
            for bound in [a.total * 0.5, a.total * 0.999, a.length + 1.0] {
                let a = wide.terms_below(&x, bound, &mut work);
                let b = plain.terms_below(&x, bound, &mut work);
                assert_eq!(bits(a), bits(b), "bound {bound}");
            }
        }
    }

    #[test]
    fn the_straight_line_over_flat_ground_costs_its_length() {
        let p = problem(&[]);
        let x = vec![0.0; p.dim()];
        let t = p.terms(&x);
        assert!((t.length - 80.0).abs() < 1e-9, "{t:?}");
        assert_eq!(t.safety, 0.0);
        assert!(t.smoothness < 1e-12);
        assert!((t.total - 80.0).abs() < 1e-9);
    }

    #[test]
    fn crowding_samples_cannot_hide_a_cylinder() {
        // A cylinder across the straight line at x = 70: the line's cost
        // includes it, and no candidate that crosses it low is cheap.
        let c = Cylinder {
            x: 70.0,
            y: 50.0,
            radius: 3.0,
            height: 30.0,
        };
        let p = problem(&[c]);
        let x = vec![0.0; p.dim()];
        let t = p.terms(&x);
        // Shortfall 30 + 10.5 - 12 = 28.5 m over 7 m of chord (radius 3 plus
        // the 0.5 m buffer, both sides).
        assert!((t.safety - 7.0 * 28.5 * 28.5).abs() < 1e-6, "{t:?}");
        // Shifting every station towards the start (crowding) does not help.
        let mut crowd = x.clone();
        for k in (0..crowd.len()).step_by(3) {
            crowd[k] = -encoding::MAX_SHIFT;
        }
        assert!((p.terms(&crowd).safety - t.safety).abs() < 1e-6);
    }

    #[test]
    fn the_ceiling_costs_the_height_above_it() {
        let mut p = problem(&[]);
        let x = vec![0.0; p.dim()];
        assert_eq!(p.terms(&x).safety, 0.0);
        // The line flies 12 m over flat ground; a ceiling of 12.5 m is kept
        // at 10 m (less the 0.5 m buffer and the margin): 2 m too high
        // over its 80 m.
        p.params.max_agl = 10.5 + BAND_MARGIN;
        let t = p.terms(&x);
        // (Interior samples only: the end half-chords are not counted.)
        assert!((t.safety - 80.0 * 2.0 * 2.0).abs() < 5.0, "{t:?}");
    }

    #[test]
    fn bending_in_straight_loops_is_the_chord_by_chord_sum_to_the_bit() {
        use rand::Rng as _;
        let mut rng = crate::optim::rng(7);
        for m in [2usize, 3, 17, 300] {
            let pts: Vec<[f64; 3]> = (0..m)
                .map(|k| {
                    let k = k as f64;
                    [
                        10.0 * k + rng.random::<f64>(),
                        3.0 * rng.random::<f64>(),
                        50.0 + rng.random::<f64>(),
                    ]
                })
                .collect();
            let xs: Vec<f64> = pts.iter().map(|p| p[0]).collect();
            let ys: Vec<f64> = pts.iter().map(|p| p[1]).collect();
            let zs: Vec<f64> = pts.iter().map(|p| p[2]).collect();
            let mut seg: Vec<f64> = (0..m - 1)
                .map(|k| {
                    ((xs[k + 1] - xs[k]).powi(2)
                        + (ys[k + 1] - ys[k]).powi(2)
                        + (zs[k + 1] - zs[k]).powi(2))
                    .sqrt()
                })
                .collect();
            seg.push(0.0);
            let mut work = vec![0.0; 4 * m];
            let fast = bending(&xs, &ys, &zs, &seg, &mut work);
            let slow = bending_skipping(&xs, &ys, &zs, &seg);
            assert_eq!(fast.to_bits(), slow.to_bits(), "m = {m}");
            assert!(m < 17 || fast > 0.0);
        }
    }

    #[test]
    fn early_stops_over_rough_ground_return_the_full_total_or_a_bound_reached() {
        // Ground that the straight line cuts, and a ceiling it breaks:
        // every stage of the objective has something to add.
        struct Bumps;
        impl Surface for Bumps {
            fn height(&self, x: f64, y: f64) -> f64 {
                8.0 * (x / 7.0).sin() + 3.0 * (y / 5.0).cos()
            }
        }
        let enc = Encoding::new(
            [10.0, 50.0, 12.0],
            [90.0, 50.0, 12.0],
            5,
            [100.0; 2],
            [0.0, 100.0],
        );
        let params = FlightParams {
            h_safe: 10.0,
            buffer: 0.5,
            spacing: 0.25,
            size: [100.0; 2],
            max_climb_slope: 1.0,
            max_descent_slope: 1.0,
            max_agl: 14.0,
        };
        let p = FlightProblem::new(Bumps, &[], enc, params);
        let mut rng = crate::optim::rng(3);
        let mut w = Workspace::default();
        for _ in 0..50 {
            let x = crate::optim::uniform_point(&mut rng, p.lower(), p.upper());
            let full = p.terms(&x).total;
            for f in [0.0, 0.5, 0.9, 0.999, 1.0, 1.001, 2.0] {
                let bound = full * f;
                let got = p.terms_below(&x, bound, &mut w).total;
                if full < bound {
                    assert_eq!(got.to_bits(), full.to_bits());
                } else {
                    assert!(got >= bound && got <= full, "{got} {bound} {full}");
                }
            }
        }
    }

    #[test]
    fn the_swarm_samples_coarser_only_on_long_routes() {
        assert_eq!(swarm_spacing(10.0, 2_000.0), 10.0);
        assert_eq!(swarm_spacing(10.0, 10_000.0), 10.0);
        assert_eq!(swarm_spacing(10.0, 15_000.0), 15.0);
        assert_eq!(swarm_spacing(10.0, 60_000.0), 20.0);
        assert_eq!(swarm_spacing(1.0, 80.0), 1.0);
        assert_eq!(swarm_spacing(10.0, f64::NAN), 10.0);
    }

    #[test]
    fn the_coarse_problem_is_the_problem_at_its_spacing() {
        let p = problem(&[]);
        let x = vec![0.3; p.dim()];
        let mut w = Workspace::default();
        let full = p.terms(&x);
        let same = p
            .coarse(p.params.spacing)
            .cost_below_in(&x, f64::INFINITY, &mut w);
        assert_eq!(same.to_bits(), full.total.to_bits());
        let coarse = p.terms_below_spaced(&x, f64::INFINITY, &mut w, 4.0);
        assert!(coarse.samples < full.samples / 3, "{coarse:?} {full:?}");
        assert!((coarse.length - full.length).abs() < 1e-3 * full.length);
        assert_eq!(p.coarse(4.0).cost(&x).to_bits(), coarse.total.to_bits());
    }

    #[test]
    fn the_bound_stops_early_with_a_lower_bound() {
        let c = Cylinder {
            x: 70.0,
            y: 50.0,
            radius: 3.0,
            height: 30.0,
        };
        let p = problem(&[c]);
        let x = vec![0.0; p.dim()];
        let full = p.terms(&x).total;
        let mut w = Workspace::default();
        for bound in [10.0, 81.0, full * 0.5, full * 2.0] {
            let got = p.terms_below(&x, bound, &mut w).total;
            if full < bound {
                assert_eq!(got, full);
            } else {
                assert!(got >= bound && got <= full);
            }
        }
    }
}
