//! The AGL band along the guide: a reference altitude profile that keeps
//! between h_safe and `max_agl` above the ground within the vehicle's
//! climb and descent limits, the number of control points a curve needs
//! to follow it, and the band's term in the flight objective.
//!
//! Why: over a DEM with a 120 m ceiling the curve must follow ridges and
//! valleys hundreds of metres deep. Measured from the straight start–goal
//! line, that shape sits far from the all-zero decision vector and the
//! optimizer has to discover it; measured from this profile
//! ([`crate::flight::Encoding::with_reference`]) the all-zero vector
//! already follows the terrain and the search only refines it. And a
//! cubic B-spline cannot follow ground whose detail is finer than its
//! control-point spacing, so the count follows from the terrain
//! ([`control_points`]), not from the route length alone.
//!
//! The profile is the lowest slope-feasible altitude above a target a
//! little above the floor (h_safe plus the objective's buffer plus
//! [`cushion`]): a backward pass keeps every climb within the climb slope
//! (start climbing early enough before a ridge) and a forward pass every
//! descent within the descent slope (stay high enough after one). Where
//! even the floor's slope-feasible envelope rises above the ceiling, the
//! band cannot be kept along the guide: [`Profile::first_break`] says where.

use super::{FlightParams, BAND_MARGIN};
use crate::path::bspline::{cubic_point, SpanPolynomials};
use crate::terrain::Surface;

/// Spacing of the profile's samples along the guide, metres (no coarser
/// than the objective's own sample spacing).
const PROFILE_STEP_M: f64 = 10.0;

/// How far above the floor the profile aims, metres: a quarter of the
/// band's room, at most 15 m. Room for the spline to round the profile
/// without dipping below the floor between control points.
pub(crate) fn cushion(h_safe: f64, max_agl: f64) -> f64 {
    (0.25 * (max_agl - h_safe)).clamp(0.0, 15.0)
}

/// The band's term for one sample: the squared height above the ceiling
/// (`agl - ceiling`, metres) when positive, else 0. The flight objective
/// adds it, times the arc the sample stands for, to S.
#[inline(always)]
pub(crate) fn over_ceiling(agl: f64, ceiling: f64) -> f64 {
    let over = agl - ceiling;
    if over > 0.0 {
        over * over
    } else {
        0.0
    }
}

/// The ceiling the objective and the lift keep the curve under, metres
/// above the ground: `max_agl` less the buffer and [`BAND_MARGIN`]
/// (infinite without a band).
pub fn ceiling(p: &FlightParams) -> f64 {
    p.max_agl - p.buffer - BAND_MARGIN
}

/// The band along a guide, sampled every [`PROFILE_STEP_M`] or finer.
#[derive(Debug, Clone)]
pub struct Profile {
    /// Sample positions in the plane, metres.
    pub xy: Vec<[f64; 2]>,
    /// Arc length along the guide at each sample, metres.
    pub s: Vec<f64>,
    /// Ground under each sample, metres.
    pub ground: Vec<f64>,
    /// The reference altitude at each sample, metres (slope-feasible).
    pub z: Vec<f64>,
    /// The slope-feasible envelope of the floor alone (h_safe plus the
    /// buffer above the ground), metres.
    pub floor: Vec<f64>,
    /// The ceiling in altitude at each sample, metres.
    pub top: Vec<f64>,
}

/// Where the band cannot be kept along the guide.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Break {
    /// The place, map metres.
    pub at: [f64; 2],
    /// Height above the ground the climb or descent limit forces there,
    /// metres.
    pub agl: f64,
    /// The ceiling there, metres above the ground.
    pub max_agl: f64,
}

impl Profile {
    /// The band along `guide` (vertices in the plane from start to goal),
    /// its floor over `surface` and its ceiling over `band_ground`, with
    /// the settings of `p` (a finite `max_agl`).
    pub fn along(
        surface: &dyn Surface,
        band_ground: &dyn Surface,
        guide: &[[f64; 2]],
        p: &FlightParams,
    ) -> Profile {
        let mut xy = Vec::new();
        let mut s = Vec::new();
        let mut s0 = 0.0;
        for w in guide.windows(2) {
            let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
            let n = (len / PROFILE_STEP_M).ceil().max(1.0) as usize;
            let first = if xy.is_empty() { 0 } else { 1 };
            for k in first..=n {
                let t = k as f64 / n as f64;
                xy.push([
                    w[0][0] + t * (w[1][0] - w[0][0]),
                    w[0][1] + t * (w[1][1] - w[0][1]),
                ]);
                s.push(s0 + t * len);
            }
            s0 += len;
        }
        let ground: Vec<f64> = xy.iter().map(|q| surface.height(q[0], q[1])).collect();
        let low = p.h_safe + p.buffer;
        let aim = low + cushion(p.h_safe, p.max_agl);
        let top: Vec<f64> = xy
            .iter()
            .map(|q| band_ground.height(q[0], q[1]) + ceiling(p))
            .collect();
        let target: Vec<f64> = ground
            .iter()
            .zip(&top)
            .map(|(g, t)| (g + aim).min(*t).max(g + low))
            .collect();
        let floor_target: Vec<f64> = ground.iter().map(|g| g + low).collect();
        let (up, down) = (p.max_climb_slope, p.max_descent_slope);
        Profile {
            z: feasible(&target, &s, up, down),
            floor: feasible(&floor_target, &s, up, down),
            xy,
            s,
            ground,
            top,
        }
    }

    /// The first place where the floor's slope-feasible envelope rises
    /// above the ceiling, if any: the band cannot be kept there along the
    /// guide within the climb and descent limits.
    pub fn first_break(&self, max_agl: f64) -> Option<Break> {
        (0..self.s.len())
            .find(|&k| self.floor[k] > self.top[k] + BAND_MARGIN)
            .map(|k| Break {
                at: self.xy[k],
                agl: self.floor[k] - self.ground[k],
                max_agl,
            })
    }

    /// The reference altitude at arc `at`, metres: the highest of the
    /// profile within `half` metres either side (a control point's curve
    /// runs below its polygon over a ridge, so the polygon takes the top).
    fn top_within(&self, at: f64, half: f64) -> f64 {
        let lo = self.s.partition_point(|&v| v < at - half);
        let hi = self.s.partition_point(|&v| v <= at + half);
        let window = &self.z[lo.min(self.z.len() - 1)..hi.max(lo + 1).min(self.z.len())];
        window.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// The reference altitude of each of `n` free control points at the
    /// nominal stations i / (n + 1) of the guide, metres.
    pub fn reference(&self, n: usize) -> Vec<f64> {
        let length = self.s.last().copied().unwrap_or(0.0);
        let spacing = length / (n + 1) as f64;
        (1..=n)
            .map(|i| self.top_within(i as f64 * spacing, 0.5 * spacing))
            .collect()
    }

    /// How far the curve through the reference control points of `n`
    /// free points leaves the band, metres (0: it keeps it), judged over
    /// `surface` away from the two ends (within `ends` metres of start or
    /// goal the clearance ramps to theirs).
    pub fn miss(
        &self,
        surface: &dyn Surface,
        start: [f64; 3],
        goal: [f64; 3],
        n: usize,
        p: &FlightParams,
        ends: f64,
    ) -> f64 {
        let length = self.s.last().copied().unwrap_or(0.0);
        if length <= 0.0 || n == 0 {
            return 0.0;
        }
        let zs = self.reference(n);
        let spacing = length / (n + 1) as f64;
        let mut poly = Vec::with_capacity(n + 2);
        poly.push(start);
        for (i, z) in zs.iter().enumerate() {
            let at = (i + 1) as f64 * spacing;
            let k = self.s.partition_point(|&v| v < at).min(self.s.len() - 1);
            poly.push([self.xy[k][0], self.xy[k][1], *z]);
        }
        poly.push(goal);
        let spans = SpanPolynomials::new(poly.len());
        let steps = ((spacing / PROFILE_STEP_M).ceil() as usize).max(4);
        let (low, high) = (p.h_safe + p.buffer, ceiling(p));
        let mut worst: f64 = 0.0;
        for sp in 0..spans.len() {
            let c = spans.coefficients(sp, &poly);
            for k in 0..=steps {
                let q = cubic_point(&c, k as f64 / steps as f64);
                let near = |e: [f64; 3]| (q[0] - e[0]).hypot(q[1] - e[1]) < ends;
                if near(start) || near(goal) {
                    continue;
                }
                let agl = q[2] - surface.height(q[0], q[1]);
                worst = worst.max(low - agl).max(agl - high);
            }
        }
        worst
    }
}

/// The lowest altitudes at or above `target` whose climbs stay within
/// `up` and descents within `down` (slopes, dz per horizontal metre)
/// between consecutive samples at arcs `s`.
fn feasible(target: &[f64], s: &[f64], up: f64, down: f64) -> Vec<f64> {
    let mut z = target.to_vec();
    // Backward: high enough before each climb.
    for k in (0..z.len().saturating_sub(1)).rev() {
        let ds = s[k + 1] - s[k];
        z[k] = z[k].max(z[k + 1] - up * ds);
    }
    // Forward: high enough after each descent.
    for k in 1..z.len() {
        let ds = s[k] - s[k - 1];
        z[k] = z[k].max(z[k - 1] - down * ds);
    }
    z
}

/// Free control points a curve needs to follow the band along the guide:
/// the fewest of `n0` and up from there (by a quarter each step, at most
/// `n_max`) whose reference curve keeps within the band to `tolerance`
/// metres; `n_max` when none does. The rule that makes the count follow
/// the terrain's detail rather than the route's length alone.
#[allow(clippy::too_many_arguments)]
pub fn control_points(
    profile: &Profile,
    surface: &dyn Surface,
    start: [f64; 3],
    goal: [f64; 3],
    p: &FlightParams,
    n0: usize,
    n_max: usize,
    tolerance: f64,
) -> usize {
    let ends = 3.0 * p.h_safe;
    let mut n = n0.min(n_max).max(1);
    loop {
        if n >= n_max || profile.miss(surface, start, goal, n, p, ends) <= tolerance {
            return n.min(n_max);
        }
        n = (n + n.div_ceil(4)).min(n_max);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ridge 300 m high and 600 m wide at x = 1000 on flat ground.
    struct Ridge;
    impl Surface for Ridge {
        fn height(&self, x: f64, _y: f64) -> f64 {
            300.0 * (-((x - 1000.0) / 300.0).powi(2)).exp()
        }
    }

    fn params(max_agl: f64, up: f64, down: f64) -> FlightParams {
        FlightParams {
            h_safe: 30.0,
            buffer: 0.5,
            spacing: 10.0,
            size: [2000.0, 100.0],
            max_climb_slope: up,
            max_descent_slope: down,
            max_agl,
        }
    }

    #[test]
    fn the_profile_keeps_the_band_and_the_slopes() {
        let p = params(120.0, 1.0, 1.0);
        let prof = Profile::along(&Ridge, &Ridge, &[[0.0, 50.0], [2000.0, 50.0]], &p);
        assert!(prof.first_break(120.0).is_none());
        for k in 0..prof.s.len() {
            let agl = prof.z[k] - prof.ground[k];
            assert!(
                (30.5..=120.0 - 0.5 - BAND_MARGIN).contains(&agl),
                "{k}: {agl}"
            );
            if k > 0 {
                let slope = (prof.z[k] - prof.z[k - 1]) / (prof.s[k] - prof.s[k - 1]);
                assert!((-1.0 - 1e-9..=1.0 + 1e-9).contains(&slope), "{k}: {slope}");
            }
        }
    }

    #[test]
    fn a_descent_steeper_than_the_vehicle_breaks_the_band_beyond_the_ridge() {
        // Descending at 0.1 the vehicle stays far above the ground falling
        // 300 m within about 500 m: the break is past the crest.
        let p = params(120.0, 1.0, 0.1);
        let prof = Profile::along(&Ridge, &Ridge, &[[0.0, 50.0], [2000.0, 50.0]], &p);
        let b = prof.first_break(120.0).expect("a break");
        assert!(b.at[0] > 1000.0 && b.at[0] < 1600.0, "{b:?}");
        assert!(b.agl > 120.0, "{b:?}");
    }

    #[test]
    fn finer_ground_needs_more_control_points() {
        let p = params(120.0, 1.0, 1.0);
        let prof = Profile::along(&Ridge, &Ridge, &[[0.0, 50.0], [2000.0, 50.0]], &p);
        let start = [0.0, 50.0, 30.0];
        let goal = [2000.0, 50.0, 30.0];
        let n = control_points(&prof, &Ridge, start, goal, &p, 2, 100, 0.0);
        assert!(n > 2 && n < 100, "{n}");
        assert!(prof.miss(&Ridge, start, goal, n, &p, 90.0) <= 0.0);
        assert!(prof.miss(&Ridge, start, goal, 2, &p, 90.0) > 0.0);
    }
}
