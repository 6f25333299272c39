//! `dhole track` as an operator runs it after a flight: telemetry logs
//! written here frame by frame (as a ground station records them) from
//! tracks that follow the plan, dip below h_safe, cross a no-fly zone or
//! fly level into the DEM's hills, judged against the plan.json they were
//! flown from.

use crate::common::{run_in, text};
use dhole::mission::model::{Anchor, MapPoint};
use dhole::plan::pipeline::anchor_for;
use dhole::plan::PlanRecord;
use dhole::terrain::Surface;
use mavlink::dialects::ardupilotmega as ap;
use mavlink::{MavHeader, MavlinkVersion};
use std::path::{Path, PathBuf};
use std::process::Output;

/// Plan `mission` into `dir/NAME/plan.json`.
fn plan(dir: &Path, mission: &str) -> PathBuf {
    let m = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("missions")
        .join(mission);
    let out = dir.join(mission.trim_end_matches(".toml"));
    let o = run_in(
        &[
            "plan",
            m.to_str().unwrap(),
            "--quiet",
            "--no-render",
            "--out",
            out.to_str().unwrap(),
        ],
        dir,
    );
    assert!(o.status.success(), "{}", text(&o));
    // The synthetic tracks below fly at their own pace, not the vehicle's:
    // the estimate is taken out here and put back where the test judges it.
    let path = out.join("plan.json");
    let mut v: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    if let Some(c) = v["mission_check"].as_object_mut() {
        c.remove("flight_time_s");
    }
    std::fs::write(&path, serde_json::to_vec_pretty(&v).unwrap()).unwrap();
    path
}

fn read_plan(path: &Path) -> PlanRecord {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// The planned legs, as `dhole track` reads them: the ground below the
/// take-off, every positioned item, above the landing point, the landing.
fn legs(plan: &PlanRecord, ground: &dyn Surface) -> Vec<MapPoint> {
    let mut pts: Vec<MapPoint> = Vec::new();
    for w in plan.waypoints.as_ref().unwrap() {
        let Some(p) = w.local else { continue };
        let p = MapPoint::from_array(p);
        if pts.is_empty() {
            pts.push(MapPoint {
                z: ground.height(p.x, p.y),
                ..p
            });
        }
        if w.command == 21 {
            let prev = *pts.last().unwrap();
            pts.push(MapPoint { z: prev.z, ..p });
        }
        pts.push(p);
    }
    pts
}

/// Points along a polyline every `step` metres.
fn fly(pts: &[MapPoint], step: f64) -> Vec<MapPoint> {
    let mut out = vec![pts[0]];
    for w in pts.windows(2) {
        let n = (w[0].distance(w[1]) / step).ceil().max(1.0) as usize;
        out.extend((1..=n).map(|i| w[0].lerp(w[1], i as f64 / n as f64)));
    }
    out
}

/// A .tlog of a flight through `track` (map points), five reports a
/// second at 1 m spacing, armed from the first to the last point, with a
/// ground station's HEARTBEAT as well and one MAVLink 1 frame.
fn tlog(anchor: &Anchor, track: &[MapPoint]) -> Vec<u8> {
    let mut b = Vec::new();
    let mut t_us: u64 = 1_700_000_000_000_000;
    let put = |b: &mut Vec<u8>, t: u64, sys: u8, v: MavlinkVersion, m: &ap::MavMessage| {
        b.extend_from_slice(&t.to_be_bytes());
        let h = MavHeader {
            system_id: u32::from(sys),
            component_id: 1,
            sequence: 0,
        };
        mavlink::write_versioned_msg(b, v, h, m).unwrap();
    };
    let beat = |mavtype, armed: bool| {
        ap::MavMessage::HEARTBEAT(ap::HEARTBEAT_DATA {
            custom_mode: 3,
            mavtype,
            autopilot: if mavtype == ap::MavType::MAV_TYPE_GCS {
                ap::MavAutopilot::MAV_AUTOPILOT_INVALID
            } else {
                ap::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA
            },
            base_mode: if armed {
                ap::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            } else {
                ap::MavModeFlag::empty()
            },
            system_status: ap::MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    };
    let home = anchor.home();
    put(
        &mut b,
        t_us,
        255,
        MavlinkVersion::V2,
        &beat(ap::MavType::MAV_TYPE_GCS, false),
    );
    let quad = ap::MavType::MAV_TYPE_QUADROTOR;
    put(&mut b, t_us, 1, MavlinkVersion::V2, &beat(quad, false));
    let mut boot_ms = 30_000u32;
    let pos = |p: MapPoint, boot_ms: u32| {
        let g = anchor.to_geodetic(p);
        ap::MavMessage::GLOBAL_POSITION_INT(ap::GLOBAL_POSITION_INT_DATA {
            time_boot_ms: boot_ms,
            lat: (g.lat_deg * 1e7).round() as i32,
            lon: (g.lon_deg * 1e7).round() as i32,
            alt: (g.height_m * 1e3).round() as i32,
            relative_alt: ((g.height_m - home.alt_amsl) * 1e3).round() as i32,
            vx: 0,
            vy: 0,
            vz: 0,
            hdg: 0,
        })
    };
    // Standing on the ground, then armed.
    put(&mut b, t_us, 1, MavlinkVersion::V1, &pos(track[0], boot_ms));
    put(&mut b, t_us, 1, MavlinkVersion::V2, &beat(quad, true));
    for (i, p) in track.iter().enumerate() {
        t_us += 200_000;
        boot_ms += 200;
        put(&mut b, t_us, 1, MavlinkVersion::V2, &pos(*p, boot_ms));
        if i % 5 == 0 {
            put(&mut b, t_us, 1, MavlinkVersion::V2, &beat(quad, true));
        }
    }
    t_us += 1_000_000;
    put(&mut b, t_us, 1, MavlinkVersion::V2, &beat(quad, false));
    b
}

struct Flight {
    plan: PlanRecord,
    anchor: Anchor,
    ground: dhole::terrain::Ground,
}

fn flight(plan_path: &Path) -> Flight {
    let plan = read_plan(plan_path);
    let ground = plan.ground().unwrap();
    let anchor = anchor_for(plan.start, &ground, plan.home.unwrap()).unwrap();
    Flight {
        plan,
        anchor,
        ground,
    }
}

fn track(dir: &Path, name: &str, log: &[u8], plan: &Path, extra: &[&str]) -> Output {
    let file = dir.join(name);
    std::fs::write(&file, log).unwrap();
    let mut args = vec![
        "track",
        file.to_str().unwrap(),
        "--plan",
        plan.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run_in(&args, dir)
}

fn line<'a>(out: &'a str, name: &str) -> &'a str {
    out.lines()
        .find(|l| l.get(5..).is_some_and(|r| r.starts_with(name)))
        .unwrap_or_else(|| panic!("no `{name}` line in:\n{out}"))
}

#[test]
fn a_track_along_the_legs_passes_and_is_drawn_over_the_plan() {
    let dir = tempfile::tempdir().unwrap();
    let plan_path = plan(dir.path(), "paper.toml");
    let f = flight(&plan_path);
    let path = fly(&legs(&f.plan, &f.ground), 1.0);
    let log = tlog(&f.anchor, &path);
    let o = track(
        dir.path(),
        "ok.tlog",
        &log,
        &plan_path,
        &["-o", "flown.png"],
    );
    let out = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert!(line(&out, "clearance").starts_with("ok"), "{out}");
    assert!(line(&out, "landing").starts_with("ok"), "{out}");
    assert!(line(&out, "legs").contains("0.0"), "{out}");
    assert!(line(&out, "flight time").contains("no estimate"), "{out}");
    for png in ["flown.png", "flown-profile.png"] {
        let bytes = std::fs::read(dir.path().join(png)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{png}");
    }

    // With an estimate: the flown time is judged against it.
    let flown_s = path.len() as f64 * 0.2;
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&plan_path).unwrap()).unwrap();
    for (estimate, ok) in [(flown_s, true), (flown_s * 1.5, false)] {
        v["mission_check"]["flight_time_s"] = serde_json::json!(estimate);
        let p = dir.path().join("estimated.json");
        std::fs::write(&p, serde_json::to_vec(&v).unwrap()).unwrap();
        let o = track(dir.path(), "ok.tlog", &log, &p, &[]);
        let out = text(&o);
        assert_eq!(o.status.code(), Some(if ok { 0 } else { 1 }), "{out}");
        assert!(
            line(&out, "flight time").starts_with(if ok { "ok" } else { "FAIL" }),
            "{out}"
        );
    }
}

#[test]
fn a_dip_below_h_safe_fails_with_where_it_happened() {
    let dir = tempfile::tempdir().unwrap();
    let plan_path = plan(dir.path(), "paper.toml");
    let f = flight(&plan_path);
    let mut path = fly(&legs(&f.plan, &f.ground), 1.0);
    let n = path.len();
    for p in &mut path[n * 2 / 5..n * 3 / 5] {
        p.z = f.ground.height(p.x, p.y) + 4.0;
    }
    let o = track(
        dir.path(),
        "dip.tlog",
        &tlog(&f.anchor, &path),
        &plan_path,
        &[],
    );
    let out = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let l = line(&out, "clearance");
    let least: f64 = l
        .split("least ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        l.starts_with("FAIL") && (3.9..=4.01).contains(&least),
        "{out}"
    );
    assert!(l.contains("above terrain (held to 10.00 m)"), "{out}");
    assert!(out.contains("track FAILED"), "{out}");
}

#[test]
fn crossing_the_no_fly_zone_fails() {
    let dir = tempfile::tempdir().unwrap();
    let plan_path = plan(dir.path(), "paper-nofly.toml");
    let f = flight(&plan_path);
    let l = legs(&f.plan, &f.ground);
    let (first, last) = (l[1], l[l.len() - 2]);
    // Straight from the take-off point to above the goal, 60 m up: over
    // every hill, through the school's circle at (50, 50).
    let high = |p: MapPoint| MapPoint { z: 60.0, ..p };
    let route = [l[0], first, high(first), high(last), last, l[l.len() - 1]];
    let o = track(
        dir.path(),
        "nofly.tlog",
        &tlog(&f.anchor, &fly(&route, 1.0)),
        &plan_path,
        &["--max-deviation", "1000"],
    );
    let out = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let z = line(&out, "zones");
    assert!(
        z.starts_with("FAIL") && z.contains("entered zone `school`"),
        "{out}"
    );
    assert!(line(&out, "clearance").starts_with("ok"), "{out}");
}

#[test]
fn a_dem_mission_is_judged_over_the_dem_not_the_plans_empty_terrain() {
    let dir = tempfile::tempdir().unwrap();
    let plan_path = plan(dir.path(), "jacksboro.toml");
    let f = flight(&plan_path);
    let l = legs(&f.plan, &f.ground);
    // Along the legs: passes.
    let along = fly(&l, 2.0);
    let o = track(
        dir.path(),
        "legs.tlog",
        &tlog(&f.anchor, &along),
        &plan_path,
        &[],
    );
    let out = text(&o);
    assert_eq!(o.status.code(), Some(0), "{out}");
    assert!(line(&out, "clearance").contains("above terrain"), "{out}");
    assert!(out.contains("over the DEM"), "{out}");
    // Level at the take-off altitude straight to the goal: into the hills
    // the DEM holds (the plan's Gaussian terrain is empty and flat).
    let (first, last) = (l[1], l[l.len() - 1]);
    let level = [l[0], first, MapPoint { z: first.z, ..last }, last];
    let o = track(
        dir.path(),
        "level.tlog",
        &tlog(&f.anchor, &fly(&level, 2.0)),
        &plan_path,
        &["--max-deviation", "10000"],
    );
    let out = text(&o);
    assert_eq!(o.status.code(), Some(1), "{out}");
    let c = line(&out, "clearance");
    assert!(c.starts_with("FAIL") && c.contains("least -"), "{out}");
    assert!(line(&out, "surface").starts_with("FAIL"), "{out}");
}

#[test]
fn a_garbled_or_cut_log_is_bad_input_and_nothing_is_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let plan_path = plan(dir.path(), "paper.toml");
    let f = flight(&plan_path);
    let log = tlog(&f.anchor, &fly(&legs(&f.plan, &f.ground), 1.0));
    let cut = &log[..log.len() - 7];
    let o = track(dir.path(), "cut.tlog", cut, &plan_path, &["-o", "cut.png"]);
    let out = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}");
    assert!(
        out.contains("cut.tlog: byte ") && out.contains("ends inside a record"),
        "{out}"
    );
    let o = track(
        dir.path(),
        "text.tlog",
        b"lat,lon,alt\n1,2,3\n",
        &plan_path,
        &["-o", "text.png"],
    );
    let out = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}");
    assert!(out.contains("byte 8:"), "{out}");
    assert!(!dir.path().join("cut.png").exists() && !dir.path().join("text.png").exists());
    // A plan without a mission is bad input too, naming the key.
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&plan_path).unwrap()).unwrap();
    v.as_object_mut().unwrap().remove("waypoints");
    let p = dir.path().join("nomission.json");
    std::fs::write(&p, serde_json::to_vec(&v).unwrap()).unwrap();
    let o = track(dir.path(), "ok.tlog", &log, &p, &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("key `waypoints`"), "{}", text(&o));
}
