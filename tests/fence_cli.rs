//! The fence, rally points and terrain files as a user meets them:
//! `dhole plan` writes them into mission.plan, `dhole check` flags a
//! hand-edited leg through a no-fly zone by leg and zone, bad fences and
//! rally points are refused with exit 2 and nothing written, and `dhole
//! export` puts the fence into GeoJSON and KML and writes ArduPilot's
//! terrain files.

use crate::common::{run_in, text};
use dhole::apterrain::{BlockId, HeightSource, MapHeights};
use dhole::plan::pipeline::anchor_for;
use dhole::plan::PlanRecord;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn nofly() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper-nofly.toml")
}

fn plan(dir: &Path) {
    let out = run_in(
        &[
            "plan",
            nofly().to_str().unwrap(),
            "--quiet",
            "--no-render",
            "--out",
            "out",
        ],
        dir,
    );
    assert!(out.status.success(), "{}", text(&out));
}

#[test]
fn plan_writes_the_fence_and_check_flags_a_leg_through_the_zone() {
    let dir = tempfile::tempdir().unwrap();
    plan(dir.path());
    let plan_path = dir.path().join("out/mission.plan");
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&plan_path).unwrap()).unwrap();
    let fence = &doc["geoFence"];
    assert_eq!(fence["version"], 2);
    assert_eq!(fence["polygons"].as_array().unwrap().len(), 1);
    assert_eq!(fence["polygons"][0]["inclusion"], true);
    assert_eq!(fence["polygons"][0]["polygon"].as_array().unwrap().len(), 4);
    assert_eq!(fence["circles"][0]["inclusion"], false);
    assert_eq!(fence["circles"][0]["circle"]["radius"], 10.0);
    assert_eq!(doc["rallyPoints"]["version"], 2);
    assert_eq!(doc["rallyPoints"]["points"].as_array().unwrap().len(), 2);
    assert_eq!(doc["rallyPoints"]["points"][0].as_array().unwrap().len(), 3);

    // As planned, the mission passes the check, fence included.
    let out = run_in(&["check", "out/mission.plan"], dir.path());
    assert!(out.status.success(), "{}", text(&out));
    assert!(text(&out).contains("1 no-fly zone(s)"), "{}", text(&out));

    // Move a waypoint in the middle of the mission into the circle.
    let centre = doc["geoFence"]["circles"][0]["circle"]["center"].clone();
    let items = doc["mission"]["items"].as_array_mut().unwrap();
    let waypoints: Vec<usize> = (0..items.len())
        .filter(|&i| items[i]["command"] == 16)
        .collect();
    let k = waypoints[waypoints.len() / 2];
    items[k]["params"][4] = centre[0].clone();
    items[k]["params"][5] = centre[1].clone();
    std::fs::write(&plan_path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    let out = run_in(&["check", "out/mission.plan"], dir.path());
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let t = text(&out);
    let item = k + 1;
    assert!(
        t.contains(&format!("item {item}: leg from item "))
            && t.contains("cuts through no-fly zone `school`"),
        "{t}"
    );
    assert!(t.contains("fence or rally violation"), "{t}");
}

fn bad_plan(dir: &Path, edit: &dyn Fn(String) -> String) -> String {
    let toml = edit(std::fs::read_to_string(nofly()).unwrap());
    std::fs::write(dir.join("m.toml"), toml).unwrap();
    let out = run_in(
        &["plan", "m.toml", "--quiet", "--no-render", "--out", "out"],
        dir,
    );
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(
        !dir.join("out/plan.json").exists(),
        "nothing may be written"
    );
    assert!(
        !dir.join("out/mission.plan").exists(),
        "nothing may be written"
    );
    text(&out)
}

#[test]
fn bad_fences_and_rally_points_are_refused_naming_what_and_where() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let t = bad_plan(d, &|s| {
        s.replace(
            "circle = { center = [50.0, 50.0], radius = 10.0 }",
            "polygon = [[40.0, 40.0], [60.0, 60.0], [60.0, 40.0], [40.0, 60.0]]",
        )
    });
    assert!(
        t.contains("fence.no_fly[0].polygon") && t.contains("self-intersecting"),
        "{t}"
    );
    let t = bad_plan(d, &|s| {
        s.replace("center = [50.0, 50.0]", "center = [12.0, 12.0]")
    });
    assert!(
        t.contains("key `start`") && t.contains("inside no-fly zone `school`"),
        "{t}"
    );
    let t = bad_plan(d, &|s| {
        s.replace(
            "# inclusion_polygon = [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]]",
            "inclusion_polygon = [[20.0, 0.0], [100.0, 0.0], [100.0, 100.0], [20.0, 100.0]]",
        )
    });
    assert!(
        t.contains("key `start`") && t.contains("outside the inclusion fence"),
        "{t}"
    );
    let t = bad_plan(d, &|s| {
        s.replace("at = [15.0, 30.0, 70.0]", "at = [15.0, 30.0, 0.5]")
    });
    assert!(
        t.contains("rally[0].at") && t.contains("above the terrain"),
        "{t}"
    );
    let t = bad_plan(d, &|s| {
        s.replace("at = [80.0, 70.0, 75.0]", "at = [130.0, 70.0, 75.0]")
    });
    assert!(
        t.contains("rally[1].at") && t.contains("outside the inclusion fence"),
        "{t}"
    );
}

#[test]
fn export_puts_the_fence_in_geojson_and_kml_and_writes_terrain_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan(d);
    let out = run_in(&["export", "out/plan.json", "-o", "m.geojson"], d);
    assert!(out.status.success(), "{}", text(&out));
    let gj: Value = serde_json::from_slice(&std::fs::read(d.join("m.geojson")).unwrap()).unwrap();
    let kinds: Vec<(String, String)> = gj["features"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| {
            (
                f["properties"]["kind"].as_str().unwrap_or("").to_string(),
                f["geometry"]["type"].as_str().unwrap_or("").to_string(),
            )
        })
        .collect();
    assert_eq!(
        kinds
            .iter()
            .filter(|k| k.0 == "fence" && k.1 == "Polygon")
            .count(),
        2
    );
    assert_eq!(
        kinds
            .iter()
            .filter(|k| k.0 == "rally" && k.1 == "Point")
            .count(),
        2
    );
    let out = run_in(&["export", "out/plan.json", "-o", "m.kml"], d);
    assert!(out.status.success(), "{}", text(&out));
    let kml = std::fs::read_to_string(d.join("m.kml")).unwrap();
    assert_eq!(kml.matches("<Polygon>").count(), 2);
    assert!(kml.contains("exclusion fence") && kml.contains("<name>rally 1</name>"));
    let out = run_in(&["export", "out/plan.json", "-o", "out/m2.plan"], d);
    assert!(out.status.success(), "{}", text(&out));
    let p: Value = serde_json::from_slice(&std::fs::read(d.join("out/m2.plan")).unwrap()).unwrap();
    assert_eq!(p["geoFence"]["circles"].as_array().unwrap().len(), 1);

    // ArduPilot terrain files, read back with an independent reader.
    let out = run_in(
        &[
            "export",
            "out/plan.json",
            "--format",
            "ardupilot-terrain",
            "-o",
            "terrain",
        ],
        d,
    );
    assert!(out.status.success(), "{}", text(&out));
    let file = d.join("terrain/S36E149.DAT");
    let bytes =
        std::fs::read(&file).unwrap_or_else(|e| panic!("{}: {e}\n{}", file.display(), text(&out)));
    assert_eq!(bytes.len() % 2048, 0);
    let record: PlanRecord =
        serde_json::from_slice(&std::fs::read(d.join("out/plan.json")).unwrap()).unwrap();
    let terrain = record.ground().unwrap();
    let anchor = anchor_for(record.start, &terrain, record.home.unwrap()).unwrap();
    let heights = MapHeights {
        surface: terrain,
        anchor,
    };
    let mut blocks = 0;
    let mut worst: f64 = 0.0;
    for block in bytes.chunks(2048) {
        let u16_at = |i: usize| u16::from_le_bytes([block[i], block[i + 1]]);
        if u16_at(18) == 0 {
            continue; // an empty slot between written blocks
        }
        blocks += 1;
        assert_eq!(u16_at(18), 1, "format version");
        assert_eq!(u16_at(20), 100, "grid spacing");
        let mut data = block[..1821].to_vec();
        data[16] = 0;
        data[17] = 0;
        assert_eq!(crc_xmodem(&data), u16_at(16), "CRC of block {blocks}");
        let bitmap = u64::from_le_bytes(block[0..8].try_into().unwrap());
        assert_eq!(bitmap, (1u64 << 56) - 1, "every sub-grid present");
        let lat = i32::from_le_bytes(block[8..12].try_into().unwrap());
        let lon = i32::from_le_bytes(block[12..16].try_into().unwrap());
        assert_eq!(block[1820] as i8, -36);
        assert_eq!(i16::from_le_bytes([block[1818], block[1819]]), 149);
        let id = BlockId {
            lat,
            lon,
            spacing: 100,
            ..BlockId::containing(
                lat as f64 * 1e-7 + 1e-6,
                lon as f64 * 1e-7 + 1e-6,
                100,
                dhole::apterrain::Placement::Current,
            )
        };
        assert_eq!(
            (u16_at(1814), u16_at(1816)),
            (id.grid_idx_x, id.grid_idx_y),
            "block indices"
        );
        for (gx, gy) in [(0, 0), (27, 31), (13, 17), (5, 30)] {
            let at = 22 + 2 * (gx * 32 + gy);
            let stored = f64::from(i16::from_le_bytes([block[at], block[at + 1]]));
            let (plat, plon) = id.point(gx, gy);
            let truth = heights.height_amsl(plat, plon).unwrap();
            worst = worst.max((stored - truth).abs());
        }
    }
    assert!(blocks >= 1);
    assert!(worst <= 0.5 + 1e-9, "heights off by {worst} m");
}

/// CRC-16/XMODEM, written out again here so that the test does not check
/// the library with itself.
fn crc_xmodem(data: &[u8]) -> u16 {
    let mut crc: u32 = 0;
    for &b in data {
        crc ^= u32::from(b) << 8;
        for _ in 0..8 {
            crc <<= 1;
            if crc & 0x10000 != 0 {
                crc ^= 0x1021;
            }
        }
        crc &= 0xFFFF;
    }
    crc as u16
}

/// A plan.json of paper-nofly.toml with a second no-fly circle put over
/// the middle of its planned path (as a hand edit would), and the map
/// point it is centred on.
fn plan_with_zone_on_the_path(dir: &Path) -> [f64; 2] {
    plan(dir);
    let path = dir.join("out/plan.json");
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let samples = doc["path"].as_array().unwrap();
    let mid = &samples[samples.len() / 2];
    let at = [mid[0].as_f64().unwrap(), mid[1].as_f64().unwrap()];
    doc["fence"]["exclusion"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({
            "name": "pond",
            "shape": { "circle": { "center": at, "radius": 4.0 } }
        }));
    std::fs::write(&path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
    at
}

#[test]
fn export_refuses_a_mission_that_breaks_the_fence_and_writes_nothing() {
    // export judges the mission it writes with the verdict of `dhole
    // check`: a plan.json whose fence the recorded mission now crosses is
    // refused (exit 1) in every format, and no file is left.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan_with_zone_on_the_path(d);
    let check = run_in(&["check", "out/plan.json"], d);
    assert_eq!(check.status.code(), Some(1), "{}", text(&check));
    assert!(text(&check).contains("pond"), "{}", text(&check));
    for out in ["x.plan", "x.waypoints", "x.geojson", "x.kml"] {
        let o = run_in(&["export", "out/plan.json", "-o", out], d);
        assert_eq!(o.status.code(), Some(1), "{out}: {}", text(&o));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("fails its check") && err.contains("nothing was written"),
            "{out}: {err}"
        );
        assert!(err.contains("pond"), "{out}: {err}");
        assert!(!d.join(out).exists(), "{out} was written");
    }
}

#[test]
fn the_library_mission_step_judges_the_fence() {
    // plan::pipeline's verdict holds the mission to the plan's fence: the
    // same edited plan.json, its mission made afresh, fails with the zone
    // named in plan.json's mission_check.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan_with_zone_on_the_path(d);
    let mut record: PlanRecord =
        serde_json::from_slice(&std::fs::read(d.join("out/plan.json")).unwrap()).unwrap();
    let home = record.home.unwrap();
    let vehicle = record.vehicle.clone().unwrap();
    record.waypoints = None;
    record.mission_check = None;
    let planned = dhole::plan::pipeline::plan_mission(
        &record,
        home,
        &vehicle,
        vehicle.firmware,
        vehicle.alt_ref,
    )
    .unwrap();
    assert!(!planned.verdict.passed());
    assert!(
        planned
            .verdict
            .fenced
            .iter()
            .any(|v| v.to_string().contains("pond")),
        "{:?}",
        planned.verdict.failures()
    );
    let summary = planned.summary();
    assert!(!summary.passed);
    assert!(
        summary.violations.iter().any(|v| v.contains("pond")),
        "{:?}",
        summary.violations
    );
}
