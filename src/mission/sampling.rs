//! Waypoints from the optimised spline, and the mission built on them.
//!
//! An autopilot flies straight legs, so the curve is replaced by a polyline
//! whose vertices lie on it: walking along the curve by arc length, each
//! leg is made as long as it can be while every point of the curve it
//! replaces stays within the chord tolerance of the leg, and never shorter
//! horizontally than the spacing d_min (consecutive waypoints closer than that make
//! autopilots stutter; where the two rules conflict, spacing wins and the
//! leg's chord error is reported). The goal is always the last waypoint.
//! Where the polyline would then turn by more than the vehicle's turn limit
//! (a small loop or hairpin of the spline), waypoints are cut until it does
//! not, and the chord error reported is that of the legs kept.
//!
//! The mission around them: TAKEOFF straight up from home to the start,
//! optionally DO_CHANGE_SPEED to the cruise speed, the waypoints, and the
//! configured ending (LAND below the goal, RTL, or LOITER_TIME at the goal
//! in place of its waypoint).

use super::check::heading_change_deg;
use super::limits::{Ending, VehicleConfig};
use super::model::{Anchor, Item, MapPoint, Mission, Position};
use crate::path::BSpline;
use crate::util::fastmath::{at_least, at_most};
use rayon::prelude::*;

/// Densest the curve is walked, metres between dense samples.
const DENSE_STEP_M: f64 = 0.1;
/// Most dense samples, whatever the path length (bounds memory and time).
const MAX_DENSE: usize = 400_000;

/// Waypoints on a curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    /// From the curve's start to its end, both included.
    pub points: Vec<MapPoint>,
    /// Largest distance from the curve to its leg, metres.
    pub max_chord_error: f64,
    /// Waypoints cut where the polyline turned by more than the limit.
    pub cut: usize,
}

/// Why waypoints cannot be sampled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SamplingError {
    /// A spacing or tolerance is unusable.
    #[error("cannot sample waypoints: {0}")]
    BadSetting(String),
    /// The curve has non-finite points.
    #[error("cannot sample waypoints: the path has a non-finite point at u = {0}")]
    NonFinite(f64),
}

/// Distance from `p` to the segment `a`-`b`, metres.
pub fn distance_to_segment(p: MapPoint, a: MapPoint, b: MapPoint) -> f64 {
    p.distance(nearest_on_segment(p, a, b))
}

/// The point of the segment `a`-`b` nearest to `p`.
fn nearest_on_segment(p: MapPoint, a: MapPoint, b: MapPoint) -> MapPoint {
    let (dx, dy, dz) = (b.x - a.x, b.y - a.y, b.z - a.z);
    let len2 = dx * dx + dy * dy + dz * dz;
    let t = if len2 > 0.0 {
        (((p.x - a.x) * dx + (p.y - a.y) * dy + (p.z - a.z) * dz) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a.lerp(b, t)
}

/// The square of the distance from `p` to the segment `a`-`b`, without
/// `hypot`.
fn squared_distance_to_segment(p: MapPoint, a: MapPoint, b: MapPoint) -> f64 {
    let c = nearest_on_segment(p, a, b);
    let (dx, dy, dz) = (c.x - p.x, c.y - p.y, c.z - p.z);
    dx * dx + dy * dy + dz * dz
}

/// Exactly `distance_to_segment(p, a, b) <= tol`, but decided from the
/// squared distance wherever that is clear by far more than rounding (the
/// exact distance goes through `hypot`, the sampler's largest cost).
fn within_segment(p: MapPoint, a: MapPoint, b: MapPoint, tol: f64) -> bool {
    let q = squared_distance_to_segment(p, a, b);
    let tol2 = tol * tol;
    if q < tol2 * (1.0 - 1e-9) {
        true
    } else if q > tol2 * (1.0 + 1e-9) {
        false
    } else {
        distance_to_segment(p, a, b) <= tol
    }
}

/// A curve u in [0, 1] -> map point that threads can share: a closure, or
/// a [`BSpline`], which evaluates several points at once.
pub trait Curve: Sync {
    /// The point at u.
    fn at(&self, u: f64) -> MapPoint;

    /// `out[i] = self.at(u[i])` for every i, as `[x, y, z]`.
    fn at_each(&self, u: &[f64], out: &mut [[f64; 3]]) {
        for (o, &u) in out.iter_mut().zip(u) {
            *o = self.at(u).to_array();
        }
    }
}

impl<F: Fn(f64) -> MapPoint + Sync> Curve for F {
    fn at(&self, u: f64) -> MapPoint {
        self(u)
    }
}

impl Curve for BSpline {
    fn at(&self, u: f64) -> MapPoint {
        let p = self.point(u);
        MapPoint::from_array([p.x, p.y, p.z])
    }

    fn at_each(&self, u: &[f64], out: &mut [[f64; 3]]) {
        self.each_point(u, |i, p| out[i] = [p.x, p.y, p.z]);
    }
}

/// Sample waypoints on `curve` (u in [0, 1] -> map point) with consecutive
/// waypoints at least `d_min` apart and legs within `chord_tol` of the curve,
/// then cut out the waypoints where the polyline would turn by more than
/// `max_turn_deg` (180 keeps them all).
pub fn sample_curve(
    curve: &dyn Curve,
    d_min: f64,
    chord_tol: f64,
    max_turn_deg: f64,
) -> Result<Sampled, SamplingError> {
    if !d_min.is_finite() || d_min < 0.0 {
        return Err(SamplingError::BadSetting(format!(
            "d_min {d_min} must be >= 0"
        )));
    }
    if !chord_tol.is_finite() || chord_tol <= 0.0 {
        return Err(SamplingError::BadSetting(format!(
            "chord tolerance {chord_tol} must be > 0"
        )));
    }
    let dense = densify(curve)?;
    let n = dense.len();
    let blocks = Blocks::new(&dense);
    let chord_ok = |i: usize, j: usize| blocks.within(&dense, i, j, chord_tol);
    let mut idx = vec![0usize];
    let mut i = 0;
    while i < n - 1 {
        // Furthest j whose leg stays within the tolerance: double the leg
        // until it breaks, then bisect between the last good and the first
        // bad end (lo stays good, hi stays bad), O(L log L) on long legs.
        let mut lo = i + 1;
        let mut step = 1;
        let mut hi = loop {
            let next = (lo + step).min(n - 1);
            if next == lo {
                break n; // reached the goal; no bad end
            }
            if chord_ok(i, next) {
                lo = next;
                step *= 2;
            } else {
                break next;
            }
        };
        if hi == n {
            hi = lo + 1;
        }
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if chord_ok(i, mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let mut j = lo;
        // Spacing wins over the tolerance where they conflict. It is kept
        // horizontally, so that margin repair (which only raises
        // waypoints) can never bring two waypoints closer than d_min.
        while j + 1 < n && dense[i].horizontal_distance(dense[j]) < d_min {
            j += 1;
        }
        idx.push(j);
        i = j;
    }
    // The last leg may have ended short of d_min at the goal: drop the
    // waypoints before it until the leg into the goal keeps the spacing, and
    // if the merged leg is then too far from the curve, put one waypoint
    // back halfway along the arc when both halves keep the spacing.
    let mut merged = false;
    while idx.len() > 2 {
        let last = idx.len() - 1;
        if dense[idx[last - 1]].horizontal_distance(dense[idx[last]]) >= d_min {
            break;
        }
        idx.remove(last - 1);
        merged = true;
    }
    if merged {
        let (a, b) = (idx[idx.len() - 2], idx[idx.len() - 1]);
        if !chord_ok(a, b) {
            let arc = arc_lengths(&dense[..=b]);
            let half = (arc[a] + arc[b]) / 2.0;
            let m =
                (a..=b).min_by(|&p, &q| (arc[p] - half).abs().total_cmp(&(arc[q] - half).abs()));
            if let Some(m) = m {
                if dense[a].horizontal_distance(dense[m]) >= d_min
                    && dense[m].horizontal_distance(dense[b]) >= d_min
                {
                    idx.insert(idx.len() - 1, m);
                }
            }
        }
    }
    let cut = cut_turnbacks(&dense, &mut idx, max_turn_deg, d_min);
    let max_chord_error = idx
        .windows(2)
        .map(|w| chord_error(&dense[w[0]..=w[1]]))
        .fold(0.0, f64::max);
    Ok(Sampled {
        points: idx.iter().map(|&k| dense[k]).collect(),
        max_chord_error,
        cut,
    })
}

/// The arc length along `dense` from its first point to each point.
fn arc_lengths(dense: &[MapPoint]) -> Vec<f64> {
    let mut arc = vec![0.0; dense.len()];
    for i in 1..dense.len() {
        arc[i] = arc[i - 1] + dense[i - 1].distance(dense[i]);
    }
    arc
}

/// Dense points a leg's chord test can pass or fail by whole blocks of.
const BLOCK: usize = 32;

/// A sphere around each whole block of [`BLOCK`] dense points, so that the
/// chord test of a leg (run on every leg the walk tries, most of them long)
/// decides a block at once where its sphere is clearly inside or outside
/// the tolerance, and looks at the points only where it is not.
struct Blocks {
    centre: Vec<MapPoint>,
    radius: Vec<f64>,
    /// Metres the sphere tests keep clear of the tolerance for rounding in
    /// the centres, radii and distances (far more than it can be).
    slack: f64,
}

impl Blocks {
    /// Over finite points (the sampler's are checked): `at_least` and
    /// `at_most` are then `f64::max` and `min`, in one instruction each.
    fn new(dense: &[MapPoint]) -> Blocks {
        let blocks = dense.len() / BLOCK;
        let (mut centre, mut radius) = (Vec::with_capacity(blocks), Vec::with_capacity(blocks));
        let mut scale = 1.0f64;
        for block in dense.chunks_exact(BLOCK) {
            let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for p in block {
                let v = p.to_array();
                for k in 0..3 {
                    lo[k] = at_most(v[k], lo[k]);
                    hi[k] = at_least(v[k], hi[k]);
                    scale = at_least(v[k].abs(), scale);
                }
            }
            let mid = |k: usize| lo[k] + (hi[k] - lo[k]) / 2.0;
            let half = |k: usize| (hi[k] - lo[k]) / 2.0;
            centre.push(MapPoint {
                x: mid(0),
                y: mid(1),
                z: mid(2),
            });
            radius.push((half(0).powi(2) + half(1).powi(2) + half(2).powi(2)).sqrt());
        }
        Blocks {
            centre,
            radius,
            slack: 1e-9 * scale,
        }
    }

    /// Exactly whether every point of `dense` strictly between i and j is
    /// within `tol` of the leg from point i to point j (by
    /// [`within_segment`]): a block whose sphere is inside the tolerance
    /// with room to spare passes, one clearly outside fails, and the
    /// points of the rest are tested one by one.
    fn within(&self, dense: &[MapPoint], i: usize, j: usize, tol: f64) -> bool {
        let (a, b) = (dense[i], dense[j]);
        let each = |from: usize, to: usize| {
            dense[from..to]
                .iter()
                .all(|&p| within_segment(p, a, b, tol))
        };
        let (first, end) = (i + 1, j);
        let whole = first.div_ceil(BLOCK)..end / BLOCK;
        if whole.is_empty() {
            return each(first, end.max(first));
        }
        let sure_in = tol * (1.0 - 1e-6) - self.slack;
        let sure_out = tol * (1.0 + 1e-6) + self.slack;
        each(first, whole.start * BLOCK)
            && whole.clone().all(|k| {
                // Not `distance_to_segment`'s `hypot`: a square root is
                // within a few units in the last place of it, far inside
                // the slack.
                let d = squared_distance_to_segment(self.centre[k], a, b).sqrt();
                let r = self.radius[k];
                if d + r < sure_in {
                    true
                } else if d - r > sure_out {
                    false
                } else {
                    each(k * BLOCK, (k + 1) * BLOCK)
                }
            })
            && each(whole.end * BLOCK, end)
    }
}

/// The largest [`distance_to_segment`] of the points of `leg` from the
/// segment between its ends, exactly, with `hypot` taken only for the
/// points whose squared distance is within rounding of the largest.
fn chord_error(leg: &[MapPoint]) -> f64 {
    let (Some(&a), Some(&b)) = (leg.first(), leg.last()) else {
        return 0.0;
    };
    let squared: Vec<f64> = leg
        .iter()
        .map(|&p| squared_distance_to_segment(p, a, b))
        .collect();
    // Finite and never negative: `at_least` is `f64::max` here.
    let most = squared.iter().fold(0.0, |m, &q| at_least(q, m));
    // Outside normal magnitudes the relative margin below means nothing.
    let all = !(1e-280..1e280).contains(&most);
    leg.iter()
        .zip(&squared)
        .filter(|&(_, &q)| all || q >= most * (1.0 - 1e-9))
        .map(|(&p, _)| distance_to_segment(p, a, b))
        .fold(0.0, f64::max)
}

/// Drop the waypoints (indices into `dense`) where the polyline turns by
/// more than `max_turn_deg`, worst first, keeping the first and the last
/// and the spacing `d_min` between the rest. Such turns come from a small
/// loop or hairpin of the spline, which an autopilot would fly as a stop
/// and a reversal; the shortcut leg replaces it (margin repair then keeps
/// it clear of the terrain like any other leg). Returns how many went.
fn cut_turnbacks(dense: &[MapPoint], idx: &mut Vec<usize>, max_turn_deg: f64, d_min: f64) -> usize {
    let mut cut = 0;
    loop {
        let worst = (1..idx.len().saturating_sub(1))
            .filter_map(|k| {
                heading_change_deg(dense[idx[k - 1]], dense[idx[k]], dense[idx[k + 1]])
                    .map(|turn| (k, turn))
            })
            .filter(|&(_, turn)| turn > max_turn_deg)
            .max_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = worst else {
            return cut;
        };
        idx.remove(k);
        cut += 1;
        // The joined leg may be shorter than d_min: drop its far end, or
        // its near end when the far end is the goal.
        while let Some(j) = (0..idx.len() - 1)
            .find(|&j| dense[idx[j]].horizontal_distance(dense[idx[j + 1]]) < d_min)
        {
            let drop = if j + 2 < idx.len() {
                j + 1
            } else if j > 0 {
                j
            } else {
                break;
            };
            idx.remove(drop);
            cut += 1;
        }
    }
}

/// Parameters of the coarse pass of [`densify`].
const COARSE: usize = 2000;

/// The curve at parameters dense enough that no two samples are more than
/// about [`DENSE_STEP_M`] apart along it (at most [`MAX_DENSE`] samples).
/// Each step of a coarse pass is divided by its own length: the parameter
/// runs 16 times faster on some stretches of an optimised path than on
/// others, and dividing every step as finely as the fastest took nine
/// times the points on the paper's path.
fn densify(curve: &dyn Curve) -> Result<Vec<MapPoint>, SamplingError> {
    let coarse_u: Vec<f64> = (0..=COARSE).map(|k| k as f64 / COARSE as f64).collect();
    let coarse = points_at(curve, &coarse_u)?;
    let steps: Vec<f64> = coarse.windows(2).map(|w| w[0].distance(w[1])).collect();
    let total: f64 = steps.iter().sum();
    // Rounding each step's division up adds at most one point per step,
    // and the end is one more.
    let spacing = DENSE_STEP_M.max(total / (MAX_DENSE - COARSE - 1) as f64);
    let mut u = Vec::with_capacity(COARSE + (total / spacing) as usize + 1);
    for (k, len) in steps.iter().enumerate() {
        let parts = at_least((len / spacing).ceil(), 1.0) as usize;
        // j = 0 gives the coarse parameter k / COARSE exactly.
        u.extend((0..parts).map(|j| (k as f64 + j as f64 / parts as f64) / COARSE as f64));
    }
    u.push(1.0);
    if u.len() == coarse.len() {
        return Ok(coarse);
    }
    points_at(curve, &u)
}

/// The curve at each of the parameters `u` (on all cores); an error names
/// the first u where it is not finite.
/// Fewest batches a thread takes: below 16 x 256 points, spreading the
/// work costs more than it saves.
const PAR_MIN_BATCHES: usize = 16;

fn points_at(curve: &dyn Curve, u: &[f64]) -> Result<Vec<MapPoint>, SamplingError> {
    // Zeros as arrays come from the allocator as they are, untouched (a
    // vector of zero map points is written in full first: on a long path
    // that took as long as the curve itself), so the threads below are
    // the first to touch the memory.
    let mut points = vec![[0.0; 3]; u.len()];
    // A batch at a time: the B-spline evaluates several points at once.
    const BATCH: usize = 256;
    points
        .par_chunks_mut(BATCH)
        .with_min_len(PAR_MIN_BATCHES)
        .enumerate()
        .for_each(|(b, out)| {
            let from = b * BATCH;
            curve.at_each(&u[from..from + out.len()], out);
        });
    match points.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
        Some(k) => Err(SamplingError::NonFinite(u[k])),
        // In place: the two have the same size and alignment.
        None => Ok(points.into_iter().map(MapPoint::from_array).collect()),
    }
}

/// Build the mission on sampled waypoints: TAKEOFF to the first point (the
/// start, straight above home), optional DO_CHANGE_SPEED, a WAYPOINT per
/// remaining point (the last is the goal), then the ending. `ground` is the
/// terrain height at a map (x, y).
pub fn build_mission(
    points: &[MapPoint],
    vehicle: &VehicleConfig,
    anchor: Anchor,
    ground: &dyn Fn(f64, f64) -> f64,
) -> Mission {
    let pos = |p: MapPoint| Position::new(p, ground(p.x, p.y));
    let mut items = Vec::with_capacity(points.len() + 3);
    if let Some(&start) = points.first() {
        items.push(Item::Takeoff {
            at: pos(start),
            lift_m: 0.0,
        });
    }
    if vehicle.change_speed {
        items.push(Item::ChangeSpeed {
            speed_mps: vehicle.cruise_speed,
        });
    }
    for &p in points.iter().skip(1) {
        items.push(Item::Waypoint {
            at: pos(p),
            lift_m: 0.0,
        });
    }
    let goal = points.last().map(|&p| pos(p));
    match (vehicle.ending, goal) {
        (Ending::Land, Some(g)) => items.push(Item::Land {
            at: Position::new(
                MapPoint {
                    z: g.ground,
                    ..g.map
                },
                g.ground,
            ),
        }),
        (Ending::Rtl, _) => items.push(Item::ReturnToLaunch),
        (Ending::Loiter, Some(g)) if points.len() > 1 => {
            // Loiter at the goal instead of a separate goal waypoint, so no
            // two items share a position.
            items.pop();
            items.push(Item::LoiterTime {
                at: g,
                seconds: vehicle.loiter_time_s,
                lift_m: 0.0,
            });
        }
        (Ending::Loiter, Some(g)) => items.push(Item::LoiterTime {
            at: g,
            seconds: vehicle.loiter_time_s,
            lift_m: 0.0,
        }),
        (_, None) => {}
    }
    Mission {
        anchor,
        items,
        acceptance_radius: vehicle.acceptance_radius,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::raw::RawHome;

    /// A quarter circle of radius r in the horizontal plane, climbing.
    fn arc(r: f64) -> impl Fn(f64) -> MapPoint {
        move |u: f64| {
            let a = u * std::f64::consts::FRAC_PI_2;
            MapPoint {
                x: r * a.cos(),
                y: r * a.sin(),
                z: 10.0 + 5.0 * u,
            }
        }
    }

    fn check_invariants(s: &Sampled, curve: &dyn Fn(f64) -> MapPoint, d_min: f64, tol: f64) {
        let first = curve(0.0);
        let last = curve(1.0);
        assert!(
            s.points[0].distance(first) < 1e-12,
            "first waypoint is the start"
        );
        assert!(
            s.points.last().unwrap().distance(last) < 1e-12,
            "last waypoint is the goal"
        );
        for w in s.points.windows(2) {
            assert!(
                w[0].horizontal_distance(w[1]) >= d_min - 1e-9,
                "spacing {}",
                w[0].distance(w[1])
            );
        }
        // Independent check of the chord error on a fine parameter grid:
        // every curve point lies within tol of the polyline.
        for k in 0..=5000 {
            let p = curve(k as f64 / 5000.0);
            let d = s
                .points
                .windows(2)
                .map(|w| distance_to_segment(p, w[0], w[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(d <= tol + 1e-6, "curve point {k} is {d} m from the legs");
        }
        assert!(s.max_chord_error <= tol + 1e-9);
    }

    #[test]
    fn arc_sampling_meets_spacing_and_chord_tolerance() {
        let curve = arc(50.0);
        let s = sample_curve(&curve, 5.0, 0.5, 180.0).unwrap();
        check_invariants(&s, &curve, 5.0, 0.5);
        // A chord of a circle of radius r with sagitta 0.5 m is
        // 2 sqrt(2 r 0.5) = 14.1 m: the legs should be near that, not 5 m.
        // Every leg but the remainder at the goal is close to that.
        let legs: Vec<f64> = s.points.windows(2).map(|w| w[0].distance(w[1])).collect();
        for l in &legs[..legs.len() - 1] {
            assert!(*l > 12.0 && *l < 14.5, "leg {l} m; all {legs:?}");
        }
    }

    #[test]
    fn tighter_tolerance_gives_more_waypoints() {
        let curve = arc(50.0);
        let loose = sample_curve(&curve, 1.0, 1.0, 180.0).unwrap();
        let tight = sample_curve(&curve, 1.0, 0.1, 180.0).unwrap();
        check_invariants(&tight, &curve, 1.0, 0.1);
        assert!(tight.points.len() > loose.points.len());
    }

    #[test]
    fn straight_line_is_two_waypoints() {
        let line = |u: f64| MapPoint {
            x: 100.0 * u,
            y: 0.0,
            z: 20.0,
        };
        let s = sample_curve(&line, 5.0, 0.5, 180.0).unwrap();
        assert_eq!(s.points.len(), 2);
        assert!(s.max_chord_error < 1e-9);
    }

    #[test]
    fn spacing_wins_over_tolerance_on_a_tight_curve() {
        // Radius 3 m: within 5 m of arc the chord error exceeds 0.5 m.
        let curve = arc(3.0);
        let s = sample_curve(&curve, 2.0, 0.05, 180.0).unwrap();
        for w in s.points.windows(2) {
            assert!(w[0].horizontal_distance(w[1]) >= 2.0 - 1e-9);
        }
        assert_eq!(s.points.last().copied(), Some(curve(1.0)));
    }

    proptest::proptest! {
        // Each case samples two splines densely; a few dozen cases cover
        // the shapes without slowing the debug test run.
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]

        /// Random cubic B-splines over a 100 m map, as the planner makes
        /// them: first/last waypoints are start/goal, spacing always holds,
        /// and without a spacing rule every leg is within the tolerance.
        #[test]
        fn random_splines_keep_the_invariants(
            ctrl in proptest::collection::vec((0.0f64..100.0, 0.0f64..100.0, 5.0f64..60.0), 10),
            d_min in 1.0f64..8.0,
            tol in 0.2f64..2.0,
        ) {
            use nalgebra::Vector3;
            let mut pts = vec![Vector3::new(10.0, 10.0, 10.0)];
            pts.extend(ctrl.iter().map(|&(x, y, z)| Vector3::new(x, y, z)));
            pts.push(Vector3::new(90.0, 90.0, 30.0));
            let spline = crate::path::BSpline::new(&pts);
            let curve = |u: f64| {
                let p = spline.point(u);
                MapPoint { x: p.x, y: p.y, z: p.z }
            };
            let s = sample_curve(&curve, d_min, tol, 180.0).unwrap();
            proptest::prop_assert!(s.points[0].distance(curve(0.0)) < 1e-9);
            proptest::prop_assert!(s.points.last().unwrap().distance(curve(1.0)) < 1e-9);
            for w in s.points.windows(2) {
                proptest::prop_assert!(w[0].horizontal_distance(w[1]) >= d_min - 1e-9);
            }
            let free = sample_curve(&curve, 0.0, tol, 180.0).unwrap();
            proptest::prop_assert!(free.max_chord_error <= tol + 1e-9, "{}", free.max_chord_error);
            // With a turn limit: no sharper turn is left, spacing still holds.
            let cut = sample_curve(&curve, d_min, tol, 135.0).unwrap();
            for w in cut.points.windows(3) {
                let turn = heading_change_deg(w[0], w[1], w[2]).unwrap_or(0.0);
                proptest::prop_assert!(turn <= 135.0, "turn {turn}");
            }
            for w in cut.points.windows(2) {
                proptest::prop_assert!(w[0].horizontal_distance(w[1]) >= d_min - 1e-9);
            }
            proptest::prop_assert_eq!(cut.points.last().copied(), Some(curve(1.0)));
        }
    }

    #[test]
    fn turn_backs_are_cut_keeping_start_goal_and_spacing() {
        // East to x = 20, back to x = 14, then east again to x = 50: flown
        // as sampled, the vehicle would stop and reverse twice.
        let hairpin = |u: f64| {
            let x = if u < 0.4 {
                50.0 * u
            } else if u < 0.5 {
                20.0 - 60.0 * (u - 0.4)
            } else {
                14.0 + 72.0 * (u - 0.5)
            };
            MapPoint { x, y: 0.0, z: 20.0 }
        };
        let turns = |s: &Sampled| -> Vec<f64> {
            s.points
                .windows(3)
                .filter_map(|w| heading_change_deg(w[0], w[1], w[2]))
                .collect()
        };
        let kept = sample_curve(&hairpin, 5.0, 0.5, 180.0).unwrap();
        assert_eq!(kept.cut, 0);
        assert!(turns(&kept).iter().any(|&t| t > 135.0), "{:?}", kept.points);
        let s = sample_curve(&hairpin, 5.0, 0.5, 135.0).unwrap();
        assert!(s.cut > 0);
        assert!(turns(&s).iter().all(|&t| t <= 135.0), "{:?}", s.points);
        assert_eq!(s.points[0], hairpin(0.0));
        assert_eq!(s.points.last().copied(), Some(hairpin(1.0)));
        for w in s.points.windows(2) {
            assert!(w[0].horizontal_distance(w[1]) >= 5.0 - 1e-9);
        }
        // The chord error is that of the legs actually kept.
        assert!(s.max_chord_error >= 3.0, "{}", s.max_chord_error);
    }

    #[test]
    fn the_fast_tolerance_test_agrees_with_the_distance() {
        let (a, b) = (
            MapPoint {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
            MapPoint {
                x: 10.0,
                y: 3.0,
                z: -2.0,
            },
        );
        for k in 0..20_000 {
            let f = k as f64 / 20_000.0;
            let p = MapPoint {
                x: 12.0 * f - 1.0,
                y: (37.0 * f).sin() * 2.0,
                z: (11.0 * f).cos(),
            };
            let d = distance_to_segment(p, a, b);
            // Tolerances at, just around and away from the distance itself.
            for tol in [
                d,
                d * (1.0 + 1e-15),
                d * (1.0 - 1e-15),
                d * 1.5,
                d * 0.5,
                0.5,
            ] {
                assert_eq!(within_segment(p, a, b, tol), d <= tol, "{p:?} {tol}");
            }
        }
    }

    #[test]
    fn block_tests_and_chord_error_are_those_point_by_point() {
        let point = |x: f64, y: f64, z: f64| MapPoint { x, y, z };
        // A wiggly curve, and one of plateaus and troughs a block long
        // with ramps between (where the spheres are tight against the
        // farthest points, so a sphere test off by 0.1 % gives a wrong
        // answer).
        let wiggle: Vec<MapPoint> = (0..=3000)
            .map(|k| {
                let u = k as f64 / 3000.0;
                point(
                    100.0 * u,
                    40.0 + 3.0 * (20.0 * u).sin(),
                    20.0 + (53.0 * u).cos(),
                )
            })
            .collect();
        let steps: Vec<MapPoint> = (0..=1280)
            .map(|k| {
                let y = match (k / BLOCK) % 4 {
                    0 => (k % BLOCK) as f64 / BLOCK as f64,
                    1 => 1.0,
                    2 => 1.0 - (k % BLOCK) as f64 / BLOCK as f64,
                    _ => 0.0,
                };
                point(1e-4 * k as f64, 2.0 * y, 20.0)
            })
            .collect();
        for (dense, every) in [(&wiggle, 37), (&steps, 4 * BLOCK)] {
            let blocks = Blocks::new(dense);
            for i in (3 * BLOCK..dense.len()).step_by(every) {
                for j in (i + 1..dense.len()).step_by(every - 1).chain([i + every]) {
                    let Some(leg) = dense.get(i..=j) else {
                        continue;
                    };
                    let (a, b) = (dense[i], dense[j]);
                    let error = leg
                        .iter()
                        .map(|&p| distance_to_segment(p, a, b))
                        .fold(0.0, f64::max);
                    assert_eq!(chord_error(leg), error, "{i}..={j}");
                    for tol in [error, error * (1.0 - 1e-15), 0.5, 2.0, 4.0] {
                        let each = dense[i + 1..j]
                            .iter()
                            .all(|&p| within_segment(p, a, b, tol));
                        let by_blocks = blocks.within(dense, i, j, tol);
                        assert_eq!(by_blocks, each, "{i}..{j} {tol}");
                    }
                }
            }
        }
    }

    #[test]
    fn dense_points_follow_the_length_not_the_parameter() {
        // 100 m along x at a speed that grows as u^3 (every stretch of
        // parameter a different length), and a curve too long for the cap.
        let point = |x: f64, y: f64, z: f64| MapPoint { x, y, z };
        let uneven = |u: f64| point(100.0 * u.powi(4), 10.0, 20.0);
        let dense = densify(&uneven).unwrap();
        assert_eq!(dense[0], uneven(0.0));
        assert_eq!(*dense.last().unwrap(), uneven(1.0));
        let gaps: Vec<f64> = dense.windows(2).map(|w| w[1].x - w[0].x).collect();
        assert!(gaps.iter().all(|&g| g > 0.0), "in order along the curve");
        let widest = gaps.iter().copied().fold(0.0, f64::max);
        assert!(widest <= DENSE_STEP_M * 1.01, "widest gap {widest} m");
        // About 1 000 points for the length, at most one more per coarse
        // step; uniform parameters as fine as the fastest stretch would
        // take 4 000.
        assert!(dense.len() <= 1001 + COARSE, "{} points", dense.len());
        let long = |u: f64| point(1e6 * u, 10.0, 20.0);
        let dense = densify(&long).unwrap();
        assert!(dense.len() <= MAX_DENSE, "{} points", dense.len());
        assert_eq!(*dense.last().unwrap(), long(1.0));
    }

    #[test]
    fn bad_settings_are_refused() {
        let curve = arc(10.0);
        assert!(sample_curve(&curve, 5.0, 0.0, 180.0).is_err());
        assert!(sample_curve(&curve, f64::NAN, 0.5, 180.0).is_err());
        let bad = |_u: f64| MapPoint {
            x: f64::NAN,
            y: 0.0,
            z: 0.0,
        };
        assert!(matches!(
            sample_curve(&bad, 1.0, 0.5, 180.0),
            Err(SamplingError::NonFinite(_))
        ));
    }

    #[test]
    fn mission_structure_per_ending() {
        let anchor = Anchor::new(
            RawHome {
                lat: -35.363262,
                lon: 149.165237,
                alt_amsl: 584.0,
            },
            MapPoint {
                x: 0.0,
                y: 0.0,
                z: 0.0,
            },
        )
        .unwrap();
        let pts = [
            MapPoint {
                x: 0.0,
                y: 0.0,
                z: 10.0,
            },
            MapPoint {
                x: 10.0,
                y: 0.0,
                z: 12.0,
            },
            MapPoint {
                x: 20.0,
                y: 0.0,
                z: 14.0,
            },
        ];
        let ground = |_x: f64, _y: f64| 1.0;
        let mut v = VehicleConfig {
            change_speed: true,
            ..Default::default()
        };
        let m = build_mission(&pts, &v, anchor, &ground);
        let names: Vec<String> = m.items.iter().map(Item::name).collect();
        assert_eq!(
            names,
            ["TAKEOFF", "DO_CHANGE_SPEED", "WAYPOINT", "WAYPOINT", "LAND"]
        );
        assert!(matches!(m.items[4], Item::Land { at } if at.map.z == 1.0 && at.map.x == 20.0));
        v.change_speed = false;
        v.ending = Ending::Loiter;
        let m = build_mission(&pts, &v, anchor, &ground);
        let names: Vec<String> = m.items.iter().map(Item::name).collect();
        assert_eq!(names, ["TAKEOFF", "WAYPOINT", "LOITER_TIME"]);
        v.ending = Ending::Rtl;
        let m = build_mission(&pts, &v, anchor, &ground);
        assert_eq!(m.items.last(), Some(&Item::ReturnToLaunch));
    }
}
