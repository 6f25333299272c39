//! Tests of the judge: missions over one round hill (and a few cylinders)
//! that each break one rule, or none, and the firmware's own rules.

use super::*;
use crate::mission::model::{Anchor, MapPoint, Position};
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

#[test]
fn a_leg_above_the_agl_ceiling_is_named_with_its_highest_point() {
    // 45 m over the flat ground, then over the 30 m hill: 45 m above the
    // ground except where the hill rises under the leg.
    let m = mission(&[
        [10.0, 10.0, 20.0],
        [10.0, 50.0, 45.0],
        [90.0, 50.0, 45.0],
        [90.0, 90.0, 25.0],
    ]);
    assert!(check_band(&m, &Hill, 50.0).is_empty());
    let v = check_band(&m, &Hill, 40.0);
    // The climb from the takeoff (20 m) leaves the ceiling near its end;
    // the level leg is above it except over the hill.
    assert_eq!(v.iter().map(|v| v.item).collect::<Vec<_>>(), vec![2, 3, 4]);
    assert!(v.iter().all(|v| v.rule == Rule::AglCeiling));
    assert!((v[1].measured - 45.0).abs() < 0.01, "{:?}", v[1]);
    let text = v[1].to_string();
    assert!(
        text.starts_with(
            "item 3: height above ground 45.00 m > max 40.00 m (leg from item 2, highest at ("
        ) && text.contains("lat -35.36"),
        "{text}"
    );
    // A first leg from a point that is itself above the ceiling is held to it.
    let high = mission(&[[10.0, 10.0, 60.0], [10.0, 90.0, 60.0]]);
    assert!(check_band(&high, &Hill, 40.0).is_empty());
}
