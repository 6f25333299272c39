//! A mission judged against the autopilot's own parameters: what the
//! vehicle will do where the mission file assumes something else.
//!
//! The same judgment runs offline (`dhole plan` / `dhole check --params
//! FILE`) and on the link (`dhole upload` reads the parameters from the
//! vehicle first). Broken rules refuse the mission; notes say where the
//! vehicle flies differently from what the mission file assumes but
//! nothing unsafe follows (the flight time, judged separately against
//! `vehicle.endurance_s`, already counts it).
//!
//! Rules (a [`Violation`] with [`Rule::VehicleParameter`]):
//! - items above terrain (MAV_FRAME 10) on a vehicle with TERRAIN_ENABLE 0:
//!   ArduCopter cannot fly them (it has no terrain database to follow) and
//!   fails the mission in flight;
//! - an item higher above home than the vehicle's enabled altitude fence
//!   (ArduPilot FENCE_ALT_MAX less FENCE_MARGIN, FENCE_TYPE bit 0; PX4
//!   GF_MAX_VER_DIST), or farther from home than its enabled circle fence
//!   (FENCE_RADIUS less FENCE_MARGIN, FENCE_TYPE bit 1; PX4
//!   GF_MAX_HOR_DIST): the vehicle would breach its fence and break off
//!   the mission (the fence action: RTL or land).
//!
//! Notes:
//! - climbs or descents the mission file allows (`vehicle.max_climb_rate`,
//!   `max_descent_rate`) faster than the vehicle's (WPNAV_SPEED_UP /
//!   WPNAV_SPEED_DN; PX4 MPC_Z_V_AUTO_*): the legs that need more at cruise
//!   speed, which the autopilot flies slower;
//! - a cruise speed above the vehicle's horizontal speed (WPNAV_SPEED) when
//!   no DO_CHANGE_SPEED sets it;
//! - the ceiling or circle broken while the vehicle's fence is disabled;
//! - WP_YAW_BEHAVIOR 0 (the vehicle keeps its heading along the legs).
//!
//! Only the mission's own points are held to the fences: legs are straight
//! between them in relative and AMSL frames, so none goes higher or farther
//! than its ends. Legs above terrain follow the terrain between their ends;
//! `dhole check` judges their clearance, not their height above home.

use super::check::{Rule, Violation};
use super::limits::VehicleConfig;
use super::model::{Item, Mission};
use super::raw::{Firmware, RawMission};
use super::vehicle_params::FlightParams;

/// Frame 10: altitude above terrain (11, the _INT form, is read as 10).
const FRAME_TERRAIN: u8 = 10;

/// What the parameters say about a mission.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamsVerdict {
    /// Rules broken: the mission must not be sent as it is.
    pub violations: Vec<Violation>,
    /// Where the vehicle flies differently from what the mission assumes.
    pub notes: Vec<String>,
}

/// The names of the parameters a firmware calls its fence and terrain
/// settings, for messages.
struct Names {
    ceiling: &'static str,
    radius: &'static str,
    enable: &'static str,
    up: &'static str,
    down: &'static str,
    speed: &'static str,
}

fn names(firmware: Firmware) -> Names {
    match firmware {
        Firmware::Px4 => Names {
            ceiling: "GF_MAX_VER_DIST",
            radius: "GF_MAX_HOR_DIST",
            enable: "GF_ACTION",
            up: "MPC_Z_V_AUTO_UP / MPC_Z_VEL_MAX_UP",
            down: "MPC_Z_V_AUTO_DN / MPC_Z_VEL_MAX_DN",
            speed: "MPC_XY_CRUISE",
        },
        _ => Names {
            ceiling: "FENCE_ALT_MAX",
            radius: "FENCE_RADIUS",
            enable: "FENCE_ENABLE",
            up: "WPNAV_SPEED_UP",
            down: "WPNAV_SPEED_DN",
            speed: "WPNAV_SPEED",
        },
    }
}

/// Item numbers as ground stations show them, the first few and a count.
fn list(items: &[usize]) -> String {
    const SHOWN: usize = 6;
    let shown: Vec<String> = items.iter().take(SHOWN).map(|i| i.to_string()).collect();
    if items.len() > SHOWN {
        format!("{} and {} more", shown.join(", "), items.len() - SHOWN)
    } else {
        shown.join(", ")
    }
}

/// Judge `mission` (read from `raw`, whose frames it keeps) against the
/// vehicle's parameters `p`. `vehicle` is what the mission file assumes.
/// `heights_known`: the terrain under the mission is known (a plan's
/// terrain), so heights above home of items above terrain can be judged;
/// without it they are left out of the ceiling rule and a note says so.
pub fn judge(
    raw: &RawMission,
    mission: &Mission,
    vehicle: &VehicleConfig,
    p: &FlightParams,
    heights_known: bool,
) -> ParamsVerdict {
    let mut out = ParamsVerdict::default();
    let n = names(p.firmware);
    // Item numbers of `mission.items` and `raw.items` are the same (one
    // model item per raw item, 1-based as ground stations show them).
    let terrain_items: Vec<usize> = raw
        .items
        .iter()
        .enumerate()
        .filter(|(_, it)| it.frame == FRAME_TERRAIN)
        .map(|(i, _)| i + 1)
        .collect();
    if p.firmware != Firmware::Px4 && !p.terrain_enabled && !terrain_items.is_empty() {
        out.violations.push(Violation {
            item: terrain_items[0],
            rule: Rule::VehicleParameter,
            measured: 0.0,
            limit: 1.0,
            detail: format!(
                "{} item(s) above terrain (items {}) but the vehicle has TERRAIN_ENABLE 0: it has no terrain to follow and fails the mission in flight (set TERRAIN_ENABLE 1, or plan with alt_ref other than \"terrain\")",
                terrain_items.len(),
                list(&terrain_items)
            ),
        });
    }

    // Fences: the highest and the farthest point.
    let home = mission.anchor.home_map();
    let mut highest: Option<(usize, f64)> = None;
    let mut farthest: Option<(usize, f64)> = None;
    let mut unjudged = 0usize;
    for (i, item) in mission.items.iter().enumerate() {
        let Some(at) = item.position() else { continue };
        if matches!(item, Item::Land { .. }) {
            // The touchdown point is on the ground.
            continue;
        }
        let number = i + 1;
        let above_terrain = raw.items.get(i).is_some_and(|r| r.frame == FRAME_TERRAIN);
        if above_terrain && !heights_known {
            unjudged += 1;
        } else {
            let up = at.map.z - home.z;
            if highest.is_none_or(|(_, h)| up > h) {
                highest = Some((number, up));
            }
        }
        let d = (at.map.x - home.x).hypot(at.map.y - home.y);
        if farthest.is_none_or(|(_, f)| d > f) {
            farthest = Some((number, d));
        }
    }
    let fence = p.fence;
    let margin = fence.margin_m;
    // Beyond an enabled fence the vehicle breaks off the mission: refused.
    // Beyond a disabled one it flies on: a note.
    let mut beyond = |item: usize, measured: f64, limit: f64, what: String| {
        if fence.enabled {
            out.violations.push(Violation {
                item,
                rule: Rule::VehicleParameter,
                measured,
                limit,
                detail: format!(
                    "{what}: the vehicle breaches its fence and breaks off the mission"
                ),
            });
        } else {
            out.notes.push(format!(
                "item {item}: {what}; the fence is disabled ({} 0), so it is not enforced",
                n.enable
            ));
        }
    };
    if let Some((item, up)) = highest {
        let limit = fence.alt_max_m - margin;
        if fence.alt_max_enabled && fence.alt_max_m > 0.0 && up > limit {
            let what = format!(
                "{up:.1} m above home, higher than the vehicle's altitude fence {} {:.1} m less its margin {margin:.1} m",
                n.ceiling, fence.alt_max_m
            );
            beyond(item, up, limit, what);
        }
    }
    if let Some((item, d)) = farthest {
        let limit = fence.radius_m - margin;
        if fence.circle_enabled && fence.radius_m > 0.0 && d > limit {
            let what = format!(
                "{d:.1} m from home, farther than the vehicle's circle fence {} {:.1} m less its margin {margin:.1} m",
                n.radius, fence.radius_m
            );
            beyond(item, d, limit, what);
        }
    }
    if unjudged > 0 && fence.enabled && fence.alt_max_enabled {
        out.notes.push(format!(
            "{unjudged} item(s) above terrain were not held to the altitude fence {}: the terrain under them is not known here (check the plan.json written with the mission)",
            n.ceiling
        ));
    }

    // Climb and descent: the legs the mission file allows that the vehicle
    // flies slower.
    let mut speed = p.speed_xy;
    let mut changed = false;
    let mut at: Option<super::model::MapPoint> = None;
    let (mut steep_up, mut steep_down) = (Vec::new(), Vec::new());
    for (i, item) in mission.items.iter().enumerate() {
        match item {
            Item::ChangeSpeed { speed_mps } if *speed_mps > 0.0 => {
                speed = *speed_mps;
                changed = true;
            }
            Item::Land { .. } | Item::ReturnToLaunch => break,
            _ => {}
        }
        let Some(to) = item.position() else { continue };
        if let (Some(from), Item::Waypoint { .. } | Item::LoiterTime { .. }) = (at, item) {
            let h = (to.map.x - from.x).hypot(to.map.y - from.y);
            let dz = to.map.z - from.z;
            // At the horizontal speed the mission assumes, the rate the leg needs.
            let cruise = if changed { speed } else { vehicle.cruise_speed };
            if h > 0.0 {
                let rate = dz / h * cruise;
                if rate > p.speed_up + 1e-9 {
                    steep_up.push(i + 1);
                } else if -rate > p.speed_down + 1e-9 {
                    steep_down.push(i + 1);
                }
            }
        }
        at = Some(to.map);
    }
    if !steep_up.is_empty() {
        out.notes.push(format!(
            "{} leg(s) (to items {}) need more climb at {:.1} m/s cruise than the vehicle's {:.1} m/s ({}; the mission file allows {:.1} m/s): the vehicle flies them slower, and the flight time counts it",
            steep_up.len(),
            list(&steep_up),
            if changed { speed } else { vehicle.cruise_speed },
            p.speed_up,
            n.up,
            vehicle.max_climb_rate
        ));
    }
    if !steep_down.is_empty() {
        out.notes.push(format!(
            "{} leg(s) (to items {}) need more descent at {:.1} m/s cruise than the vehicle's {:.1} m/s ({}; the mission file allows {:.1} m/s): the vehicle flies them slower, and the flight time counts it",
            steep_down.len(),
            list(&steep_down),
            if changed { speed } else { vehicle.cruise_speed },
            p.speed_down,
            n.down,
            vehicle.max_descent_rate
        ));
    }
    if !changed && vehicle.cruise_speed > p.speed_xy + 1e-9 {
        out.notes.push(format!(
            "the mission file assumes {:.1} m/s cruise but sets no DO_CHANGE_SPEED: the vehicle flies at its {} {:.1} m/s",
            vehicle.cruise_speed, n.speed, p.speed_xy
        ));
    }
    if p.firmware != Firmware::Px4 && p.yaw_behavior == 0 {
        out.notes.push(
            "WP_YAW_BEHAVIOR 0: the vehicle keeps its heading along the legs (a forward camera does not look where it flies)".into(),
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::limits::VehicleConfig;
    use crate::mission::model::{Anchor, MapPoint};
    use crate::mission::raw::{RawHome, RawItem, RawMission};
    use crate::mission::vehicle_params::ParamSet;

    const HOME: RawHome = RawHome {
        lat: 47.0,
        lon: 8.0,
        alt_amsl: 400.0,
    };

    /// Takeoff to 30 m, waypoints at `points` (north metres, alt) in
    /// `frame`, land at the last.
    fn raw(points: &[(f64, f32)], frame: u8) -> RawMission {
        let item = |command: u16, north: f64, alt: f32, frame: u8| RawItem {
            command,
            frame,
            params: [0.0; 4],
            lat: HOME.lat + north / 111_195.0,
            lon: HOME.lon,
            alt,
            autocontinue: true,
        };
        let mut items = vec![item(22, 0.0, 30.0, 3)];
        items.extend(points.iter().map(|&(n, a)| item(16, n, a, frame)));
        let last = points.last().map_or(0.0, |p| p.0);
        items.push(item(21, last, 0.0, 3));
        RawMission {
            firmware: Firmware::ArduPilot,
            home: Some(HOME),
            items,
        }
    }

    fn judged(raw: &RawMission, set: &ParamSet) -> ParamsVerdict {
        let anchor = Anchor::new(HOME, MapPoint::ORIGIN).unwrap();
        let flat = |_: f64, _: f64| 0.0;
        let m = Mission::from_raw(raw, anchor, &flat).unwrap();
        let p = FlightParams::from_params(raw.firmware, set).unwrap();
        judge(raw, &m, &VehicleConfig::default(), &p, true)
    }

    fn set(pairs: &[(&str, f64)]) -> ParamSet {
        let mut s = ParamSet::new();
        for (k, v) in pairs {
            s.insert(k, *v, "vehicle");
        }
        s
    }

    #[test]
    fn terrain_items_on_a_vehicle_without_terrain_are_refused() {
        let m = raw(&[(100.0, 30.0), (200.0, 30.0)], 10);
        assert!(judged(&m, &ParamSet::new()).violations.is_empty());
        let v = judged(&m, &set(&[("TERRAIN_ENABLE", 0.0)]));
        assert_eq!(v.violations.len(), 1, "{v:?}");
        assert_eq!(v.violations[0].item, 2);
        let text = v.violations[0].to_string();
        assert!(
            text.contains("TERRAIN_ENABLE 0") && text.contains("items 2, 3"),
            "{text}"
        );
        // A relative-frame mission does not need terrain.
        let rel = raw(&[(100.0, 30.0)], 3);
        assert!(judged(&rel, &set(&[("TERRAIN_ENABLE", 0.0)]))
            .violations
            .is_empty());
    }

    #[test]
    fn the_enabled_fence_ceiling_and_circle_refuse_what_breaches_them() {
        let m = raw(&[(100.0, 90.0), (250.0, 60.0)], 3);
        // Default fence disabled: noted, not refused (default ceiling 100 m
        // less 2 m margin is above 90 m: nothing to note either).
        let v = judged(&m, &ParamSet::new());
        let fenced = |v: &ParamsVerdict| v.notes.iter().filter(|n| n.contains("fence")).count();
        assert!(v.violations.is_empty() && fenced(&v) == 0, "{v:?}");
        let v = judged(&m, &set(&[("FENCE_ENABLE", 1.0), ("FENCE_ALT_MAX", 80.0)]));
        assert_eq!(v.violations.len(), 1, "{v:?}");
        assert_eq!(v.violations[0].item, 2);
        assert!((v.violations[0].measured - 90.0).abs() < 0.5);
        assert_eq!(v.violations[0].limit, 78.0);
        let v = judged(&m, &set(&[("FENCE_ALT_MAX", 80.0)]));
        assert!(v.violations.is_empty());
        assert_eq!(fenced(&v), 1, "{v:?}");
        assert!(v.notes[0].contains("FENCE_ENABLE 0"), "{v:?}");
        // Circle: 250 m out against 200 m.
        let v = judged(&m, &set(&[("FENCE_ENABLE", 1.0), ("FENCE_RADIUS", 200.0)]));
        assert_eq!(v.violations.len(), 1, "{v:?}");
        assert_eq!(v.violations[0].item, 3);
        // Circle off in FENCE_TYPE (ceiling and polygons only).
        let v = judged(
            &m,
            &set(&[
                ("FENCE_ENABLE", 1.0),
                ("FENCE_RADIUS", 200.0),
                ("FENCE_TYPE", 5.0),
            ]),
        );
        assert!(v.violations.is_empty(), "{v:?}");
    }

    #[test]
    fn legs_steeper_than_the_vehicle_climbs_are_noted() {
        // 100 m north, 30 m up at the default 10 m/s cruise: 3 m/s, above
        // the default 2.5 m/s WPNAV_SPEED_UP.
        let m = raw(&[(100.0, 60.0), (250.0, 60.0)], 3);
        let v = judged(&m, &ParamSet::new());
        assert!(v.violations.is_empty());
        assert_eq!(v.notes.len(), 1, "{v:?}");
        assert!(v.notes[0].contains("to items 2") && v.notes[0].contains("WPNAV_SPEED_UP"));
        let v = judged(&m, &set(&[("WPNAV_SPEED_UP", 400.0)]));
        assert!(v.notes.is_empty(), "{v:?}");
    }
}
