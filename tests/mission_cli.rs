//! The mission commands end to end, through the real binary: `dhole plan`
//! writes mission.plan and mission.waypoints next to plan.json, `dhole
//! check` judges them (0 pass, 1 violations naming the item, 2 unreadable),
//! `dhole export` writes every format.

use crate::common::{run_in, text};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The paper scenario with a smaller budget (fast in debug builds) and, if
/// given, another `[vehicle]` section.
fn mission_toml(dir: &Path, vehicle: Option<&str>) -> PathBuf {
    let paper = std::fs::read_to_string(repo().join("missions/paper.toml")).unwrap();
    let mut doc: toml::Table = toml::from_str(&paper).unwrap();
    let planner = doc
        .entry("planner")
        .or_insert(toml::Value::Table(Default::default()));
    planner
        .as_table_mut()
        .unwrap()
        .insert("iterations".into(), toml::Value::Integer(60));
    if let Some(vehicle) = vehicle {
        let vehicle: toml::Table = toml::from_str(vehicle).unwrap();
        doc.insert("vehicle".into(), toml::Value::Table(vehicle));
    }
    let path = dir.join("test.toml");
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}

const LENIENT: &str = "cruise_speed = 1.0\nmax_climb_angle_deg = 85.0\nmax_descent_angle_deg = 85.0\nmax_climb_rate = 20.0\nmax_descent_rate = 20.0\nmax_turn_angle_deg = 180.0\nmax_alt_above_home = 300.0\nchange_speed = true";

/// QGroundControl's loader rules (PlanMasterController::loadFromFile,
/// MissionController::_loadJsonMissionFileV2, SimpleMissionItem::load,
/// MissionItem::load, JsonHelper::validateKeyTypes where null passes for a
/// double), checked independently of dhole's own reader.
fn qgc_accepts(doc: &Value) -> Result<(), String> {
    let num_or_null = |v: &Value| v.is_number() || v.is_null();
    if doc["fileType"] != "Plan" {
        return Err("fileType".into());
    }
    if doc["version"] != 1 {
        return Err("version".into());
    }
    for key in ["mission", "geoFence", "rallyPoints"] {
        if !doc[key].is_object() {
            return Err(format!("{key} missing"));
        }
    }
    if !doc["groundStation"].is_string() {
        return Err("groundStation".into());
    }
    let m = &doc["mission"];
    if m["version"] != 2 {
        return Err("mission.version".into());
    }
    for key in ["firmwareType", "vehicleType", "cruiseSpeed", "hoverSpeed"] {
        if !m[key].is_number() {
            return Err(format!("mission.{key}"));
        }
    }
    let home = m["plannedHomePosition"]
        .as_array()
        .ok_or("plannedHomePosition")?;
    if home.len() != 3 || !home.iter().all(Value::is_number) {
        return Err("plannedHomePosition".into());
    }
    for (i, it) in m["items"].as_array().ok_or("items")?.iter().enumerate() {
        if it["type"] != "SimpleItem" {
            return Err(format!("items[{i}].type"));
        }
        if !it["frame"].is_number()
            || !it["command"].is_number()
            || !it["autoContinue"].is_boolean()
        {
            return Err(format!("items[{i}] frame/command/autoContinue"));
        }
        if !it["doJumpId"].is_number() {
            return Err(format!("items[{i}].doJumpId"));
        }
        let p = it["params"]
            .as_array()
            .ok_or(format!("items[{i}].params"))?;
        if p.len() != 7 || !p.iter().all(num_or_null) {
            return Err(format!("items[{i}].params"));
        }
        let alt_keys = ["AltitudeMode", "Altitude", "AMSLAltAboveTerrain"];
        let present = alt_keys.iter().filter(|k| it.get(**k).is_some()).count();
        if present != 0 && (present != 3 || !alt_keys.iter().all(|k| num_or_null(&it[*k]))) {
            return Err(format!("items[{i}] altitude keys"));
        }
    }
    Ok(())
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Rows of a .waypoints file, split strictly on tabs as QGroundControl does.
fn wpl_rows(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("QGC WPL 110"));
    lines
        .map(|l| l.split('\t').map(str::to_string).collect())
        .collect()
}

#[test]
fn plan_writes_a_mission_that_check_passes_and_a_broken_copy_fails() {
    let dir = tempfile::tempdir().unwrap();
    let toml = mission_toml(dir.path(), Some(LENIENT));
    let out = run_in(
        &[
            "plan",
            toml.to_str().unwrap(),
            "--out",
            "out",
            "--no-render",
        ],
        dir.path(),
    );
    assert_eq!(code(&out), 0, "{}", text(&out));
    assert!(text(&out).contains("PASS"), "{}", text(&out));
    let outdir = dir.path().join("out");
    for f in ["plan.json", "mission.plan", "mission.waypoints"] {
        assert!(outdir.join(f).is_file(), "{f} missing");
    }

    // plan.json traces every item back: home, waypoints with map points.
    let plan = read_json(&outdir.join("plan.json"));
    assert_eq!(plan["home"]["lat"], -35.363262);
    assert_eq!(plan["home"]["alt_amsl"], 584.0);
    assert_eq!(plan["mission_check"]["passed"], true);
    let wps = plan["waypoints"].as_array().unwrap();
    for key in [
        "index", "command", "local", "lat", "lon", "alt_rel", "alt_amsl", "lift_m",
    ] {
        assert!(wps[0].get(key).is_some(), "waypoint key {key}");
    }
    assert_eq!(wps[0]["command"], 22, "TAKEOFF first");
    assert_eq!(wps[1]["command"], 178, "then DO_CHANGE_SPEED");
    assert_eq!(wps.last().unwrap()["command"], 21, "LAND last");
    // The takeoff climbs above the start; the goal waypoint is the goal.
    let start = plan["start"].as_array().unwrap();
    assert_eq!(wps[0]["local"][0], start[0]);
    let goal_wp = &wps[wps.len() - 2];
    assert_eq!(goal_wp["local"], plan["goal"]);

    // The .plan passes QGroundControl's loader rules and matches plan.json.
    let qgc = read_json(&outdir.join("mission.plan"));
    qgc_accepts(&qgc).unwrap();
    let items = qgc["mission"]["items"].as_array().unwrap();
    assert_eq!(items.len(), wps.len(), "home is not an item");
    assert_eq!(qgc["mission"]["plannedHomePosition"][0], -35.363262);
    for (it, wp) in items.iter().zip(wps) {
        assert_eq!(it["command"], wp["command"]);
        if let Some(lat) = wp["lat"].as_f64() {
            assert!((it["params"][4].as_f64().unwrap() - lat).abs() < 1e-7);
            assert!((it["params"][5].as_f64().unwrap() - wp["lon"].as_f64().unwrap()).abs() < 1e-7);
        }
    }

    // The .waypoints: home row 0, then the items, 12 tab-separated fields,
    // >= 7 decimals, coordinates as in plan.json.
    let rows = wpl_rows(&outdir.join("mission.waypoints"));
    assert_eq!(rows.len(), wps.len() + 1);
    assert_eq!(&rows[0][..4], ["0", "1", "0", "16"]);
    assert_eq!(rows[0][8].parse::<f64>().unwrap(), -35.363262);
    for (row, wp) in rows[1..].iter().zip(wps) {
        assert_eq!(row.len(), 12);
        assert_eq!(row[3], wp["command"].to_string());
        assert!(row[8].split('.').nth(1).unwrap().len() >= 7);
        if let Some(lat) = wp["lat"].as_f64() {
            assert!((row[8].parse::<f64>().unwrap() - lat).abs() < 1e-7);
        }
    }

    // dhole check passes on all three.
    for f in ["out/plan.json", "out/mission.plan", "out/mission.waypoints"] {
        let c = run_in(&["check", f], dir.path());
        assert_eq!(code(&c), 0, "{f}: {}", text(&c));
        let c = run_in(
            &["check", f, "--mission", toml.to_str().unwrap()],
            dir.path(),
        );
        assert_eq!(code(&c), 0, "{f} with --mission: {}", text(&c));
    }

    // A hand-broken copy: the middle waypoint pushed down to the ground.
    let mid = rows.len() / 2;
    let mut broken = rows.clone();
    broken[mid][10] = "0.000000".into();
    let body: Vec<String> = broken.iter().map(|r| r.join("\t")).collect();
    let copy = dir.path().join("broken.waypoints");
    std::fs::write(&copy, format!("QGC WPL 110\n{}\n", body.join("\n"))).unwrap();
    let c = run_in(
        &[
            "check",
            "broken.waypoints",
            "--mission",
            toml.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(code(&c), 1, "{}", text(&c));
    assert!(
        text(&c).contains(&format!("item {mid}: clearance above")),
        "{}",
        text(&c)
    );
    assert!(text(&c).contains("FAIL"));
}

#[test]
fn missions_planned_with_the_paper_vehicle_pass_their_check() {
    // paper.toml's own limits (2 m/s, 135 deg turns, 60 deg slopes):
    // turn-backs are cut, steep legs slowed, margins repaired, so what
    // `dhole plan` writes passes `dhole check` in every file.
    let dir = tempfile::tempdir().unwrap();
    let toml = mission_toml(dir.path(), None);
    let toml = toml.to_str().unwrap();
    for seed in ["1", "2", "3", "4"] {
        let out = run_in(
            &["plan", toml, "--seed", seed, "--out", seed, "--no-render"],
            dir.path(),
        );
        assert_eq!(code(&out), 0, "{}", text(&out));
        assert!(
            !text(&out).contains("warning: the mission fails its check"),
            "seed {seed}: {}",
            text(&out)
        );
        let plan = read_json(&dir.path().join(seed).join("plan.json"));
        assert_eq!(plan["mission_check"]["passed"], true, "seed {seed}");
        // Every slowed leg is a DO_CHANGE_SPEED in the files.
        let slowed = plan["mission_check"]["slowed_legs"].as_array().unwrap();
        let wpl = std::fs::read_to_string(dir.path().join(seed).join("mission.waypoints")).unwrap();
        let changes = wpl
            .lines()
            .filter(|l| l.split('\t').nth(3) == Some("178"))
            .count();
        assert_eq!(changes > 0, !slowed.is_empty(), "seed {seed}: {wpl}");
        for f in ["plan.json", "mission.plan", "mission.waypoints"] {
            let path = format!("{seed}/{f}");
            let c = run_in(&["check", &path, "--mission", toml], dir.path());
            assert_eq!(code(&c), 0, "seed {seed} {f}: {}", text(&c));
        }
    }
}

#[test]
fn plan_and_check_agree() {
    // With the default (fast, 10 m/s) vehicle the paper map's climbs are
    // usually too steep. A mission that passes its check is written and
    // `dhole check` passes every file; one that fails is not written: exit
    // 1, every broken rule on standard error, plan.json with the curve only.
    let dir = tempfile::tempdir().unwrap();
    let toml = mission_toml(dir.path(), Some(""));
    let out = run_in(
        &[
            "plan",
            toml.to_str().unwrap(),
            "--out",
            "out",
            "--no-render",
            "--quiet",
        ],
        dir.path(),
    );
    let plan = read_json(&dir.path().join("out/plan.json"));
    match code(&out) {
        0 => {
            assert_eq!(plan["mission_check"]["passed"], true, "{}", text(&out));
            for f in ["out/plan.json", "out/mission.plan", "out/mission.waypoints"] {
                let c = run_in(&["check", f], dir.path());
                assert_eq!(code(&c), 0, "{f}: {}", text(&c));
            }
        }
        1 => {
            let t = text(&out);
            assert!(t.contains("the planned mission fails its check"), "{t}");
            let listed = String::from_utf8_lossy(&out.stderr)
                .lines()
                .filter(|l| l.starts_with("  item "))
                .count();
            assert!(listed > 0, "{t}");
            assert!(plan["mission_check"].is_null() && plan["waypoints"].is_null());
            for f in ["out/mission.plan", "out/mission.waypoints"] {
                assert!(!dir.path().join(f).exists(), "{f} was written: {t}");
            }
        }
        c => panic!("exit {c}: {}", text(&out)),
    }
}

#[test]
fn check_refuses_unreadable_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.waypoints"), "QGC WPL 110\n0\t1\t0\n").unwrap();
    std::fs::write(dir.path().join("bad.plan"), "{ not json").unwrap();
    std::fs::write(dir.path().join("m.txt"), "hello").unwrap();
    let paper = repo().join("missions/paper.toml");
    let paper = paper.to_str().unwrap();
    for (file, needle) in [
        ("bad.waypoints", "line 2"),
        ("bad.plan", "line 1, column"),
        ("m.txt", "unknown mission file type"),
        ("missing.plan", "cannot read"),
    ] {
        let c = run_in(&["check", file, "--mission", paper], dir.path());
        assert_eq!(code(&c), 2, "{file}: {}", text(&c));
        assert!(
            text(&c).contains(file) && text(&c).contains(needle),
            "{file}: {}",
            text(&c)
        );
    }
    // A good file with nothing to judge it against.
    let example = repo().join("missions/examples/sitl-square.waypoints");
    std::fs::copy(&example, dir.path().join("alone.waypoints")).unwrap();
    let c = run_in(&["check", "alone.waypoints"], dir.path());
    assert_eq!(code(&c), 2, "{}", text(&c));
    assert!(text(&c).contains("--mission"), "{}", text(&c));
    let c = run_in(
        &["check", "alone.waypoints", "--mission", paper],
        dir.path(),
    );
    assert_eq!(code(&c), 0, "{}", text(&c));
}

#[test]
fn export_writes_every_format_and_refuses_px4_terrain() {
    let dir = tempfile::tempdir().unwrap();
    let toml = mission_toml(dir.path(), Some(LENIENT));
    let out = run_in(
        &[
            "plan",
            toml.to_str().unwrap(),
            "--out",
            "out",
            "--no-render",
            "--quiet",
        ],
        dir.path(),
    );
    assert_eq!(code(&out), 0, "{}", text(&out));
    let plan = read_json(&dir.path().join("out/plan.json"));
    let n_items = plan["waypoints"].as_array().unwrap().len();

    let e = run_in(
        &[
            "export",
            "out/plan.json",
            "--format",
            "plan",
            "--firmware",
            "px4",
            "--alt-ref",
            "amsl",
            "-o",
            "px4.plan",
        ],
        dir.path(),
    );
    assert_eq!(code(&e), 0, "{}", text(&e));
    let px4 = read_json(&dir.path().join("px4.plan"));
    qgc_accepts(&px4).unwrap();
    assert_eq!(px4["mission"]["firmwareType"], 12);
    let items = px4["mission"]["items"].as_array().unwrap();
    assert_eq!(items.len(), n_items);
    assert_eq!(
        items[1]["frame"], 2,
        "PX4: DO_CHANGE_SPEED in MAV_FRAME_MISSION"
    );
    assert_eq!(items[2]["frame"], 0, "AMSL");
    let amsl = items[2]["params"][6].as_f64().unwrap();
    let want = plan["waypoints"][2]["alt_amsl"].as_f64().unwrap();
    assert!((amsl - want).abs() < 1e-3, "{amsl} vs {want}");

    let e = run_in(
        &[
            "export",
            "out/plan.json",
            "--firmware",
            "px4",
            "--alt-ref",
            "terrain",
            "-o",
            "t.plan",
        ],
        dir.path(),
    );
    assert_eq!(code(&e), 2, "{}", text(&e));
    assert!(
        text(&e).contains("PX4 refuses terrain-frame"),
        "{}",
        text(&e)
    );
    assert!(!dir.path().join("t.plan").exists());

    let e = run_in(
        &[
            "export",
            "out/plan.json",
            "--alt-ref",
            "terrain",
            "-o",
            "t.waypoints",
        ],
        dir.path(),
    );
    // ArduPilot takes the terrain frame, and the legs are then judged as
    // it flies them (its 100 m grid over the peaks, shifted by the
    // reference offset): this relative plan's leg to item 5 comes 1.25 m
    // short, so nothing is written.
    assert_eq!(code(&e), 1, "{}", text(&e));
    assert!(
        text(&e).contains("item 5: clearance above terrain")
            && text(&e).contains("as flown in the terrain frame"),
        "{}",
        text(&e)
    );
    assert!(!dir.path().join("t.waypoints").exists());

    let e = run_in(
        &[
            "export",
            "out/plan.json",
            "--format",
            "geojson",
            "-o",
            "m.geojson",
        ],
        dir.path(),
    );
    assert_eq!(code(&e), 0, "{}", text(&e));
    let gj = read_json(&dir.path().join("m.geojson"));
    assert_eq!(gj["type"], "FeatureCollection");
    let features = gj["features"].as_array().unwrap();
    assert_eq!(features[0]["geometry"]["type"], "LineString");
    assert_eq!(
        features[0]["geometry"]["coordinates"]
            .as_array()
            .unwrap()
            .len(),
        plan["path"].as_array().unwrap().len()
    );
    assert_eq!(
        features[0]["geometry"]["coordinates"][0]
            .as_array()
            .unwrap()
            .len(),
        3,
        "3D"
    );
    assert!(features.iter().any(|f| f["properties"]["command"] == 22));

    let e = run_in(&["export", "out/plan.json", "-o", "m.kml"], dir.path());
    assert_eq!(code(&e), 0, "{}", text(&e));
    let kml = std::fs::read_to_string(dir.path().join("m.kml")).unwrap();
    assert!(kml.contains("<altitudeMode>absolute</altitudeMode>"));

    let e = run_in(&["export", "out/plan.json", "-o", "m.txt"], dir.path());
    assert_eq!(code(&e), 2, "{}", text(&e));
}
