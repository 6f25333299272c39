//! `dhole upload` reads the real vehicle's parameters before it sends: an
//! ArduCopter SITL booted with its altitude fence enabled below the
//! mission refuses paper.toml's mission (exit 1) and is left holding
//! nothing; `--force` sends it and says so. Without a SITL binary the test
//! reports itself skipped, and fails under CI (`DHOLE_REQUIRE_SITL`).

use crate::common::sitl as sitl_common;

use std::path::Path;
use std::process::Output;
use std::time::Duration;

fn dhole(args: &[&str]) -> Output {
    crate::common::output_within(crate::common::dhole().args(args), Duration::from_secs(120))
}

#[test]
fn an_enabled_fence_below_the_mission_refuses_the_upload() {
    let dir = tempfile::tempdir().expect("temp dir");
    let mission = Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml");
    let out = dir.path().join("plan");
    let planned = dhole(&[
        "plan",
        mission.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
        "--quiet",
        "--no-render",
    ]);
    assert_eq!(planned.status.code(), Some(0), "{planned:?}");
    let plan_file = out.join("mission.plan");
    let sent: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan_file).expect("read")).expect("json");
    let h = &sent["mission"]["plannedHomePosition"];
    let home = sitl_common::Home {
        lat: h[0].as_f64().expect("lat"),
        lon: h[1].as_f64().expect("lon"),
        alt_amsl: h[2].as_f64().expect("alt"),
        heading_deg: 0.0,
    };
    let options = sitl_common::Options {
        params: vec![
            ("FENCE_ENABLE".into(), 1.0),
            ("FENCE_TYPE".into(), 1.0),
            ("FENCE_ALT_MAX".into(), 15.0),
        ],
        ..Default::default()
    };
    let Some(sitl) = sitl_common::Sitl::start_with(home, &options) else {
        return;
    };
    let connect = sitl.connect();
    let p = plan_file.to_str().expect("path");
    let up = dhole(&["upload", p, "--connect", &connect, "--only", "mission"]);
    let stderr = String::from_utf8_lossy(&up.stderr);
    assert_eq!(up.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("read from the vehicle")
            && stderr.contains("FENCE_ALT_MAX 15.0 m")
            && stderr.contains("nothing was sent"),
        "{stderr}"
    );
    // The vehicle holds only its home.
    let back = dir.path().join("back.waypoints");
    let down = dhole(&[
        "download",
        "--connect",
        &connect,
        "-o",
        back.to_str().expect("path"),
    ]);
    assert_eq!(down.status.code(), Some(0), "{down:?}");
    let held = dhole::mission::read_raw_mission(&back).expect("read back");
    assert!(held.items.is_empty(), "{:?}", held.items);

    let forced = dhole(&[
        "upload",
        p,
        "--connect",
        &connect,
        "--only",
        "mission",
        "--force",
    ]);
    let stderr = String::from_utf8_lossy(&forced.stderr);
    assert_eq!(forced.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("warning: --force"), "{stderr}");
}
