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
//!   vehicle's limit;
//! - with an AGL ceiling, each leg no higher above the terrain than it
//!   ([`check_band`], applied by the callers that know the ceiling).

mod band;
mod legs;
#[cfg(test)]
mod tests;

pub(crate) use band::check_band;

pub(crate) use legs::{
    ceiling, clearance, flight_points, heading_change_deg, leg_cylinder_crossings, leg_intervals,
    leg_margin, leg_over_cylinders, leg_speeds, lowest_on_legs, FlightPoint,
};

use super::limits::VehicleConfig;
use super::model::{Item, Mission};
use super::raw::{Firmware, RawMission};
use crate::terrain::{Cylinder, Surface};
use std::fmt;

/// Longest distance between terrain clearance samples along a leg, metres:
/// half the paper map's grid step, so a leg cannot pass between two
/// samples over a ridge the grid resolves. Obstacle cylinders are judged
/// exactly on each leg, not at samples (see [`leg_over_cylinders`]).
pub(crate) const SAMPLE_STEP_M: f64 = 0.25;
/// Slack on every comparison (metres, degrees, m/s): what mission files
/// keep of a position is about a millimetre, so a mission repaired to its
/// limits still passes after a round trip through a file.
pub(crate) const EPS: f64 = 1e-3;

/// The terrain and obstacles a mission is judged against.
pub struct Surroundings<'a> {
    /// Terrain height, metres above the map datum.
    pub surface: &'a dyn Surface,
    /// Obstacle cylinders standing on the datum.
    pub obstacles: &'a [Cylinder],
    /// Map extent [x, y], metres.
    pub(crate) map_size: [f64; 2],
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
    /// A leg flies higher above the terrain than the AGL ceiling.
    AglCeiling,
    /// A leg enters a no-fly zone.
    NoFlyZone,
    /// The estimated flight time leaves less than the reserve of the
    /// vehicle's endurance.
    Endurance,
    /// The vehicle's own parameters (terrain, fence) cannot fly the
    /// mission (see `vehicle_check`).
    VehicleParameter,
    /// The mission needs more items than the vehicle's storage holds
    /// (`vehicle.mission_capacity`, see `capacity`).
    MissionCapacity,
}

impl Rule {
    /// The clearance rule a shortfall breaks: above an obstacle's top when
    /// the obstacle is what the leg must clear there, else above terrain.
    pub(crate) fn clearance(over_obstacle: bool) -> Rule {
        if over_obstacle {
            Rule::ObstacleClearance
        } else {
            Rule::TerrainClearance
        }
    }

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
            Rule::Endurance => "estimated flight time",
            Rule::VehicleParameter => "vehicle parameter",
            Rule::AglCeiling => "height above ground",
            Rule::MissionCapacity => "mission items",
        }
    }

    fn unit(self) -> &'static str {
        match self {
            Rule::ClimbAngle | Rule::DescentAngle | Rule::TurnAngle => "deg",
            Rule::ClimbRate | Rule::DescentRate => "m/s",
            Rule::Endurance => "s",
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
    pub(crate) detail: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if matches!(
            self.rule,
            Rule::Firmware | Rule::NoFlyZone | Rule::VehicleParameter | Rule::MissionCapacity
        ) {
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
    pub(crate) min_clearance_item: usize,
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
        self.summary_with(0)
    }

    /// The one verdict line of a check that also judged `others` fence
    /// or rally violations (reported on their own lines): PASS only when
    /// there are none of either.
    pub fn summary_with(&self, others: usize) -> String {
        let clearance = if self.min_clearance_m.is_finite() {
            format!(
                "minimum clearance {:.2} m (item {})",
                self.min_clearance_m, self.min_clearance_item
            )
        } else {
            "no leg to measure clearance on".to_string()
        };
        let of_fence = if others > 0 {
            format!(" ({others} of them fence or rally violation(s))")
        } else {
            String::new()
        };
        format!(
            "{}: {} violation(s){of_fence} over {} legs ({} clearance samples); {clearance}",
            if self.passed() && others == 0 {
                "PASS"
            } else {
                "FAIL"
            },
            self.violations.len() + others,
            self.legs,
            self.samples,
        )
    }
}

/// Rules of the firmware itself, judged on the raw items: an ArduPilot
/// mission must begin with NAV_TAKEOFF and has NaN only in param4 (yaw)
/// of WAYPOINT / LAND / TAKEOFF; PX4 refuses terrain-frame items.
pub(crate) fn check_firmware(raw: &RawMission) -> Vec<Violation> {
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

    let lowest = lowest_on_legs(world, &pts);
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
        let low = lowest[leg];
        samples += low.samples;
        if low.least < min_clear {
            min_clear = low.least;
            min_item = b.item;
        }
        let mut worst = Some(low.worst);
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
                    rule: Rule::clearance(is_obstacle),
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
