//! The mission, fence and rally lists on a real ArduCopter SITL, through the
//! `dhole` binary as a user runs it: for each example mission, `upload
//! --verify` exits 0, `download` gives back what the vehicle's storage keeps
//! of what was sent, and `clear` empties all three lists.
//!
//! The same upload, download and verify against `dhole mock-autopilot
//! --firmware ardupilot` gives the same downloaded lists, item for item:
//! the mock stores what the real vehicle stores.
//!
//! Each test starts its own vehicle at the mission's home (see
//! `sitl_common`); without a SITL binary they report themselves skipped,
//! and fail under CI (`DHOLE_REQUIRE_SITL`).

use crate::common::link as link_common;
use crate::common::sitl as sitl_common;

use dhole::link::gcs::verify::compare;
use dhole::link::storage::stored_mission;
use dhole::mission::raw::Firmware;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

/// Run `dhole ARGS` under a bound (a link command that hangs is a failure).
fn dhole(args: &[&str]) -> Output {
    crate::common::output_within(crate::common::dhole().args(args), Duration::from_secs(120))
}

fn ok(args: &[&str]) -> Output {
    let out = dhole(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "dhole {args:?}\nstdout:\n{}\nstderr:\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Plan `missions/NAME.toml` into `dir`; the .plan it wrote.
fn plan(name: &str, dir: &Path) -> PathBuf {
    let mission = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("missions/{name}.toml"));
    let out = dir.join("plan");
    ok(&[
        "plan",
        mission.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
        "--quiet",
        "--no-render",
    ]);
    out.join("mission.plan")
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("read .plan")).expect("parse .plan")
}

fn home_of(plan: &Value) -> sitl_common::Home {
    let h = &plan["mission"]["plannedHomePosition"];
    let f = |i: usize| h[i].as_f64().expect("plannedHomePosition");
    sitl_common::Home {
        lat: f(0),
        lon: f(1),
        alt_amsl: f(2),
        heading_deg: 0.0,
    }
}

fn raw(path: &Path) -> dhole::mission::raw::RawMission {
    dhole::mission::read_raw_mission(path).expect("a .plan dhole wrote reads back")
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// The downloaded fence and rally points are the sent ones, as ArduPilot
/// keeps them: positions to 1e-7 degree, circle radii and rally altitudes
/// in whole metres.
fn same_geo(sent: &Value, back: &Value) {
    let polys = |v: &Value| {
        v["geoFence"]["polygons"]
            .as_array()
            .cloned()
            .unwrap_or_default()
    };
    let circles = |v: &Value| {
        v["geoFence"]["circles"]
            .as_array()
            .cloned()
            .unwrap_or_default()
    };
    let rally = |v: &Value| {
        v["rallyPoints"]["points"]
            .as_array()
            .cloned()
            .unwrap_or_default()
    };
    let (ps, pb) = (polys(sent), polys(back));
    assert_eq!(ps.len(), pb.len(), "polygons: {ps:?} / {pb:?}");
    for (a, b) in ps.iter().zip(&pb) {
        assert_eq!(a["inclusion"], b["inclusion"]);
        let (va, vb) = (
            a["polygon"].as_array().unwrap(),
            b["polygon"].as_array().unwrap(),
        );
        assert_eq!(va.len(), vb.len());
        for (p, q) in va.iter().zip(vb) {
            for k in 0..2 {
                assert!(
                    close(p[k].as_f64().unwrap(), q[k].as_f64().unwrap(), 1.5e-7),
                    "{p} / {q}"
                );
            }
        }
    }
    let (cs, cb) = (circles(sent), circles(back));
    assert_eq!(cs.len(), cb.len(), "circles: {cs:?} / {cb:?}");
    for (a, b) in cs.iter().zip(&cb) {
        assert_eq!(a["inclusion"], b["inclusion"]);
        for k in 0..2 {
            let (p, q) = (&a["circle"]["center"][k], &b["circle"]["center"][k]);
            assert!(
                close(p.as_f64().unwrap(), q.as_f64().unwrap(), 1.5e-7),
                "{a} / {b}"
            );
        }
        let (ra, rb) = (
            a["circle"]["radius"].as_f64().unwrap(),
            b["circle"]["radius"].as_f64().unwrap(),
        );
        assert!(close(ra, rb, 1.0), "radius {ra} / {rb}");
    }
    let (rs, rb) = (rally(sent), rally(back));
    assert_eq!(rs.len(), rb.len(), "rally: {rs:?} / {rb:?}");
    for (p, q) in rs.iter().zip(&rb) {
        for k in 0..2 {
            assert!(
                close(p[k].as_f64().unwrap(), q[k].as_f64().unwrap(), 1.5e-7),
                "{p} / {q}"
            );
        }
        assert!(
            close(p[2].as_f64().unwrap(), q[2].as_f64().unwrap(), 0.5),
            "{p} / {q}"
        );
    }
}

fn lists_round_trip(name: &str) {
    let dir = tempfile::tempdir().expect("temp dir");
    let plan_file = plan(name, dir.path());
    let sent = json(&plan_file);
    let t0 = Instant::now();
    let Some(sitl) = sitl_common::Sitl::start(home_of(&sent)) else {
        return;
    };
    let connect = sitl.connect();
    let p = plan_file.to_str().expect("path");
    let up = ok(&["upload", p, "--connect", &connect, "--verify"]);
    let stdout = String::from_utf8_lossy(&up.stdout);
    assert!(stdout.contains("verified: the vehicle holds"), "{stdout}");
    // ArduCopter holds every flight parameter dhole reads before sending.
    let stderr = String::from_utf8_lossy(&up.stderr);
    assert!(
        stderr.contains("vehicle parameters (read from the vehicle)")
            && !stderr.contains("has no value for"),
        "{stderr}"
    );

    let back = dir.path().join("back.plan");
    let b = back.to_str().expect("path");
    ok(&["download", "--connect", &connect, "-o", b]);
    let mut expected = stored_mission(&raw(&plan_file));
    expected.firmware = Firmware::ArduPilot;
    let got = raw(&back);
    let diffs = compare(&expected, &got);
    assert!(
        diffs.is_empty(),
        "{name}: downloaded mission differs: {diffs:?}"
    );
    same_geo(&sent, &json(&back));

    ok(&["clear", "--connect", &connect]);
    ok(&["download", "--connect", &connect, "-o", b]);
    let empty = json(&back);
    assert_eq!(
        raw(&back).items.len(),
        0,
        "{name}: mission left after clear"
    );
    assert_eq!(
        empty["geoFence"]["polygons"].as_array().map_or(0, Vec::len),
        0
    );
    assert_eq!(
        empty["geoFence"]["circles"].as_array().map_or(0, Vec::len),
        0
    );
    assert_eq!(
        empty["rallyPoints"]["points"]
            .as_array()
            .map_or(0, Vec::len),
        0
    );
    eprintln!(
        "{name}: SITL lists round trip in {:.1} s",
        t0.elapsed().as_secs_f64()
    );
}

/// Upload `plan` with --verify to `connect` and download it back: the
/// downloaded .plan.
fn upload_and_download(plan: &Path, connect: &str, out: &Path) -> Value {
    ok(&[
        "upload",
        plan.to_str().expect("path"),
        "--connect",
        connect,
        "--verify",
    ]);
    ok(&[
        "download",
        "--connect",
        connect,
        "-o",
        out.to_str().expect("path"),
    ]);
    json(out)
}

#[test]
fn mock_ardupilot_stores_what_arducopter_stores() {
    let dir = tempfile::tempdir().expect("temp dir");
    // paper-nofly has every kind of item dhole sends but DO_CHANGE_SPEED,
    // jacksboro has those.
    for name in ["paper-nofly", "jacksboro"] {
        let d = dir.path().join(name);
        let plan_file = plan(name, &d);
        let Some(sitl) = sitl_common::Sitl::start(home_of(&json(&plan_file))) else {
            return;
        };
        let real = upload_and_download(&plan_file, &sitl.connect(), &d.join("sitl.plan"));
        drop(sitl);
        let mock = link_common::mock(&["--listen", "tcpin:127.0.0.1:0", "--firmware", "ardupilot"]);
        let imitation = upload_and_download(&plan_file, &mock.connect, &d.join("mock.plan"));
        for key in [&["mission", "items"][..], &["geoFence"], &["rallyPoints"]] {
            let get = |v: &Value| {
                let mut v = key.iter().fold(v.clone(), |v, k| v[*k].clone());
                // A .plan's AMSL altitudes add the vehicle's home, which the
                // vehicle sets itself; the stored items are compared.
                for it in v.as_array_mut().into_iter().flatten() {
                    if let Some(o) = it.as_object_mut() {
                        o.remove("AMSLAltAboveTerrain");
                    }
                }
                v
            };
            assert_eq!(
                get(&imitation),
                get(&real),
                "{name}: the mock's {key:?} differ from ArduCopter's"
            );
        }
    }
}

#[test]
fn paper_lists_round_trip_on_arducopter() {
    lists_round_trip("paper");
}

#[test]
fn paper_nofly_lists_round_trip_on_arducopter() {
    lists_round_trip("paper-nofly");
}

#[test]
fn jacksboro_lists_round_trip_on_arducopter() {
    lists_round_trip("jacksboro");
}
