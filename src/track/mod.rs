//! Judging a flown track against its plan: what the vehicle actually did,
//! from its own position reports, held to the plan's ground, obstacles,
//! fence and legs, independently of the plan's own verdicts.
//!
//! A track is the vehicle's positions ([`Sample`]: WGS84 latitude and
//! longitude, altitude above mean sea level, vehicle clock) placed on the
//! plan's map with the plan's anchor (home), and judged on straight
//! segments between consecutive samples, each sampled at most
//! [`STEP_M`] apart:
//! - clearance above the plan's exact ground (the DEM for a DEM mission)
//!   and above the tops of obstacle cylinders and flat-topped polygons it
//!   passes over, against h_safe; as `dhole check` does for the mission, a
//!   point whose nearest planned leg starts at the take-off point or ends
//!   at the goal is held to the lower of h_safe and that point's planned
//!   clearance, and the vertical climb and descent over the take-off and
//!   landing spots (within `land_radius_m`) are held only to staying above
//!   the ground;
//! - no point inside a no-fly zone or an exclusion zone, or outside an
//!   inclusion zone;
//! - the largest distance from the planned legs (the vertical take-off,
//!   the straight legs between the mission's positions, the horizontal leg
//!   to above the landing point and the vertical descent); a terrain-frame
//!   leg is the leg as the vehicle flies it over its terrain grid
//!   ([`PlannedFlight::flown`]), not the straight line;
//! - the flight time from take-off to touchdown on the vehicle's clock,
//!   against the plan's estimate;
//! - touchdown within `land_radius_m` of the goal.
//!
//! Take-off is the first sample more than [`AIRBORNE_M`] above the
//! altitude the vehicle stood at before. Touchdown is the first sample,
//! after the track last entered the landing column, within [`REST_M`] of
//! the plan's ground or of the altitude the vehicle ends the log at (a
//! simulator whose own ground is flat at home altitude stops there,
//! wherever the plan's ground is); for a track that never comes back to
//! the goal, where the vehicle came to its final rest.

use crate::mission::fence::{Fence, Side};
use crate::mission::formats::plan_json::WaypointRecord;
use crate::mission::model::{Anchor, MapPoint};
use crate::terrain::obstacles::Top;
use crate::terrain::{Ground, Surface};
use std::fmt::Write as _;

/// Longest distance between judged points along the track, metres.
pub const STEP_M: f64 = 0.5;
/// Height above its standing altitude at which the vehicle counts as
/// airborne, metres.
pub const AIRBORNE_M: f64 = 0.5;

/// Within this of the plan's ground, or of the altitude it ends the log
/// at, the vehicle has touched down, metres: a fifth of a second of
/// ArduCopter's final descent (0.5 m/s) at 5 position reports a second.
pub const REST_M: f64 = 0.2;

/// One position report of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Vehicle clock (time since boot), seconds.
    pub t_s: f64,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, metres.
    pub alt_amsl_m: f64,
    /// Altitude above home, metres.
    pub relative_alt_m: f64,
    /// The vehicle was armed.
    pub armed: bool,
}

/// What a track is held to.
#[derive(Debug, Clone, PartialEq)]
pub struct Criteria {
    /// Clearance above terrain and obstacle tops, metres.
    pub h_safe: f64,
    /// Slack on the clearance and ground rules, metres (altitude noise of
    /// the position reports).
    pub tolerance_m: f64,
    /// Radius of the take-off and landing columns, and the largest
    /// horizontal distance of touchdown from the goal, metres.
    pub land_radius_m: f64,
    /// Largest distance allowed from the planned legs, metres.
    pub max_deviation_m: f64,
    /// Largest relative difference of the flown time from the estimate
    /// (0.1 = 10 %).
    pub time_tolerance: f64,
    /// The log comes from a simulator whose ground is flat at home
    /// altitude: what the track does after touchdown is not judged.
    pub flat_ground_sim: bool,
}

/// The plan a track is judged against.
pub struct PlannedFlight<'a> {
    /// The exact ground with its obstacles.
    pub ground: &'a Ground,
    /// Places the map at its home.
    pub anchor: &'a Anchor,
    /// The mission items with their map positions.
    pub waypoints: &'a [WaypointRecord],
    /// The fence, if any.
    pub fence: Option<&'a Fence>,
    /// Estimated flight time, take-off to landing, seconds.
    pub estimate_s: Option<f64>,
    /// Legs the vehicle does not fly straight (terrain-frame legs, see
    /// [`crate::apterrain::flown::flown_polylines`]): each the points of
    /// the leg as flown, from its start to its end. A planned leg whose
    /// ends match one of these (horizontally, within a metre) is judged
    /// by its distance from this polyline instead of the straight line.
    pub flown: &'a [Vec<MapPoint>],
}

/// A point of the track, where it happened.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct At {
    /// Map point, metres.
    pub map: MapPoint,
    /// Seconds after take-off.
    pub t_s: f64,
}

/// The least clearance margin of the track.
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    /// Height above the surface under it, metres.
    pub clearance_m: f64,
    /// What the point was held to there, metres.
    pub required_m: f64,
    /// "terrain" or the obstacle's name.
    pub over: String,
    /// Where.
    pub at: At,
}

/// A fence or no-fly zone broken by the track.
#[derive(Debug, Clone, PartialEq)]
pub struct ZoneEntry {
    /// Zone name.
    pub zone: String,
    /// Entered a no-fly zone (true) or left an inclusion zone (false).
    pub entered: bool,
    /// The first point on the wrong side.
    pub first: At,
    /// Judged points on the wrong side.
    pub points: usize,
}

/// The verdict on a track.
#[derive(Debug, Clone, PartialEq)]
pub struct Judgement {
    /// Samples in the log, and the ones judged (take-off to touchdown).
    pub samples: usize,
    /// Samples from take-off to touchdown.
    pub flown_samples: usize,
    /// Take-off, seconds on the vehicle clock.
    pub takeoff_s: Option<f64>,
    /// Touchdown, seconds on the vehicle clock.
    pub touchdown_s: Option<f64>,
    /// Take-off to touchdown, seconds.
    pub flight_time_s: Option<f64>,
    /// The plan's estimate, seconds.
    pub estimate_s: Option<f64>,
    /// Least clearance margin (clearance - required), outside the columns.
    pub least: Option<Clearance>,
    /// Lowest point below the ground or an obstacle top anywhere in flight
    /// (the columns included), metres: negative is a collision.
    pub lowest_above_surface: Option<Clearance>,
    /// Zone entries.
    pub zones: Vec<ZoneEntry>,
    /// Largest distance from the planned legs, metres, and where.
    pub max_deviation: Option<(f64, At)>,
    /// Touchdown's horizontal distance from the goal, metres.
    pub touchdown_from_goal_m: Option<f64>,
    /// Height of touchdown above the plan's ground, metres.
    pub touchdown_above_ground_m: Option<f64>,
    /// Deepest point below the plan's ground after touchdown, metres
    /// (positive = below), when judged.
    pub after_touchdown_below_m: Option<f64>,
    /// The log ends with the vehicle disarmed (None: no HEARTBEAT).
    pub disarmed: Option<bool>,
    /// The criteria applied.
    pub criteria: Criteria,
}

/// What is wrong with a track or a plan to judge it by.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TrackError {
    /// No position report.
    #[error("no GLOBAL_POSITION_INT with a position from the vehicle")]
    NoPositions,
    /// A position report with a non-finite or impossible value.
    #[error("position report {index}: {reason}")]
    BadSample {
        /// 0-based.
        index: usize,
        /// Why.
        reason: String,
    },
    /// The plan has no mission legs.
    #[error("plan.json: key `waypoints`: no positioned mission items to judge the track against")]
    NoLegs,
}

/// A named check line: what, whether it passed, and the figures.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Short name.
    pub name: &'static str,
    /// None: reported, not judged.
    pub passed: Option<bool>,
    /// The figures.
    pub text: String,
}

/// The planned legs as a polyline of map points, in flight order: the
/// ground below the take-off point, the take-off point, every positioned
/// item, above the landing point at the previous altitude, the landing
/// point. Also where the first and last flight points are.
fn planned_polyline(
    waypoints: &[WaypointRecord],
    ground: &dyn Surface,
) -> Result<Vec<MapPoint>, TrackError> {
    const TAKEOFF: u16 = 22;
    const LAND: u16 = 21;
    let mut pts: Vec<MapPoint> = Vec::new();
    for w in waypoints {
        let Some(p) = w.local else { continue };
        let p = MapPoint::from_array(p);
        if w.command == TAKEOFF && pts.is_empty() {
            pts.push(MapPoint {
                z: ground.height(p.x, p.y),
                ..p
            });
        }
        if w.command == LAND {
            if let Some(prev) = pts.last().copied() {
                pts.push(MapPoint { z: prev.z, ..p });
            }
        }
        pts.push(p);
    }
    if pts.len() < 2 {
        return Err(TrackError::NoLegs);
    }
    Ok(pts)
}

/// Distance from p to the segment a-b, metres.
fn to_segment(p: MapPoint, a: MapPoint, b: MapPoint) -> f64 {
    let d = [b.x - a.x, b.y - a.y, b.z - a.z];
    let w = [p.x - a.x, p.y - a.y, p.z - a.z];
    let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    let t = if dd > 0.0 {
        ((w[0] * d[0] + w[1] * d[1] + w[2] * d[2]) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a.lerp(b, t))
}

/// Horizontal distance from p to the segment a-b, metres: no point
/// whose ground track lies on a-b is nearer than this.
fn to_segment_2d(p: MapPoint, a: MapPoint, b: MapPoint) -> f64 {
    let flat = |q: MapPoint| MapPoint { z: 0.0, ..q };
    to_segment(flat(p), flat(a), flat(b))
}

/// The pieces each planned leg is judged against: the flown polyline
/// whose ends match the leg's, or the straight leg.
fn leg_pieces(legs: &[MapPoint], flown: &[Vec<MapPoint>]) -> Vec<Vec<MapPoint>> {
    legs.windows(2)
        .map(|w| {
            flown
                .iter()
                .find(|f| {
                    f.len() >= 2
                        && f[0].horizontal_distance(w[0]) < 1.0
                        && f[f.len() - 1].horizontal_distance(w[1]) < 1.0
                })
                .cloned()
                .unwrap_or_else(|| w.to_vec())
        })
        .collect()
}

/// Distance from p to the nearest planned leg, and that leg's index.
fn nearest_leg(p: MapPoint, legs: &[MapPoint], pieces: &[Vec<MapPoint>]) -> (f64, usize) {
    let mut order: Vec<(f64, usize)> = legs
        .windows(2)
        .enumerate()
        .map(|(l, w)| (to_segment_2d(p, w[0], w[1]), l))
        .collect();
    order.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut best = (f64::INFINITY, 0);
    for (bound, l) in order {
        if bound >= best.0 {
            break;
        }
        for w in pieces[l].windows(2) {
            let d = to_segment(p, w[0], w[1]);
            if d < best.0 {
                best = (d, l);
            }
        }
    }
    if best.0.is_finite() {
        best
    } else {
        (0.0, 0)
    }
}

/// Judge `samples` (in log order) against the plan.
pub fn judge(
    samples: &[Sample],
    plan: &PlannedFlight<'_>,
    criteria: &Criteria,
    disarmed: Option<bool>,
) -> Result<Judgement, TrackError> {
    if samples.is_empty() {
        return Err(TrackError::NoPositions);
    }
    for (index, s) in samples.iter().enumerate() {
        let ok = [s.t_s, s.lat_deg, s.lon_deg, s.alt_amsl_m, s.relative_alt_m]
            .iter()
            .all(|v| v.is_finite())
            && s.lat_deg.abs() <= 90.0
            && s.lon_deg.abs() <= 180.0;
        if !ok {
            return Err(TrackError::BadSample {
                index,
                reason: format!(
                    "lat {} lon {} alt {} m is not a position",
                    s.lat_deg, s.lon_deg, s.alt_amsl_m
                ),
            });
        }
    }
    let ground = plan.ground;
    let legs = planned_polyline(plan.waypoints, ground)?;
    let start = legs[1];
    let goal = legs[legs.len() - 1];
    let last_flight = legs[legs.len() - 3];
    let map: Vec<MapPoint> = samples
        .iter()
        .map(|s| {
            plan.anchor.to_map(crate::frames::Geodetic {
                lat_deg: s.lat_deg,
                lon_deg: s.lon_deg,
                height_m: s.alt_amsl_m,
            })
        })
        .collect();
    let above_ground = |p: MapPoint| p.z - ground.height(p.x, p.y);

    // Take-off: the first sample AIRBORNE_M above where the vehicle stood
    // (its altitude when it armed, or at the first report).
    let stand = samples
        .iter()
        .position(|s| s.armed)
        .map_or(samples[0].relative_alt_m, |i| {
            samples[i.saturating_sub(1)].relative_alt_m
        });
    let first_up = samples
        .iter()
        .position(|s| s.relative_alt_m > stand + AIRBORNE_M);
    let end_alt = samples[samples.len() - 1].relative_alt_m;
    let at_rest = |k: usize| {
        above_ground(map[k]) <= REST_M + criteria.tolerance_m
            || samples[k].relative_alt_m <= end_alt + REST_M
    };
    // Touchdown at the goal: the first sample at rest after the track last
    // came into the landing column. Otherwise, where the vehicle came to
    // its final rest, wherever that is.
    let touchdown = first_up.and_then(|i| {
        let into_goal = (i..samples.len())
            .rev()
            .find(|&k| map[k].horizontal_distance(goal) > criteria.land_radius_m)
            .map_or(i, |k| k + 1);
        (into_goal..samples.len())
            .find(|&k| at_rest(k))
            .or_else(|| {
                let rest = (i..samples.len())
                    .rev()
                    .find(|&k| samples[k].relative_alt_m > end_alt + AIRBORNE_M)
                    .map_or(i, |k| k + 1);
                (rest < samples.len()).then_some(rest)
            })
    });
    let takeoff = first_up.map(|i| i.saturating_sub(1));
    let mut j = Judgement {
        samples: samples.len(),
        flown_samples: 0,
        takeoff_s: takeoff.map(|i| samples[i].t_s),
        touchdown_s: touchdown.map(|k| samples[k].t_s),
        flight_time_s: takeoff
            .zip(touchdown)
            .map(|(i, k)| samples[k].t_s - samples[i].t_s),
        estimate_s: plan.estimate_s,
        least: None,
        lowest_above_surface: None,
        zones: Vec::new(),
        max_deviation: None,
        touchdown_from_goal_m: touchdown.map(|k| map[k].horizontal_distance(goal)),
        touchdown_above_ground_m: touchdown.map(|k| above_ground(map[k])),
        after_touchdown_below_m: None,
        disarmed,
        criteria: criteria.clone(),
    };
    let Some(i0) = takeoff else {
        return Ok(j);
    };
    let i1 = touchdown.unwrap_or(samples.len() - 1);
    j.flown_samples = i1 - i0 + 1;
    if !criteria.flat_ground_sim {
        j.after_touchdown_below_m = map[i1..].iter().map(|&p| -above_ground(p)).reduce(f64::max);
    }

    // The planned clearance allowances of the first and last legs.
    let allow_first = criteria.h_safe.min(above_ground(start));
    let allow_last = criteria.h_safe.min(above_ground(last_flight));
    let n_legs = legs.len() - 1;
    let pieces = leg_pieces(&legs, plan.flown);
    // Leaving the take-off column ends the climb; the landing column is
    // the part after the last time the track was outside it.
    let t0 = samples[i0].t_s;
    let left_start =
        (i0..=i1).find(|&k| map[k].horizontal_distance(start) > criteria.land_radius_m);
    let last_outside_goal = (i0..=i1)
        .rev()
        .find(|&k| map[k].horizontal_distance(goal) > criteria.land_radius_m);
    let mut zone_entries: Vec<ZoneEntry> = Vec::new();
    let mut least: Option<Clearance> = None;
    let mut lowest: Option<Clearance> = None;
    let mut worst_dev: Option<(f64, At)> = None;
    for k in i0..i1 {
        let (a, b) = (map[k], map[k + 1]);
        let (ta, tb) = (samples[k].t_s - t0, samples[k + 1].t_s - t0);
        let in_column = left_start.is_none_or(|l| k < l) || last_outside_goal.is_none_or(|l| k > l);
        let steps = (a.distance(b) / STEP_M).ceil().max(1.0) as usize;
        let last = k + 1 == i1;
        for s in 0..steps + usize::from(last) {
            let f = s as f64 / steps as f64;
            let p = a.lerp(b, f);
            let at = At {
                map: p,
                t_s: ta + f * (tb - ta),
            };
            // Surface under p: terrain, then cylinder and polygon tops.
            let mut surface = (ground.height(p.x, p.y), "terrain".to_string());
            for c in ground.cylinders() {
                if (p.x - c.x).hypot(p.y - c.y) < c.radius && c.height > surface.0 {
                    surface = (c.height, format!("obstacle at ({:.0}, {:.0})", c.x, c.y));
                }
            }
            for o in ground.shapes() {
                if !o.footprint.contains([p.x, p.y]) {
                    continue;
                }
                match o.top {
                    Top::At(top) if top > surface.0 => surface = (top, o.name.clone()),
                    Top::At(_) => {}
                    Top::NoFly => note_zone(&mut zone_entries, &o.name, true, at),
                }
            }
            if let Some(fence) = plan.fence {
                for (z, side) in fence.zones() {
                    let inside = z.shape.contains([p.x, p.y]);
                    match side {
                        Side::Outside if inside => note_zone(&mut zone_entries, &z.name, true, at),
                        Side::Inside if !inside => note_zone(&mut zone_entries, &z.name, false, at),
                        _ => {}
                    }
                }
            }
            let clearance = p.z - surface.0;
            if lowest.as_ref().is_none_or(|l| clearance < l.clearance_m) {
                lowest = Some(Clearance {
                    clearance_m: clearance,
                    required_m: 0.0,
                    over: surface.1.clone(),
                    at,
                });
            }
            let (dev, leg) = nearest_leg(p, &legs, &pieces);
            if worst_dev.is_none_or(|w| dev > w.0) {
                worst_dev = Some((dev, at));
            }
            if in_column {
                continue;
            }
            // Leg 0 is the vertical climb, leg 1 starts at the take-off
            // point; the last two are the leg to above the landing point
            // and the descent.
            let required = if leg <= 1 {
                allow_first
            } else if leg + 3 >= n_legs {
                allow_last
            } else {
                criteria.h_safe
            };
            if least
                .as_ref()
                .is_none_or(|l| clearance - required < l.clearance_m - l.required_m)
            {
                least = Some(Clearance {
                    clearance_m: clearance,
                    required_m: required,
                    over: surface.1,
                    at,
                });
            }
        }
    }
    j.least = least;
    j.lowest_above_surface = lowest;
    j.zones = zone_entries;
    j.max_deviation = worst_dev;
    Ok(j)
}

fn note_zone(entries: &mut Vec<ZoneEntry>, zone: &str, entered: bool, at: At) {
    match entries.iter_mut().find(|e| e.zone == zone) {
        Some(e) => e.points += 1,
        None => entries.push(ZoneEntry {
            zone: zone.to_string(),
            entered,
            first: at,
            points: 1,
        }),
    }
}

impl Judgement {
    /// The report's lines, in order.
    pub fn lines(&self) -> Vec<Line> {
        let c = &self.criteria;
        let mut out = Vec::new();
        let at = |a: &At| {
            format!(
                "at ({:.1}, {:.1}, {:.1}) m, {:.1} s after take-off",
                a.map.x, a.map.y, a.map.z, a.t_s
            )
        };
        out.push(Line {
            name: "take-off",
            passed: Some(self.takeoff_s.is_some()),
            text: match (self.takeoff_s, self.touchdown_s) {
                (Some(t0), Some(t1)) => format!(
                    "at {t0:.1} s, touchdown at {t1:.1} s on the vehicle clock; {} of {} position reports flown",
                    self.flown_samples, self.samples
                ),
                (Some(t0), None) => format!("at {t0:.1} s; no touchdown in the log"),
                _ => format!(
                    "the vehicle never rose {AIRBORNE_M} m above where it stood ({} position reports)",
                    self.samples
                ),
            },
        });
        if self.takeoff_s.is_none() {
            return out;
        }
        out.push(match &self.least {
            Some(l) => Line {
                name: "clearance",
                passed: Some(l.clearance_m >= l.required_m - c.tolerance_m),
                text: format!(
                    "least {:.2} m above {} (held to {:.2} m) {}",
                    l.clearance_m,
                    l.over,
                    l.required_m,
                    at(&l.at)
                ),
            },
            None => Line {
                name: "clearance",
                passed: None,
                text: "no point outside the take-off and landing columns".into(),
            },
        });
        if let Some(l) = &self.lowest_above_surface {
            out.push(Line {
                name: "surface",
                // A report at rest on the ground reads within REST_M of it.
                passed: Some(l.clearance_m >= -(REST_M + c.tolerance_m)),
                text: format!(
                    "lowest {:.2} m above {} (take-off and landing included) {}",
                    l.clearance_m,
                    l.over,
                    at(&l.at)
                ),
            });
        }
        out.push(Line {
            name: "zones",
            passed: Some(self.zones.is_empty()),
            text: if self.zones.is_empty() {
                "no fence or no-fly zone broken".into()
            } else {
                let mut t = String::new();
                for z in &self.zones {
                    let _ = write!(
                        t,
                        "{}{} `{}` {} ({} points); ",
                        if z.entered { "entered " } else { "left " },
                        if z.entered { "zone" } else { "inclusion zone" },
                        z.zone,
                        at(&z.first),
                        z.points
                    );
                }
                t.trim_end_matches("; ").to_string()
            },
        });
        if let Some((d, a)) = &self.max_deviation {
            out.push(Line {
                name: "legs",
                passed: Some(*d <= c.max_deviation_m),
                text: format!(
                    "largest distance from the planned legs {d:.2} m (limit {:.2} m) {}",
                    c.max_deviation_m,
                    at(a)
                ),
            });
        }
        out.push(Line {
            name: "flight time",
            passed: match (self.flight_time_s, self.estimate_s) {
                (Some(f), Some(e)) if e > 0.0 => Some((f - e).abs() <= c.time_tolerance * e),
                (None, _) => Some(false),
                _ => None,
            },
            text: match (self.flight_time_s, self.estimate_s) {
                (Some(f), Some(e)) => format!(
                    "{f:.1} s take-off to touchdown; estimate {e:.1} s ({:+.1} %, limit {:.0} %)",
                    (f - e) / e * 100.0,
                    c.time_tolerance * 100.0
                ),
                (Some(f), None) => format!(
                    "{f:.1} s take-off to touchdown; plan.json has no estimate (mission_check.flight_time_s)"
                ),
                (None, _) => "no touchdown in the log".into(),
            },
        });
        let landed = match (self.touchdown_from_goal_m, self.touchdown_above_ground_m) {
            (Some(d), Some(h)) => {
                // The height is reported, not judged: GPS altitude is good
                // to metres, and a simulator's ground is not the plan's.
                let mut ok = d <= c.land_radius_m;
                let mut t = format!(
                    "touchdown {d:.2} m from the goal (limit {:.2} m), {h:.2} m above the plan's ground",
                    c.land_radius_m
                );
                if let Some(below) = self.after_touchdown_below_m {
                    if below > AIRBORNE_M + c.tolerance_m {
                        ok = false;
                        let _ = write!(
                            t,
                            "; then {below:.1} m below the plan's ground (a simulator with flat ground? see --flat-ground-sim)"
                        );
                    }
                }
                match self.disarmed {
                    Some(true) => t.push_str("; disarmed"),
                    Some(false) => {
                        ok = false;
                        t.push_str("; still armed at the end of the log")
                    }
                    None => t.push_str("; no HEARTBEAT to tell whether it disarmed"),
                }
                Line {
                    name: "landing",
                    passed: Some(ok),
                    text: t,
                }
            }
            _ => Line {
                name: "landing",
                passed: Some(false),
                text: "no touchdown in the log".into(),
            },
        };
        out.push(landed);
        out
    }

    /// Every judged line passed.
    pub fn passed(&self) -> bool {
        self.lines().iter().all(|l| l.passed != Some(false))
    }
}
