//! The legs a mission is flown as, and where they stand over the terrain:
//! the flight points in order, the obstacle surface under a point, where a
//! straight leg crosses an obstacle cylinder, the clearance a leg must
//! keep, the heading change between legs and the speed each leg is flown at.
//!
//! The judge ([`super::check`]), margin repair and the speed and shape
//! checks all take these from here, so they agree on what a leg is.
//! Positions are map metres [x east, y north, z up above the datum];
//! angles are degrees, speeds m/s.

use super::{Surroundings, SAMPLE_STEP_M};
use crate::mission::model::{Item, MapPoint, Mission};

/// A point the vehicle flies through, with the item it belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FlightPoint {
    /// 1-based item number.
    pub item: usize,
    /// Index into `Mission::items`.
    pub index: usize,
    /// Where.
    pub at: MapPoint,
}

/// The flight points of a mission in order: TAKEOFF (its top), waypoints,
/// loiter points, other positioned items, and for a LAND the point above it
/// at the previous altitude. The vertical takeoff and landing are not
/// between flight points, so they are never judged as legs.
/// How far, horizontally, a LAND item may lie from the point before it and
/// still be the descent straight down from there, metres.
const LAND_ABOVE_M: f64 = 0.5;

pub(crate) fn flight_points(mission: &Mission) -> Vec<FlightPoint> {
    let mut pts: Vec<FlightPoint> = Vec::new();
    for (index, item) in mission.items.iter().enumerate() {
        let at = match item {
            Item::Land { at } => match pts.last() {
                // Flown at the current altitude to above the land point,
                // then straight down; nothing to fly when already above it
                // (within LAND_ABOVE_M: a position written to a file and read
                // back moves by centimetres).
                Some(prev) if prev.at.horizontal_distance(at.map) > LAND_ABOVE_M => MapPoint {
                    z: prev.at.z,
                    ..at.map
                },
                _ => continue,
            },
            other => match other.position() {
                Some(p) => p.map,
                None => continue,
            },
        };
        pts.push(FlightPoint {
            item: index + 1,
            index,
            at,
        });
    }
    pts
}

/// The obstacle surface at (x, y): the terrain, or the top of an obstacle
/// cylinder containing the point if higher. Also says whether a cylinder
/// sets it. Inside means strictly within the radius, as the planner's
/// metrics define it.
pub(crate) fn ceiling(world: &Surroundings<'_>, x: f64, y: f64) -> (f64, bool) {
    let ground = world.surface.height(x, y);
    let top = world
        .obstacles
        .iter()
        .filter(|o| (x - o.x).powi(2) + (y - o.y).powi(2) < o.radius * o.radius)
        .map(|o| o.height)
        .fold(f64::NEG_INFINITY, f64::max);
    if top > ground {
        (top, true)
    } else {
        (ground, false)
    }
}

/// Where the straight leg a-b passes over or through each cylinder's disc:
/// the lowest point of the leg inside the disc (the leg's height is linear,
/// so it is where the leg enters or leaves it) and its height above the
/// cylinder's top, metres. Exact: no cylinder edge can fall between samples.
pub(crate) fn leg_over_cylinders(
    world: &Surroundings<'_>,
    a: MapPoint,
    b: MapPoint,
) -> Vec<(f64, MapPoint)> {
    let (pa, pb) = ([a.x, a.y, a.z], [b.x, b.y, b.z]);
    world
        .obstacles
        .iter()
        .filter_map(|o| crate::terrain::obstacles::chord_over_top(pa, pb, o))
        .map(|(c, p)| {
            (
                c,
                MapPoint {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                },
            )
        })
        .collect()
}

/// The parameters t in [0, 1] at which the leg a-b enters and leaves each
/// cylinder's disc, with the cylinder's top, metres.
pub(crate) fn leg_cylinder_crossings(
    world: &Surroundings<'_>,
    a: MapPoint,
    b: MapPoint,
) -> Vec<(f64, f64)> {
    let (pa, pb) = ([a.x, a.y, a.z], [b.x, b.y, b.z]);
    let mut out = Vec::new();
    for o in world.obstacles {
        if let Some((t0, t1)) = crate::terrain::obstacles::chord_inside(pa, pb, o) {
            out.push((t0, o.height));
            out.push((t1, o.height));
        }
    }
    out
}

/// The lowest point of each leg between flight points `pts` over the
/// obstacle surface, sampled every [`SAMPLE_STEP_M`] from end to end.
/// The legs are sampled on the cores there are, and come in leg order.
pub(crate) fn lowest_on_legs(world: &Surroundings<'_>, pts: &[FlightPoint]) -> Vec<LegLowest> {
    use rayon::prelude::*;
    (0..pts.len().saturating_sub(1))
        .into_par_iter()
        .map(|leg| {
            let (a, b) = (pts[leg].at, pts[leg + 1].at);
            let n = leg_intervals(a, b, SAMPLE_STEP_M);
            let at = |k: usize| {
                let p = a.lerp(b, k as f64 / n as f64);
                let (top, is_obstacle) = ceiling(world, p.x, p.y);
                (p.z - top, p, is_obstacle)
            };
            // The same comparisons as one sample after another: `worst`
            // starts at the first sample, `least` at infinity (a NaN
            // clearance never replaces either).
            let first = at(0);
            let lower = |low: f64, c: f64| if c < low { c } else { low };
            let (worst, least) = (1..=n).map(at).fold(
                (first, lower(f64::INFINITY, first.0)),
                |(worst, least), s| (if s.0 < worst.0 { s } else { worst }, lower(least, s.0)),
            );
            LegLowest {
                samples: n + 1,
                worst,
                least,
            }
        })
        .collect()
}

/// A leg's samples over the obstacle surface, as [`lowest_on_legs`] finds
/// them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LegLowest {
    /// How many.
    pub samples: usize,
    /// The first of the lowest, starting from the first sample: its
    /// clearance, the point, and whether an obstacle sets the surface
    /// there.
    pub worst: (f64, MapPoint, bool),
    /// The least clearance of any sample that has one (infinite when none
    /// has: NaN is no clearance).
    pub least: f64,
}

/// Clearance of a point: height above the obstacle surface, metres.
pub(crate) fn clearance(world: &Surroundings<'_>, p: MapPoint) -> f64 {
    p.z - ceiling(world, p.x, p.y).0
}

/// Clearance a leg must keep: h_safe, or less where the leg touches the
/// start or the goal and that point itself sits lower.
pub(crate) fn leg_margin(
    world: &Surroundings<'_>,
    h_safe: f64,
    pts: &[FlightPoint],
    leg: usize,
) -> f64 {
    let mut m = h_safe;
    if leg == 0 {
        m = m.min(clearance(world, pts[0].at));
    }
    if leg + 2 == pts.len() {
        m = m.min(clearance(world, pts[pts.len() - 1].at));
    }
    m
}

/// Number of sample intervals on a leg so that samples are <= SAMPLE_STEP_M apart.
pub(crate) fn leg_intervals(a: MapPoint, b: MapPoint, step: f64) -> usize {
    ((a.distance(b) / step).ceil() as usize).clamp(1, 1_000_000)
}

/// Change of heading at `b` between the legs `a`-`b` and `b`-`c`, degrees;
/// `None` when either leg is vertical (it has no heading). Turns are
/// changes of heading: the vertical kink at a hilltop is the climb and
/// descent rules' business.
pub(crate) fn heading_change_deg(a: MapPoint, b: MapPoint, c: MapPoint) -> Option<f64> {
    let d1 = [b.x - a.x, b.y - a.y];
    let d2 = [c.x - b.x, c.y - b.y];
    let n1 = d1[0].hypot(d1[1]);
    let n2 = d2[0].hypot(d2[1]);
    if n1 < 1e-6 || n2 < 1e-6 {
        return None;
    }
    let cos = ((d1[0] * d2[0] + d1[1] * d2[1]) / (n1 * n2)).clamp(-1.0, 1.0);
    Some(cos.acos().to_degrees())
}

/// The horizontal speed each leg between consecutive flight points is
/// flown at: the cruise speed until a DO_CHANGE_SPEED, which takes effect
/// on the leg after the flight point it follows (the autopilot runs DO
/// items once it has reached the previous waypoint).
pub(crate) fn leg_speeds(mission: &Mission, pts: &[FlightPoint], cruise: f64) -> Vec<f64> {
    pts.windows(2)
        .map(|w| {
            mission.items[..w[1].index]
                .iter()
                .rev()
                .find_map(|i| match i {
                    Item::ChangeSpeed { speed_mps } if *speed_mps > 0.0 => Some(*speed_mps),
                    _ => None,
                })
                .unwrap_or(cruise)
        })
        .collect()
}
