//! `dhole check`'s judge: is a mission flyable by this vehicle over this
//! terrain with the clearance the user asked for?
//!
//! The mission is flown as the autopilot flies it: a vertical climb from
//! home to the TAKEOFF point, straight legs between positioned items, a
//! horizontal leg at the current altitude to above a LAND point and a
//! vertical descent there. The vertical takeoff and landing are exempt from
//! the clearance, spacing and slope rules (they happen over the user's own
//! start and goal); RTL is flown at the autopilot's RTL altitude and is not
//! judged here (the report says so).
//!
//! What is judged, and against what:
//! - spacing: consecutive flight points >= d_min apart (straight-line);
//! - slope: climb and descent angle of each leg, and the vertical rate the
//!   leg needs at its horizontal speed (the cruise speed, or the last
//!   DO_CHANGE_SPEED before it), within the vehicle limits;
//! - clearance: each leg sampled at <= 1 m keeps >= h_safe above the terrain
//!   and, inside an obstacle cylinder, >= h_safe above its top; a leg that
//!   touches the start or the goal is held to the lower of h_safe and that
//!   point's own clearance;
//! - turn angle (change of heading) at each waypoint between legs;
//! - every flight point inside the map, and no higher above home than the
//!   vehicle's limit.

use super::limits::VehicleConfig;
use super::model::{Item, MapPoint, Mission};
use super::raw::{Firmware, RawMission};
use crate::terrain::{Cylinder, Surface};
use std::fmt;

/// Longest distance between terrain clearance samples along a leg, metres:
/// half the paper map's grid step, so a leg cannot pass between two
/// samples over a ridge the grid resolves. Obstacle cylinders are judged
/// exactly on each leg, not at samples (see [`leg_over_cylinders`]).
pub const SAMPLE_STEP_M: f64 = 0.25;
/// Slack on every comparison (metres, degrees, m/s): what mission files
/// keep of a position is about a millimetre, so a mission repaired to its
/// limits still passes after a round trip through a file.
const EPS: f64 = 1e-3;

/// The terrain and obstacles a mission is judged against.
pub struct Surroundings<'a> {
    /// Terrain height, metres above the map datum.
    pub surface: &'a dyn Surface,
    /// Obstacle cylinders standing on the datum.
    pub obstacles: &'a [Cylinder],
    /// Map extent [x, y], metres.
    pub map_size: [f64; 2],
}

/// What is being enforced.
#[derive(Debug, Clone, PartialEq)]
pub struct Rules {
    /// Clearance above terrain and obstacle tops, metres.
    pub h_safe: f64,
    /// Least waypoint spacing, metres.
    pub d_min: f64,
    /// Vehicle limits.
    pub vehicle: VehicleConfig,
}

/// Which rule an item breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// Closer than d_min to the previous flight point.
    Spacing,
    /// Leg climbs more steeply than the angle limit.
    ClimbAngle,
    /// Leg descends more steeply than the angle limit.
    DescentAngle,
    /// Leg needs more climb rate at cruise speed than the vehicle has.
    ClimbRate,
    /// Leg needs more descent rate at cruise speed than the vehicle has.
    DescentRate,
    /// Leg passes closer than h_safe above the terrain.
    TerrainClearance,
    /// Leg passes inside an obstacle cylinder below its top + h_safe.
    ObstacleClearance,
    /// Direction changes by more than the turn limit at the waypoint.
    TurnAngle,
    /// Waypoint outside the map.
    OutsideMap,
    /// Waypoint higher above home than allowed.
    AltitudeAboveHome,
    /// An ArduPilot mission that does not start with NAV_TAKEOFF (Copter
    /// will not start AUTO from the ground).
    TakeoffFirst,
    /// An item the firmware refuses on upload (frame or NaN param).
    Firmware,
    /// A flight point or leg below the terrain or an obstacle top: never
    /// flyable, whatever h_safe or the start/goal allowance say.
    BelowSurface,
    /// A leg enters a no-fly zone.
    NoFlyZone,
}

impl Rule {
    fn what(self) -> &'static str {
        match self {
            Rule::Spacing => "spacing to the previous waypoint",
            Rule::ClimbAngle => "climb angle of the leg",
            Rule::DescentAngle => "descent angle of the leg",
            Rule::ClimbRate => "climb rate at cruise speed",
            Rule::DescentRate => "descent rate at cruise speed",
            Rule::TerrainClearance => "clearance above terrain",
            Rule::ObstacleClearance => "clearance above obstacle top",
            Rule::TurnAngle => "heading change",
            Rule::OutsideMap => "distance outside the map",
            Rule::AltitudeAboveHome => "altitude above home",
            Rule::TakeoffFirst => "first command",
            Rule::Firmware => "firmware rule",
            Rule::BelowSurface => "clearance below the surface",
            Rule::NoFlyZone => "no-fly zone",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Rule::ClimbAngle | Rule::DescentAngle | Rule::TurnAngle => "deg",
            Rule::ClimbRate | Rule::DescentRate => "m/s",
            _ => "m",
        }
    }

    /// Whether `measured` must stay below (true) or above (false) the limit.
    fn is_maximum(self) -> bool {
        !matches!(
            self,
            Rule::Spacing | Rule::TerrainClearance | Rule::ObstacleClearance | Rule::BelowSurface
        )
    }
}

/// One broken rule.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// Item number as ground stations show it (1 = first item; home is 0).
    /// For a leg, the item the leg flies to.
    pub item: usize,
    /// The rule.
    pub rule: Rule,
    /// Measured value.
    pub measured: f64,
    /// The limit it breaks.
    pub limit: f64,
    /// Where, in words (leg, map point).
    pub detail: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if matches!(self.rule, Rule::Firmware | Rule::NoFlyZone) {
            return write!(f, "item {}: {}", self.item, self.detail);
        }
        if self.rule == Rule::TakeoffFirst {
            return write!(
                f,
                "item {}: first command is MAV_CMD {}, but ArduPilot needs NAV_TAKEOFF (22) first to start AUTO from the ground",
                self.item, self.measured
            );
        }
        let (cmp, bound) = if self.rule.is_maximum() {
            (">", "max")
        } else {
            ("<", "min")
        };
        write!(
            f,
            "item {}: {} {:.2} {u} {cmp} {bound} {:.2} {u}",
            self.item,
            self.rule.what(),
            self.measured,
            self.limit,
            u = self.rule.unit()
        )?;
        if !self.detail.is_empty() {
            write!(f, " ({})", self.detail)?;
        }
        Ok(())
    }
}

/// The verdict on a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckReport {
    /// Every broken rule, in item order.
    pub violations: Vec<Violation>,
    /// Least clearance (above terrain or obstacle top) over all judged legs, metres.
    pub min_clearance_m: f64,
    /// The item whose leg has that least clearance.
    pub min_clearance_item: usize,
    /// Legs judged.
    pub legs: usize,
    /// Clearance samples taken.
    pub samples: usize,
    /// What was not judged, and why.
    pub notes: Vec<String>,
}

impl CheckReport {
    /// No rule broken.
    pub fn passed(&self) -> bool {
        self.violations.is_empty()
    }

    /// The one-line summary.
    pub fn summary(&self) -> String {
        let clearance = if self.min_clearance_m.is_finite() {
            format!(
                "minimum clearance {:.2} m (item {})",
                self.min_clearance_m, self.min_clearance_item
            )
        } else {
            "no leg to measure clearance on".to_string()
        };
        format!(
            "{}: {} violation(s) over {} legs ({} clearance samples); {clearance}",
            if self.passed() { "PASS" } else { "FAIL" },
            self.violations.len(),
            self.legs,
            self.samples,
        )
    }
}

/// Rules of the firmware itself, judged on the raw items: an ArduPilot
/// mission must begin with NAV_TAKEOFF and has NaN only in param4 (yaw)
/// of WAYPOINT / LAND / TAKEOFF; PX4 refuses terrain-frame items.
pub fn check_firmware(raw: &RawMission) -> Vec<Violation> {
    let mut out = Vec::new();
    if let (Firmware::ArduPilot, Some(first)) = (raw.firmware, raw.items.first()) {
        if first.command != 22 {
            out.push(Violation {
                item: 1,
                rule: Rule::TakeoffFirst,
                measured: f64::from(first.command),
                limit: 22.0,
                detail: String::new(),
            });
        }
    }
    for (i, it) in raw.items.iter().enumerate() {
        let firmware_rule = |detail: String| Violation {
            item: i + 1,
            rule: Rule::Firmware,
            measured: 0.0,
            limit: 0.0,
            detail,
        };
        if raw.firmware == Firmware::Px4 && it.frame == 10 {
            out.push(firmware_rule(
                "PX4 refuses MAV_FRAME_GLOBAL_TERRAIN_ALT (10) with UNSUPPORTED_FRAME; use relative or AMSL altitudes".into(),
            ));
        }
        if raw.firmware == Firmware::ArduPilot {
            for (k, p) in it.params.iter().enumerate() {
                let yaw_ok = k == 3 && matches!(it.command, 16 | 21 | 22);
                if p.is_nan() && !yaw_ok {
                    out.push(firmware_rule(format!(
                        "param{} of MAV_CMD {} is NaN; ArduPilot accepts NaN only as the yaw (param4) of WAYPOINT, LAND and TAKEOFF",
                        k + 1,
                        it.command
                    )));
                }
            }
        }
    }
    out
}

/// The floor under every verdict: a flight point, or the lowest sample of
/// the legs (`lowest` = clearance, item), below the obstacle surface is a
/// violation even where a lower start/goal clearance let the leg pass the
/// h_safe rule. Nothing below ground is ever a PASS.
fn below_surface(
    world: &Surroundings<'_>,
    pts: &[FlightPoint],
    lowest: (f64, usize),
    out: &mut Vec<Violation>,
) {
    let mut flagged = Vec::new();
    for p in pts {
        let c = clearance(world, p.at);
        if c.is_nan() || c < -EPS {
            flagged.push(p.item);
            out.push(Violation {
                item: p.item,
                rule: Rule::BelowSurface,
                measured: c,
                limit: 0.0,
                detail: format!("at ({:.1}, {:.1}, {:.1})", p.at.x, p.at.y, p.at.z),
            });
        }
    }
    let (c, item) = lowest;
    let covered = flagged.contains(&item)
        || out.iter().any(|v| {
            v.item == item
                && matches!(v.rule, Rule::TerrainClearance | Rule::ObstacleClearance)
                && v.measured < 0.0
        });
    if c < -EPS && !covered {
        out.push(Violation {
            item,
            rule: Rule::BelowSurface,
            measured: c,
            limit: 0.0,
            detail: "lowest point of the leg to it".into(),
        });
    }
}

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
pub(crate) fn flight_points(mission: &Mission) -> Vec<FlightPoint> {
    let mut pts: Vec<FlightPoint> = Vec::new();
    for (index, item) in mission.items.iter().enumerate() {
        let at = match item {
            Item::Land { at } => match pts.last() {
                // Flown at the current altitude to above the land point,
                // then straight down; nothing to fly when already above it.
                Some(prev) if prev.at.horizontal_distance(at.map) > 0.01 => MapPoint {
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
        .filter_map(|o| crate::flight::curve::chord_over_top(pa, pb, o))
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
        if let Some((t0, t1)) = crate::flight::curve::chord_inside(pa, pb, o) {
            out.push((t0, o.height));
            out.push((t1, o.height));
        }
    }
    out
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

/// Judge a mission.
pub fn check(mission: &Mission, world: &Surroundings<'_>, rules: &Rules) -> CheckReport {
    let v = &rules.vehicle;
    let pts = flight_points(mission);
    let speeds = leg_speeds(mission, &pts, v.cruise_speed);
    let mut out = Vec::new();
    let mut min_clear = f64::INFINITY;
    let mut min_item = 0;
    let mut samples = 0;
    let mut notes = Vec::new();
    if mission
        .items
        .iter()
        .any(|i| matches!(i, Item::ReturnToLaunch))
    {
        notes.push("RTL is flown at the autopilot's RTL altitude (RTL_ALT on ArduPilot, RTL_RETURN_ALT on PX4) and is not judged".to_string());
    }
    if pts.len() < 2 {
        notes.push("fewer than two flight points: no legs to judge".to_string());
    }

    for p in &pts {
        let outside = (-p.at.x)
            .max(p.at.x - world.map_size[0])
            .max(-p.at.y)
            .max(p.at.y - world.map_size[1]);
        if outside > EPS {
            out.push(Violation {
                item: p.item,
                rule: Rule::OutsideMap,
                measured: outside,
                limit: 0.0,
                detail: format!(
                    "at ({:.2}, {:.2}) on a {} x {} m map",
                    p.at.x, p.at.y, world.map_size[0], world.map_size[1]
                ),
            });
        }
        let above_home = mission.anchor.to_geodetic(p.at).height_m - mission.anchor.home().alt_amsl;
        if above_home > v.max_alt_above_home + EPS {
            out.push(Violation {
                item: p.item,
                rule: Rule::AltitudeAboveHome,
                measured: above_home,
                limit: v.max_alt_above_home,
                detail: String::new(),
            });
        }
    }

    for (leg, w) in pts.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let from = format!("leg from item {}", a.item);
        let dist = a.at.distance(b.at);
        if dist < rules.d_min - EPS {
            out.push(Violation {
                item: b.item,
                rule: Rule::Spacing,
                measured: dist,
                limit: rules.d_min,
                detail: format!("to item {}", a.item),
            });
        }
        let h = a.at.horizontal_distance(b.at);
        let dz = b.at.z - a.at.z;
        let angle = dz.atan2(h).to_degrees();
        let speed = speeds[leg];
        let rate = if h > 0.0 {
            speed * dz.abs() / h
        } else {
            f64::INFINITY
        };
        if dz > 0.0 {
            if angle > v.max_climb_angle_deg + EPS {
                out.push(Violation {
                    item: b.item,
                    rule: Rule::ClimbAngle,
                    measured: angle,
                    limit: v.max_climb_angle_deg,
                    detail: from.clone(),
                });
            }
            if rate > v.max_climb_rate + EPS {
                out.push(Violation {
                    item: b.item,
                    rule: Rule::ClimbRate,
                    measured: rate,
                    limit: v.max_climb_rate,
                    detail: format!("{from} at {speed} m/s"),
                });
            }
        } else if dz < 0.0 {
            if -angle > v.max_descent_angle_deg + EPS {
                out.push(Violation {
                    item: b.item,
                    rule: Rule::DescentAngle,
                    measured: -angle,
                    limit: v.max_descent_angle_deg,
                    detail: from.clone(),
                });
            }
            if rate > v.max_descent_rate + EPS {
                out.push(Violation {
                    item: b.item,
                    rule: Rule::DescentRate,
                    measured: rate,
                    limit: v.max_descent_rate,
                    detail: format!("{from} at {speed} m/s"),
                });
            }
        }

        let margin = leg_margin(world, rules.h_safe, &pts, leg);
        let n = leg_intervals(a.at, b.at, SAMPLE_STEP_M);
        let mut worst: Option<(f64, MapPoint, bool)> = None;
        for k in 0..=n {
            let p = a.at.lerp(b.at, k as f64 / n as f64);
            let (top, is_obstacle) = ceiling(world, p.x, p.y);
            let c = p.z - top;
            samples += 1;
            if c < min_clear {
                min_clear = c;
                min_item = b.item;
            }
            if worst.is_none_or(|(wc, _, _)| c < wc) {
                worst = Some((c, p, is_obstacle));
            }
        }
        for (c, p) in leg_over_cylinders(world, a.at, b.at) {
            samples += 1;
            if c < min_clear {
                min_clear = c;
                min_item = b.item;
            }
            if worst.is_none_or(|(wc, _, _)| c < wc) {
                worst = Some((c, p, true));
            }
        }
        if let Some((c, p, is_obstacle)) = worst {
            if c < margin - EPS {
                let held = if margin < rules.h_safe {
                    " (held to the start/goal clearance)"
                } else {
                    ""
                };
                out.push(Violation {
                    item: b.item,
                    rule: if is_obstacle {
                        Rule::ObstacleClearance
                    } else {
                        Rule::TerrainClearance
                    },
                    measured: c,
                    limit: margin,
                    detail: format!(
                        "{from}, worst at ({:.1}, {:.1}, {:.1}){held}",
                        p.x, p.y, p.z
                    ),
                });
            }
        }
    }

    for w in pts.windows(3) {
        let Some(turn) = heading_change_deg(w[0].at, w[1].at, w[2].at) else {
            continue;
        };
        if turn > v.max_turn_angle_deg + EPS {
            out.push(Violation {
                item: w[1].item,
                rule: Rule::TurnAngle,
                measured: turn,
                limit: v.max_turn_angle_deg,
                detail: String::new(),
            });
        }
    }

    below_surface(world, &pts, (min_clear, min_item), &mut out);
    out.sort_by_key(|v| v.item);
    CheckReport {
        violations: out,
        min_clearance_m: if min_clear.is_finite() {
            min_clear
        } else {
            f64::NAN
        },
        min_clearance_item: min_item,
        legs: pts.len().saturating_sub(1),
        samples,
        notes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::model::{Anchor, Position};
    use crate::mission::raw::RawHome;

    /// A single round hill of height 30 at (50, 50) on flat ground at 0.
    struct Hill;
    impl Surface for Hill {
        fn height(&self, x: f64, y: f64) -> f64 {
            30.0 * (-((x - 50.0) / 10.0).powi(2) - ((y - 50.0) / 10.0).powi(2)).exp()
        }
    }

    fn world() -> Surroundings<'static> {
        Surroundings {
            surface: &Hill,
            obstacles: &[],
            map_size: [100.0, 100.0],
        }
    }

    fn rules() -> Rules {
        Rules {
            h_safe: 10.0,
            d_min: 5.0,
            vehicle: VehicleConfig {
                cruise_speed: 2.0,
                ..Default::default()
            },
        }
    }

    fn mission(points: &[[f64; 3]]) -> Mission {
        let anchor = Anchor::new(
            RawHome {
                lat: -35.363262,
                lon: 149.165237,
                alt_amsl: 584.0,
            },
            MapPoint {
                x: points[0][0],
                y: points[0][1],
                z: 0.0,
            },
        )
        .unwrap();
        let pos = |p: [f64; 3]| Position::new(MapPoint::from_array(p), Hill.height(p[0], p[1]));
        let mut items = vec![Item::Takeoff {
            at: pos(points[0]),
            lift_m: 0.0,
        }];
        items.extend(points[1..].iter().map(|&p| Item::Waypoint {
            at: pos(p),
            lift_m: 0.0,
        }));
        let last = points[points.len() - 1];
        items.push(Item::Land {
            at: pos([last[0], last[1], Hill.height(last[0], last[1])]),
        });
        Mission {
            anchor,
            items,
            acceptance_radius: 1.0,
        }
    }

    #[test]
    fn safe_mission_passes() {
        let m = mission(&[
            [10.0, 50.0, 10.0],
            [30.0, 50.0, 30.0],
            [50.0, 50.0, 45.0],
            [70.0, 50.0, 30.0],
            [90.0, 50.0, 18.0],
        ]);
        let r = check(&m, &world(), &rules());
        assert!(r.passed(), "{:#?}", r.violations);
        assert_eq!(r.legs, 4);
        assert!(
            r.min_clearance_m > 9.99 && r.min_clearance_m < 16.0,
            "{}",
            r.min_clearance_m
        );
    }

    #[test]
    fn leg_cutting_the_hill_between_safe_waypoints_is_caught() {
        // Both waypoints are high above flat ground, but the straight leg
        // between them passes 5 m above the 30 m hilltop.
        let m = mission(&[
            [10.0, 50.0, 10.0],
            [25.0, 50.0, 35.0],
            [75.0, 50.0, 35.0],
            [90.0, 50.0, 12.0],
        ]);
        let r = check(&m, &world(), &rules());
        let v: Vec<_> = r
            .violations
            .iter()
            .filter(|v| v.rule == Rule::TerrainClearance)
            .collect();
        assert_eq!(v.len(), 1, "{:#?}", r.violations);
        assert_eq!(v[0].item, 3, "the leg into item 3 (the second waypoint)");
        assert!((v[0].measured - 5.0).abs() < 0.1, "{}", v[0]);
        assert!(
            v[0].to_string()
                .starts_with("item 3: clearance above terrain 5.0"),
            "{}",
            v[0]
        );
        assert!((r.min_clearance_m - 5.0).abs() < 0.1);
    }

    #[test]
    fn too_steep_climb_is_caught() {
        let m = mission(&[[10.0, 10.0, 10.0], [20.0, 10.0, 40.0], [40.0, 10.0, 40.0]]);
        let r = check(&m, &world(), &rules());
        let rules_hit: Vec<Rule> = r
            .violations
            .iter()
            .filter(|v| v.item == 2)
            .map(|v| v.rule)
            .collect();
        // 30 m up over 10 m: 71.6 deg > 60, and 6 m/s at 2 m/s cruise > 2.5.
        assert!(rules_hit.contains(&Rule::ClimbAngle), "{:#?}", r.violations);
        assert!(rules_hit.contains(&Rule::ClimbRate), "{:#?}", r.violations);
    }

    #[test]
    fn rates_are_judged_at_the_commanded_speed() {
        // Down 10 m over 10 m: 2 m/s vertical at 2 m/s, 1.5 m/s at 1.5.
        let mut m = mission(&[[0.0, 0.0, 30.0], [10.0, 0.0, 30.0], [20.0, 0.0, 20.0]]);
        let rules = rules();
        let rate = |m: &Mission| {
            check(m, &world(), &rules)
                .violations
                .into_iter()
                .filter(|v| v.rule == Rule::DescentRate)
                .count()
        };
        assert_eq!(rate(&m), 1);
        // A change after a waypoint applies from the leg that starts there.
        m.items.insert(2, Item::ChangeSpeed { speed_mps: 1.5 });
        assert_eq!(rate(&m), 0);
        // An earlier, faster one holds until then, and after it if removed.
        m.items.insert(1, Item::ChangeSpeed { speed_mps: 3.0 });
        assert_eq!(rate(&m), 0);
        m.items.remove(3);
        assert_eq!(rate(&m), 1);
    }

    #[test]
    fn too_close_waypoints_are_caught() {
        let m = mission(&[
            [10.0, 10.0, 10.0],
            [20.0, 10.0, 11.0],
            [22.0, 10.0, 11.0],
            [40.0, 10.0, 12.0],
        ]);
        let r = check(&m, &world(), &rules());
        let v: Vec<_> = r
            .violations
            .iter()
            .filter(|v| v.rule == Rule::Spacing)
            .collect();
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].item, 3);
        assert!((v[0].measured - 2.0).abs() < 1e-9 && v[0].limit == 5.0);
    }

    #[test]
    fn a_leg_clipping_a_cylinder_edge_is_caught_exactly() {
        // The leg at y = 10 passes 0.02 m inside the edge of a cylinder
        // centred 2.98 m off it, inside for only 0.69 m of its length:
        // samples a quarter metre apart can straddle that, the exact test
        // cannot.
        let obstacles = [Cylinder {
            x: 30.13,
            y: 12.98,
            radius: 3.0,
            height: 30.0,
        }];
        let w = Surroundings {
            surface: &Hill,
            obstacles: &obstacles,
            map_size: [100.0, 100.0],
        };
        let m = mission(&[[10.0, 10.0, 25.0], [50.0, 10.0, 25.0]]);
        let mut rules = rules();
        rules.vehicle.max_climb_angle_deg = 90.0;
        rules.vehicle.max_climb_rate = 100.0;
        let r = check(&m, &w, &rules);
        assert!(
            r.violations
                .iter()
                .any(|v| v.rule == Rule::ObstacleClearance && v.measured < -4.9),
            "{:#?}",
            r.violations
        );
        // 0.02 m outside the edge: no obstacle violation.
        let obstacles = [Cylinder {
            y: 13.02,
            ..obstacles[0]
        }];
        let w = Surroundings {
            obstacles: &obstacles,
            ..w
        };
        let r = check(&m, &w, &rules);
        assert!(
            r.violations
                .iter()
                .all(|v| v.rule != Rule::ObstacleClearance),
            "{:#?}",
            r.violations
        );
    }

    #[test]
    fn obstacles_turns_map_and_altitude() {
        let obstacles = [Cylinder {
            x: 30.0,
            y: 10.0,
            radius: 3.0,
            height: 20.0,
        }];
        let w = Surroundings {
            surface: &Hill,
            obstacles: &obstacles,
            map_size: [100.0, 100.0],
        };
        let m = mission(&[
            [10.0, 10.0, 10.0],
            [20.0, 10.0, 25.0],
            [40.0, 10.0, 25.0],
            [45.0, 20.0, 25.0],
            [40.0, 10.0, 25.0],
            [120.0, 10.0, 150.0],
        ]);
        let mut rules = rules();
        rules.vehicle.max_climb_angle_deg = 90.0;
        rules.vehicle.max_climb_rate = 100.0;
        let r = check(&m, &w, &rules);
        let has = |item, rule| {
            r.violations
                .iter()
                .any(|v| v.item == item && v.rule == rule)
        };
        assert!(has(3, Rule::ObstacleClearance), "{:#?}", r.violations);
        assert!(has(4, Rule::TurnAngle), "180 degree reversal");
        assert!(has(6, Rule::OutsideMap));
        assert!(has(6, Rule::AltitudeAboveHome));
    }

    #[test]
    fn nothing_below_the_surface_passes_whatever_the_allowance() {
        // The goal is 5 m under flat ground: its own clearance (-5 m)
        // would be the allowance for the last leg, which then "keeps" it.
        let m = mission(&[[10.0, 10.0, 12.0], [25.0, 10.0, 12.0], [40.0, 10.0, -5.0]]);
        let r = check(&m, &world(), &rules());
        assert!(!r.passed());
        assert!(
            r.violations
                .iter()
                .any(|v| v.rule == Rule::BelowSurface && v.item == 3 && v.measured < -4.9),
            "{:#?}",
            r.violations
        );
        assert!(r.summary().starts_with("FAIL"), "{}", r.summary());
    }

    #[test]
    fn start_and_goal_legs_are_held_to_their_own_clearance() {
        // The start sits 8 m above flat ground; the first leg may keep 8 m.
        let m = mission(&[
            [10.0, 10.0, 8.0],
            [20.0, 10.0, 8.0],
            [30.0, 10.0, 12.0],
            [40.0, 10.0, 7.0],
        ]);
        let r = check(&m, &world(), &rules());
        let clear: Vec<_> = r
            .violations
            .iter()
            .filter(|v| v.rule == Rule::TerrainClearance)
            .collect();
        // Only the middle leg (into item 3) is held to the full 10 m.
        assert_eq!(clear.len(), 1, "{:#?}", r.violations);
        assert_eq!(clear[0].item, 3);
    }

    #[test]
    fn ardupilot_needs_takeoff_first() {
        use crate::mission::raw::RawItem;
        let wp = RawItem {
            command: 16,
            frame: 3,
            params: [0.0; 4],
            lat: 1.0,
            lon: 1.0,
            alt: 10.0,
            autocontinue: true,
        };
        let mut raw = RawMission {
            firmware: Firmware::ArduPilot,
            home: None,
            items: vec![wp],
        };
        let v = check_firmware(&raw);
        assert_eq!(v.len(), 1);
        assert!(
            v[0].to_string()
                .starts_with("item 1: first command is MAV_CMD 16"),
            "{}",
            v[0]
        );
        raw.firmware = Firmware::Px4;
        assert!(check_firmware(&raw).is_empty());
        raw.firmware = Firmware::ArduPilot;
        raw.items.insert(0, RawItem { command: 22, ..wp });
        assert!(check_firmware(&raw).is_empty());
        // NaN yaw on a waypoint is fine, NaN loiter time is not.
        raw.items[1].params[3] = f32::NAN;
        raw.items.push(RawItem {
            command: 19,
            params: [f32::NAN, 0.0, 0.0, 0.0],
            ..wp
        });
        let v = check_firmware(&raw);
        assert_eq!(v.len(), 1, "{v:?}");
        assert!(
            v[0].to_string()
                .starts_with("item 3: param1 of MAV_CMD 19 is NaN"),
            "{}",
            v[0]
        );
        // PX4 and the terrain frame.
        raw.firmware = Firmware::Px4;
        raw.items[1].frame = 10;
        let v = check_firmware(&raw);
        assert_eq!(v.len(), 1);
        assert!(v[0].to_string().contains("UNSUPPORTED_FRAME"));
    }

    #[test]
    fn rtl_is_noted() {
        let mut m = mission(&[[10.0, 10.0, 10.0], [30.0, 10.0, 10.0]]);
        m.items.pop();
        m.items.push(Item::ReturnToLaunch);
        let r = check(&m, &world(), &rules());
        assert!(r.notes.iter().any(|n| n.contains("RTL")));
    }
}
