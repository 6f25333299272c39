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
#[non_exhaustive]
pub enum SamplingError {
    /// A spacing or tolerance is unusable.
    #[error("cannot sample waypoints: {0}")]
    BadSetting(String),
    /// The curve has non-finite points.
    #[error("cannot sample waypoints: the path has a non-finite point at u = {0}")]
    NonFinite(f64),
}

/// Distance from `p` to the segment `a`-`b`, metres.
pub(crate) fn distance_to_segment(p: MapPoint, a: MapPoint, b: MapPoint) -> f64 {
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
pub(crate) trait Curve: Sync {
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
pub(crate) fn sample_curve(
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
/// Each step of a coarse pass is divided by its own length, so the points
/// follow the curve's length, not its parameter (whose speed along an
/// optimised path varies from stretch to stretch): one point per
/// [`DENSE_STEP_M`] of length (spread wider only where that would pass
/// [`MAX_DENSE`]), plus at most one per coarse step and one for the end.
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

/// Fewest batches a thread takes: below 16 x 256 points, spreading the
/// work costs more than it saves.
const PAR_MIN_BATCHES: usize = 16;

/// The curve at each of the parameters `u` (on all cores); an error names
/// the first u where it is not finite.
fn points_at(curve: &dyn Curve, u: &[f64]) -> Result<Vec<MapPoint>, SamplingError> {
    // Zeros as arrays come from the allocator already zeroed, untouched (a
    // vector of zero map points would be written in full first, one more
    // pass over the whole output), so the threads below are the first to
    // touch the memory.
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
pub(crate) fn build_mission(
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
mod tests;
