//! Mission, fence and rally points in one upload: `dhole plan` then
//! `dhole upload --verify` against the mock (both personalities, 20 % loss
//! and 20 % duplicates) sends and verifies all three lists; a ground
//! station written with pymavlink (sitl/pymavlink_lists.py) reads the
//! mock's lists and they match the .plan's `geoFence` and `rallyPoints`.
//! Bad fences and rally points are refused with exit 2 before anything
//! is sent.

use crate::common::link as link_common;
use crate::common::text;

use link_common::Mock;

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::Duration;

fn mock(args: &[&str]) -> Mock {
    let listen = ["--listen", "udpin:127.0.0.1:0"];
    link_common::mock(&[&listen[..], args].concat())
}

/// `dhole ARGS` in `dir`, killed after `limit`.
fn run(args: &[&str], dir: &Path, limit: Duration) -> Output {
    run_command(crate::common::dhole(), args, dir, limit)
}

/// ARGS[0] ARGS[1..] (another program) in `dir`, killed after `limit`.
fn run_program(args: &[&str], dir: &Path, limit: Duration) -> Output {
    run_command(Command::new(args[0]), &args[1..], dir, limit)
}

fn run_command(mut cmd: Command, args: &[&str], dir: &Path, limit: Duration) -> Output {
    crate::common::output_within(cmd.args(args).current_dir(dir), limit)
}

fn plan(dir: &Path) {
    let mission = Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper-nofly.toml");
    let out = run(
        &[
            "plan",
            mission.to_str().unwrap(),
            "--quiet",
            "--no-render",
            "--out",
            "out",
        ],
        dir,
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", text(&out));
}

fn pymavlink() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import pymavlink"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok && std::env::var_os("CI").is_some() {
        panic!("pymavlink is required under CI (pip install pymavlink)");
    }
    ok
}

fn e7(v: &Value) -> i64 {
    (v.as_f64().unwrap() * 1e7).round() as i64
}

/// A MISSION_ITEM_INT x or y against the file's degrees: equal, or one
/// 1e-7 degree less (PX4 keeps doubles and truncates on the way back).
fn near(wire: f64, deg: &Value) -> bool {
    let d = e7(deg) - wire as i64;
    d == 0 || d.abs() == 1
}

/// The lists pymavlink reads from the vehicle, by mission_type.
fn read_with_pymavlink(connect: &str, dir: &Path) -> Vec<Vec<Vec<f64>>> {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/sitl/pymavlink_lists.py");
    let out = run_program(
        &["python3", script, "--connect", connect],
        dir,
        Duration::from_secs(90),
    );
    assert!(out.status.success(), "{}", text(&out));
    let mut lists = vec![Vec::new(); 3];
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let v: Value = serde_json::from_str(line).unwrap();
        let t = v["mission_type"].as_u64().unwrap() as usize;
        lists[t] = v["items"]
            .as_array()
            .unwrap()
            .iter()
            .map(|i| {
                i.as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect()
            })
            .collect();
    }
    lists
}

#[test]
fn plan_then_upload_verify_sends_mission_fence_and_rally_through_a_lossy_link() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan(d);
    let doc: Value =
        serde_json::from_slice(&std::fs::read(d.join("out/mission.plan")).unwrap()).unwrap();
    let polygon = &doc["geoFence"]["polygons"][0]["polygon"];
    let circle = &doc["geoFence"]["circles"][0]["circle"];
    let rally = doc["rallyPoints"]["points"].as_array().unwrap();
    for firmware in ["ardupilot", "px4"] {
        let m = mock(&[
            "--firmware",
            firmware,
            "--loss",
            "0.2",
            "--duplicate",
            "0.2",
            "--seed",
            "7",
        ]);
        let out = run(
            &[
                "upload",
                "out/mission.plan",
                "--connect",
                &m.connect,
                "--verify",
                "--timeout-ms",
                "200",
                "--retries",
                "20",
            ],
            d,
            Duration::from_secs(120),
        );
        let t = text(&out);
        assert!(out.status.success(), "{firmware}: {t}");
        assert!(
            t.contains("verified: the vehicle holds the"),
            "{firmware}: {t}"
        );
        assert!(
            t.contains("fence: uploaded 5 items") && t.contains("verified fence"),
            "{firmware}: {t}"
        );
        assert!(
            t.contains("rally: uploaded 2 items") && t.contains("verified rally"),
            "{firmware}: {t}"
        );
        if !pymavlink() {
            link_common::tool_missing(
                "the pymavlink reading: python3 with pymavlink not found (pip install pymavlink)",
            );
            continue;
        }
        let lists = read_with_pymavlink(&m.connect, d);
        let fence = &lists[1];
        // The inclusion polygon's four vertices (5001, count 4), then the
        // exclusion circle (5004, radius).
        assert_eq!(fence.len(), 5, "{firmware}: {fence:?}");
        for (k, v) in polygon.as_array().unwrap().iter().enumerate() {
            let it = &fence[k];
            assert_eq!((it[1] as u16, it[3]), (5001, 4.0), "{firmware}: {it:?}");
            // MAV_FRAME_GLOBAL, or PX4's _INT synonym on the way back.
            assert!(matches!(it[2] as u8, 0 | 5), "{firmware}: {it:?}");
            assert!(
                near(it[4], &v[0]) && near(it[5], &v[1]),
                "{firmware}: vertex {k} {it:?} {v}"
            );
        }
        let c = &fence[4];
        assert_eq!(c[1] as u16, 5004, "{firmware}: {c:?}");
        assert!(matches!(c[2] as u8, 0 | 5), "{firmware}: {c:?}");
        assert_eq!(c[3], circle["radius"].as_f64().unwrap());
        assert!(near(c[4], &circle["center"][0]) && near(c[5], &circle["center"][1]));
        let r = &lists[2];
        assert_eq!(r.len(), rally.len(), "{firmware}: {r:?}");
        for (k, p) in rally.iter().enumerate() {
            let it = &r[k];
            assert_eq!(it[1] as u16, 5100);
            assert!(
                matches!(it[2] as u8, 3 | 6),
                "{firmware}: rally frame {}",
                it[2]
            );
            assert!(
                near(it[4], &p[0]) && near(it[5], &p[1]),
                "{firmware}: rally {k}"
            );
            // ArduPilot keeps whole metres (dhole sends them rounded).
            let tolerance = if firmware == "ardupilot" { 0.5 } else { 0.01 };
            assert!(
                (it[6] - p[2].as_f64().unwrap()).abs() <= tolerance,
                "{firmware}: rally {k} altitude {} for {}",
                it[6],
                p[2]
            );
        }
        assert!(!lists[0].is_empty(), "{firmware}: the mission is there too");
    }
}

#[test]
fn bad_fences_and_rally_points_are_refused_before_anything_is_sent() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan(d);
    let doc: Value =
        serde_json::from_slice(&std::fs::read(d.join("out/mission.plan")).unwrap()).unwrap();
    let m = mock(&[
        "--firmware",
        "ardupilot",
        "--store",
        d.join("held.plan").to_str().unwrap(),
    ]);
    let try_upload = |name: &str, edit: &dyn Fn(&mut Value)| -> String {
        let mut bad = doc.clone();
        edit(&mut bad);
        let file = d.join("out").join(name);
        std::fs::write(&file, serde_json::to_vec_pretty(&bad).unwrap()).unwrap();
        let out = run(
            &[
                "upload",
                file.to_str().unwrap(),
                "--connect",
                &m.connect,
                "--wait-ms",
                "3000",
            ],
            d,
            Duration::from_secs(30),
        );
        assert_eq!(out.status.code(), Some(2), "{name}: {}", text(&out));
        assert!(
            !d.join("held.plan").exists(),
            "{name}: something was uploaded"
        );
        text(&out)
    };
    let t = try_upload("bow.plan", &|v| {
        let p = v["geoFence"]["polygons"][0]["polygon"]
            .as_array_mut()
            .unwrap();
        p.swap(1, 2);
    });
    assert!(
        t.contains("geoFence.polygons[0]") && t.contains("self-intersecting"),
        "{t}"
    );
    let t = try_upload("many.plan", &|v| {
        let c = v["geoFence"]["circles"][0]["circle"]["center"].clone();
        let (lat, lon) = (c[0].as_f64().unwrap(), c[1].as_f64().unwrap());
        let ring: Vec<Value> = (0..300)
            .map(|k| {
                let a = k as f64 / 300.0 * std::f64::consts::TAU;
                serde_json::json!([lat + 0.00005 * a.sin(), lon + 0.00005 * a.cos()])
            })
            .collect();
        v["geoFence"]["polygons"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({"inclusion": false, "polygon": ring, "version": 1}));
    });
    assert!(
        t.contains("geoFence.polygons[1]") && t.contains("300 vertices") && t.contains("255"),
        "{t}"
    );
    let t = try_upload("low.plan", &|v| {
        v["rallyPoints"]["points"][0][2] = serde_json::json!(-200.0);
    });
    assert!(
        t.contains("rallyPoints.points[0]") && t.contains("not above the terrain"),
        "{t}"
    );
    let t = try_upload("far.plan", &|v| {
        v["rallyPoints"]["points"][1][0] = serde_json::json!(-35.0);
    });
    assert!(
        t.contains("rallyPoints.points[1]") && t.contains("outside the inclusion fence"),
        "{t}"
    );
    let t = try_upload("away.plan", &|v| {
        for p in v["geoFence"]["polygons"][0]["polygon"]
            .as_array_mut()
            .unwrap()
        {
            p[0] = serde_json::json!(p[0].as_f64().unwrap() + 0.01);
        }
    });
    assert!(
        t.contains("home at (") && t.contains("outside the inclusion fence"),
        "{t}"
    );
}

#[test]
fn download_writes_all_three_and_clear_takes_only_what_it_is_told() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan(d);
    let doc: Value =
        serde_json::from_slice(&std::fs::read(d.join("out/mission.plan")).unwrap()).unwrap();
    let m = mock(&["--firmware", "px4"]);
    let link = ["--connect", m.connect.as_str(), "--wait-ms", "3000"];
    let up = run(
        &[&["upload", "out/mission.plan"][..], &link[..]].concat(),
        d,
        Duration::from_secs(60),
    );
    assert!(up.status.success(), "{}", text(&up));
    let down = run(
        &[&["download", "-o", "back.plan"][..], &link[..]].concat(),
        d,
        Duration::from_secs(60),
    );
    assert!(down.status.success(), "{}", text(&down));
    assert!(
        text(&down).contains("1 fence polygon(s), 1 fence circle(s), 2 rally point(s)"),
        "{}",
        text(&down)
    );
    let back: Value = serde_json::from_slice(&std::fs::read(d.join("back.plan")).unwrap()).unwrap();
    for (a, b) in [
        (
            &doc["geoFence"]["polygons"][0]["polygon"],
            &back["geoFence"]["polygons"][0]["polygon"],
        ),
        (
            &doc["rallyPoints"]["points"],
            &back["rallyPoints"]["points"],
        ),
    ] {
        let (a, b) = (a.as_array().unwrap(), b.as_array().unwrap());
        assert_eq!(a.len(), b.len());
        for (p, q) in a.iter().zip(b) {
            for k in 0..2 {
                assert!(
                    (p[k].as_f64().unwrap() - q[k].as_f64().unwrap()).abs() < 2e-7,
                    "{p} {q}"
                );
            }
        }
    }
    assert_eq!(back["geoFence"]["circles"][0]["inclusion"], false);
    // Clear the fence only: the rally points and the mission stay.
    let clear = run(
        &[&["clear", "--only", "fence"][..], &link[..]].concat(),
        d,
        Duration::from_secs(60),
    );
    assert!(clear.status.success(), "{}", text(&clear));
    assert!(
        text(&clear).contains("cleared the fence") && !text(&clear).contains("cleared the mission")
    );
    let down = run(
        &[&["download", "-o", "after.plan"][..], &link[..]].concat(),
        d,
        Duration::from_secs(60),
    );
    assert!(down.status.success(), "{}", text(&down));
    assert!(
        text(&down).contains("0 fence polygon(s), 0 fence circle(s), 2 rally point(s)"),
        "{}",
        text(&down)
    );
    // A .waypoints file cannot take a fence.
    let bad = run(
        &[
            &["download", "-o", "x.waypoints", "--only", "fence"][..],
            &link[..],
        ]
        .concat(),
        d,
        Duration::from_secs(30),
    );
    assert_eq!(bad.status.code(), Some(2), "{}", text(&bad));
}
