//! Golden files for every export format, export -> import round trips, and
//! the firmware differences, on one fixed mission.
//!
//! Regenerate the golden files after an intended format change with
//! `DHOLE_UPDATE_GOLDEN=1 cargo test --test tests mission_golden::`, and review the diff.

use dhole::frames::Geodetic;
use dhole::mission::formats::geojson::write_geojson;
use dhole::mission::formats::kml::write_kml;
use dhole::mission::formats::qgc_plan::{write_plan, QgcPlanOptions};
use dhole::mission::formats::wpl::write_wpl;
use dhole::mission::limits::AltitudeReference;
use dhole::mission::lower::{lower, records, LowerError};
use dhole::mission::model::{Anchor, Item, MapPoint, Mission, Position};
use dhole::mission::raw::{Firmware, RawHome, RawMission};
use dhole::mission::{read_raw_mission, write_raw_mission};
use std::path::{Path, PathBuf};

fn home() -> RawHome {
    RawHome {
        lat: -35.363262,
        lon: 149.165237,
        alt_amsl: 584.0,
    }
}

fn mission() -> Mission {
    let anchor = Anchor::new(
        home(),
        MapPoint {
            x: 10.0,
            y: 10.0,
            z: 0.5,
        },
    )
    .unwrap();
    let p = |x, y, z, ground| Position::new(MapPoint { x, y, z }, ground);
    Mission {
        anchor,
        items: vec![
            Item::Takeoff {
                at: p(10.0, 10.0, 10.5, 0.5),
                lift_m: 0.0,
            },
            Item::ChangeSpeed { speed_mps: 3.0 },
            Item::Waypoint {
                at: p(30.0, 25.0, 20.0, 4.25),
                lift_m: 0.0,
            },
            Item::Waypoint {
                at: p(50.0, 50.0, 35.25, 21.5),
                lift_m: 1.75,
            },
            Item::Waypoint {
                at: p(70.0, 80.0, 25.0, 6.0),
                lift_m: 0.0,
            },
            Item::Waypoint {
                at: p(90.0, 90.0, 30.0, 0.2),
                lift_m: 0.0,
            },
            Item::Land {
                at: p(90.0, 90.0, 0.2, 0.2),
            },
        ],
        acceptance_radius: 1.0,
    }
}

fn path() -> Vec<Geodetic> {
    let m = mission();
    (0..=4)
        .map(|k| {
            let t = k as f64 / 4.0;
            m.anchor.to_geodetic(MapPoint {
                x: 10.0 + 80.0 * t,
                y: 10.0 + 80.0 * t,
                z: 10.5 + 19.5 * t,
            })
        })
        .collect()
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Compare `bytes` with the golden file `name` (or rewrite it on request).
fn golden(name: &str, bytes: &[u8]) {
    let path = golden_dir().join(name);
    if std::env::var_os("DHOLE_UPDATE_GOLDEN").is_some() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        std::fs::write(&path, bytes).unwrap();
        return;
    }
    let want = std::fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (run with DHOLE_UPDATE_GOLDEN=1 to create it)",
            path.display()
        )
    });
    if want != bytes {
        let got = String::from_utf8_lossy(bytes);
        let want = String::from_utf8_lossy(&want);
        let first = got.lines().zip(want.lines()).position(|(a, b)| a != b);
        panic!("{name} differs from the golden file (first differing line {first:?}):\n--- got\n{got}\n--- want\n{want}");
    }
}

fn options() -> QgcPlanOptions {
    QgcPlanOptions {
        cruise_speed: 3.0,
        hover_speed: 3.0,
        ground_station: "dhole".into(),
    }
}

#[test]
fn golden_plan_ardupilot_relative() {
    let raw = lower(&mission(), Firmware::ArduPilot, AltitudeReference::Relative).unwrap();
    let mut out = Vec::new();
    write_plan(&mut out, &raw, &options()).unwrap();
    golden("mission-ardupilot-relative.plan", &out);
}

#[test]
fn golden_plan_px4_amsl() {
    let raw = lower(&mission(), Firmware::Px4, AltitudeReference::Amsl).unwrap();
    let mut out = Vec::new();
    write_plan(&mut out, &raw, &options()).unwrap();
    golden("mission-px4-amsl.plan", &out);
}

#[test]
fn golden_waypoints_ardupilot_relative() {
    let raw = lower(&mission(), Firmware::ArduPilot, AltitudeReference::Relative).unwrap();
    let mut out = Vec::new();
    write_wpl(&mut out, &raw).unwrap();
    golden("mission-ardupilot-relative.waypoints", &out);
}

#[test]
fn golden_waypoints_ardupilot_terrain() {
    let raw = lower(&mission(), Firmware::ArduPilot, AltitudeReference::Terrain).unwrap();
    let mut out = Vec::new();
    write_wpl(&mut out, &raw).unwrap();
    golden("mission-ardupilot-terrain.waypoints", &out);
}

#[test]
fn golden_geojson_and_kml() {
    let m = mission();
    let raw = lower(&m, Firmware::ArduPilot, AltitudeReference::Relative).unwrap();
    let recs = records(&m, &raw);
    let mut out = Vec::new();
    write_geojson(&mut out, home(), &recs, &path()).unwrap();
    golden("mission.geojson", &out);
    let mut out = Vec::new();
    write_kml(&mut out, "golden", home(), &recs, &path()).unwrap();
    golden("mission.kml", &out);
}

fn assert_same_positions(a: &RawMission, b: &RawMission) {
    assert_eq!(a.items.len(), b.items.len());
    let (ha, hb) = (a.home.unwrap(), b.home.unwrap());
    assert!((ha.lat - hb.lat).abs() < 1e-7 && (ha.lon - hb.lon).abs() < 1e-7);
    for (i, (x, y)) in a.items.iter().zip(&b.items).enumerate() {
        assert_eq!((x.command, x.frame), (y.command, y.frame), "item {}", i + 1);
        assert!(
            (x.lat - y.lat).abs() < 1e-7,
            "item {} lat {} vs {}",
            i + 1,
            x.lat,
            y.lat
        );
        assert!(
            (x.lon - y.lon).abs() < 1e-7,
            "item {} lon {} vs {}",
            i + 1,
            x.lon,
            y.lon
        );
        assert!((x.alt - y.alt).abs() < 1e-3, "item {} alt", i + 1);
        for (p, q) in x.params.iter().zip(&y.params) {
            assert!(
                p.is_nan() && q.is_nan() || (p - q).abs() < 1e-6,
                "item {} params {:?} vs {:?}",
                i + 1,
                x.params,
                y.params
            );
        }
    }
}

#[test]
fn export_import_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    for (fw, alt_ref) in [
        (Firmware::ArduPilot, AltitudeReference::Relative),
        (Firmware::ArduPilot, AltitudeReference::Amsl),
        (Firmware::ArduPilot, AltitudeReference::Terrain),
        (Firmware::Px4, AltitudeReference::Relative),
        (Firmware::Px4, AltitudeReference::Amsl),
    ] {
        let raw = lower(&mission(), fw, alt_ref).unwrap();
        for ext in ["plan", "waypoints"] {
            let path = dir
                .path()
                .join(format!("m-{fw:?}-{}.{ext}", alt_ref.name()));
            write_raw_mission(&path, &raw).unwrap();
            let back = read_raw_mission(&path).unwrap();
            assert_same_positions(&raw, &back);
            assert!(back.home.is_some(), "home is never an item");
            if ext == "plan" {
                assert_eq!(back.firmware, fw, ".plan keeps the firmware");
            }
        }
    }
}

#[test]
fn import_back_into_the_model_gives_the_map_points() {
    let m = mission();
    for alt_ref in [
        AltitudeReference::Relative,
        AltitudeReference::Amsl,
        AltitudeReference::Terrain,
    ] {
        let raw = lower(&m, Firmware::ArduPilot, alt_ref).unwrap();
        // Terrain heights as the fixture gives them, looked up by position.
        let ground = |x: f64, y: f64| {
            m.items
                .iter()
                .filter_map(|i| i.position())
                .find(|p| (p.map.x - x).abs() < 1e-3 && (p.map.y - y).abs() < 1e-3)
                .map_or(0.0, |p| p.ground)
        };
        let back = Mission::from_raw(&raw, m.anchor, &ground).unwrap();
        for (a, b) in m.items.iter().zip(&back.items) {
            assert_eq!(a.name(), b.name());
            if let (Some(p), Some(q)) = (a.position(), b.position()) {
                assert!(
                    p.map.distance(q.map) < 2e-3,
                    "{alt_ref:?}: {:?} vs {:?}",
                    p.map,
                    q.map
                );
            }
        }
    }
}

#[test]
fn px4_and_ardupilot_differ_where_the_autopilots_do() {
    let ap = lower(&mission(), Firmware::ArduPilot, AltitudeReference::Relative).unwrap();
    let px4 = lower(&mission(), Firmware::Px4, AltitudeReference::Relative).unwrap();
    assert_eq!(ap.items[0].command, 22, "ArduPilot: TAKEOFF first");
    assert_eq!(px4.items[0].command, 22);
    // DO_CHANGE_SPEED: frame 2 (MISSION) for PX4, frame 3 for ArduPilot.
    assert_eq!((ap.items[1].command, ap.items[1].frame), (178, 3));
    assert_eq!((px4.items[1].command, px4.items[1].frame), (178, 2));
    assert_eq!(
        lower(&mission(), Firmware::Px4, AltitudeReference::Terrain).unwrap_err(),
        LowerError::Px4TerrainFrame
    );

    let dir = tempfile::tempdir().unwrap();
    let (a, p) = (dir.path().join("a.plan"), dir.path().join("p.plan"));
    write_raw_mission(&a, &ap).unwrap();
    write_raw_mission(&p, &px4).unwrap();
    let ja: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&a).unwrap()).unwrap();
    let jp: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    assert_eq!(ja["mission"]["firmwareType"], 3);
    assert_eq!(jp["mission"]["firmwareType"], 12);
    // Home is plannedHomePosition in both, never an item.
    assert_eq!(ja["mission"]["items"].as_array().unwrap().len(), 7);
    assert_eq!(jp["mission"]["items"].as_array().unwrap().len(), 7);
    // In .waypoints, row 0 is home for both firmwares (QGroundControl reads it so).
    let w = dir.path().join("p.waypoints");
    write_raw_mission(&w, &px4).unwrap();
    let text = std::fs::read_to_string(&w).unwrap();
    let row0: Vec<&str> = text.lines().nth(1).unwrap().split('\t').collect();
    assert_eq!(&row0[..4], ["0", "1", "0", "16"]);
    assert_eq!(row0[8], "-35.36326200");
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/examples")
}

#[test]
fn hand_written_examples_import_alike() {
    let plan = read_raw_mission(&examples().join("sitl-square.plan")).unwrap();
    let px4 = read_raw_mission(&examples().join("sitl-square-px4.plan")).unwrap();
    let wpl = read_raw_mission(&examples().join("sitl-square.waypoints")).unwrap();
    assert_eq!(plan.firmware, Firmware::ArduPilot);
    assert_eq!(px4.firmware, Firmware::Px4);
    assert_eq!(wpl.home, Some(home()), "Mission Planner's row 0 is home");
    assert_eq!(plan.home, Some(home()));
    assert_eq!(wpl.items.len(), 7);
    assert_eq!(plan.items.len(), 7);
    // The four square corners are the same in both formats.
    for k in 2..6 {
        assert!((plan.items[k].lat - wpl.items[k].lat).abs() < 1e-7);
        assert!((plan.items[k].lon - wpl.items[k].lon).abs() < 1e-7);
        assert_eq!(plan.items[k].alt, wpl.items[k].alt);
    }
    // Mission Planner's TAKEOFF has no position; QGC's has home's.
    assert_eq!((wpl.items[0].lat, wpl.items[0].lon), (0.0, 0.0));
    assert!(plan.items[0].params[3].is_nan(), "null yaw reads as NaN");
}
