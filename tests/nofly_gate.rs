//! Nothing that crosses a no-fly zone leaves dhole: `dhole plan` writes no
//! mission when its mission fails the check, and `dhole upload` refuses a
//! hand-edited .plan whose leg cuts a zone before any link opens (the mock
//! autopilot receives nothing), unless `--force` is given.

use crate::common::link as link_common;
use crate::common::text;

use serde_json::Value;
use std::path::Path;
use std::process::Output;
use std::time::Duration;

use crate::common::run_limited as run;

/// A mission whose every path crosses the zone `wall`: it spans the map
/// from west to east between start and goal.
const WALLED: &str = r#"
name = "walled"
start = [50.0, 20.0, 10.0]
goal = [50.0, 80.0, 10.0]

[terrain]
peaks_min = 0
peaks_max = 0
hills = 0

[home]
lat = -35.363262
lon = 149.165237
alt_amsl = 584.0

[fence]
margin = 2.0

[[fence.no_fly]]
name = "wall"
polygon = [[-10.0, 45.0], [110.0, 45.0], [110.0, 55.0], [-10.0, 55.0]]
"#;

#[test]
fn plan_writes_no_mission_when_it_fails_its_check() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("walled.toml"), WALLED).unwrap();
    // A mission of an earlier run must not survive to be uploaded.
    std::fs::create_dir(d.join("out")).unwrap();
    std::fs::write(d.join("out/mission.plan"), "{}").unwrap();
    std::fs::write(d.join("out/mission.waypoints"), "QGC WPL 110\n").unwrap();
    let out = run(
        &[
            "plan",
            "walled.toml",
            "--budget",
            "400",
            "--quiet",
            "--no-render",
        ],
        d,
        Duration::from_secs(120),
    );
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(t.contains("wall"), "names the zone: {t}");
    assert!(!d.join("out/mission.plan").exists(), "{t}");
    assert!(!d.join("out/mission.waypoints").exists(), "{t}");
    // A wall across the whole map closes the way before any planning: the
    // earlier run's plan.json goes with its mission, and nothing is left to
    // upload.
    assert!(t.contains("no corridor"), "{t}");
    assert!(!d.join("out/plan.json").exists(), "{t}");
    let up = run(
        &["upload", "out/plan.json", "--connect", "udpout:127.0.0.1:9"],
        d,
        Duration::from_secs(30),
    );
    assert_eq!(up.status.code(), Some(2), "{}", text(&up));
}

/// `dhole plan missions/paper-nofly.toml` into DIR/out; the .plan as JSON.
fn plan_nofly(d: &Path) -> Value {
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
        d,
        Duration::from_secs(120),
    );
    assert!(out.status.success(), "{}", text(&out));
    serde_json::from_slice(&std::fs::read(d.join("out/mission.plan")).unwrap()).unwrap()
}

/// The .plan with its second waypoint moved onto the no-fly circle's centre.
fn through_the_zone(doc: &Value) -> Value {
    let mut bad = doc.clone();
    let c = doc["geoFence"]["circles"][0]["circle"]["center"].clone();
    let items = bad["mission"]["items"].as_array_mut().unwrap();
    let wp = items
        .iter_mut()
        .filter(|i| i["command"] == 16)
        .nth(1)
        .unwrap();
    wp["params"][4] = c[0].clone();
    wp["params"][5] = c[1].clone();
    bad
}

fn upload(d: &Path, file: &str, connect: &str, force: bool) -> Output {
    let mut args = vec!["upload", file, "--connect", connect, "--wait-ms", "3000"];
    if force {
        args.push("--force");
    }
    run(&args, d, Duration::from_secs(60))
}

#[test]
fn upload_refuses_a_plan_whose_leg_cuts_a_zone_and_force_sends_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let doc = plan_nofly(d);
    let bad = serde_json::to_vec_pretty(&through_the_zone(&doc)).unwrap();
    // Beside the plan.json (judged against terrain, obstacles and fence),
    // and alone (judged against its own fence).
    std::fs::write(d.join("out/edited.plan"), &bad).unwrap();
    std::fs::create_dir(d.join("alone")).unwrap();
    std::fs::write(d.join("alone/edited.plan"), &bad).unwrap();
    for (file, against) in [
        ("out/edited.plan", "plan.json"),
        ("alone/edited.plan", "the fence in"),
    ] {
        let held = d.join(format!("held-{}.plan", against.len()));
        let m = link_common::mock(&[
            "--listen",
            "udpin:127.0.0.1:0",
            "--store",
            held.to_str().unwrap(),
        ]);
        let out = upload(d, file, &m.connect, false);
        let t = text(&out);
        assert_eq!(out.status.code(), Some(1), "{file}: {t}");
        assert!(
            t.contains("no-fly zone") && t.contains("nothing was sent") && t.contains(against),
            "{file}: {t}"
        );
        assert!(!held.exists(), "{file}: the vehicle received something");
        let out = upload(d, file, &m.connect, true);
        let t = text(&out);
        assert!(out.status.success(), "{file}: {t}");
        assert!(
            t.contains("--force") && t.contains("no-fly zone"),
            "{file}: {t}"
        );
        let kept: Value = serde_json::from_slice(&std::fs::read(&held).unwrap()).unwrap();
        assert_eq!(
            kept["mission"]["items"].as_array().map(Vec::len),
            doc["mission"]["items"].as_array().map(Vec::len),
            "{file}: the vehicle holds the forced mission"
        );
    }
    // The planned .plan itself passes and is sent.
    let held = d.join("held-ok.plan");
    let m = link_common::mock(&[
        "--listen",
        "udpin:127.0.0.1:0",
        "--store",
        held.to_str().unwrap(),
    ]);
    let out = upload(d, "out/mission.plan", &m.connect, false);
    let t = text(&out);
    assert!(out.status.success(), "{t}");
    assert!(t.contains("pre-flight check passed"), "{t}");
    assert!(held.exists());
}
