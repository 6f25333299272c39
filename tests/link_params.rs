//! `dhole upload` reads the vehicle's parameters before it sends anything
//! and refuses (exit 1) a mission the vehicle cannot fly as planned: items
//! above terrain on a vehicle with TERRAIN_ENABLE 0, a point above its
//! enabled altitude fence. `--force` sends it and says so. The mock
//! answers PARAM_REQUEST_READ with ArduCopter's defaults, and `--param`
//! overrides them.

use crate::common::link as link_common;

use dhole::mission::raw::{Firmware, RawHome, RawItem, RawMission};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Duration;

fn run(args: &[&str]) -> Output {
    crate::common::output_within(crate::common::dhole().args(args), Duration::from_secs(60))
}

/// Takeoff to 30 m, two waypoints at `alt` in `frame`, land.
fn mission(dir: &Path, frame: u8, alt: f32) -> PathBuf {
    let home = RawHome {
        lat: 47.0,
        lon: 8.0,
        alt_amsl: 400.0,
    };
    let item = |command: u16, north: f64, alt: f32, frame: u8| RawItem {
        command,
        frame,
        params: [0.0; 4],
        lat: home.lat + north / 111_195.0,
        lon: home.lon,
        alt,
        autocontinue: true,
    };
    let m = RawMission {
        firmware: Firmware::ArduPilot,
        home: Some(home),
        items: vec![
            item(22, 0.0, 30.0, 3),
            item(16, 100.0, alt, frame),
            item(16, 200.0, alt, frame),
            item(21, 200.0, 0.0, 3),
        ],
    };
    let path = dir.join("m.waypoints");
    dhole::mission::write_raw_mission(&path, &m).expect("write mission");
    path
}

/// Upload `file` to a mock started with `mock_args`; the mock's --store
/// file tells whether anything arrived.
fn upload(file: &Path, mock_args: &[&str], extra: &[&str]) -> (Output, bool) {
    let dir = file.parent().expect("dir");
    let store = dir.join("held.waypoints");
    let _ = std::fs::remove_file(&store);
    let mut args = vec![
        "--listen",
        "tcpin:127.0.0.1:0",
        "--store",
        store.to_str().expect("path"),
    ];
    args.extend_from_slice(mock_args);
    let mock = link_common::mock(&args);
    let mut up = vec![
        "upload",
        file.to_str().expect("path"),
        "--connect",
        &mock.connect,
        "--verify",
    ];
    up.extend_from_slice(extra);
    let out = run(&up);
    drop(mock);
    (out, store.exists())
}

#[test]
fn a_terrain_mission_is_refused_by_a_vehicle_without_terrain() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = mission(dir.path(), 10, 40.0);
    // Defaults (TERRAIN_ENABLE 1): sent and verified.
    let (out, sent) = upload(&file, &[], &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(sent, "{stderr}");
    assert!(
        stderr.contains("vehicle parameters (read from the vehicle): 10.0 m/s horizontal, 2.5 m/s up, 1.5 m/s down"),
        "{stderr}"
    );
    // TERRAIN_ENABLE 0: refused before anything is sent.
    let (out, sent) = upload(&file, &["--param", "TERRAIN_ENABLE=0"], &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!sent, "nothing may reach the vehicle: {stderr}");
    assert!(
        stderr.contains("TERRAIN_ENABLE 0") && stderr.contains("nothing was sent"),
        "{stderr}"
    );
    // --force sends it and says so.
    let (out, sent) = upload(&file, &["--param", "TERRAIN_ENABLE=0"], &["--force"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(sent && stderr.contains("warning: --force"), "{stderr}");
}

#[test]
fn a_mission_above_the_vehicles_enabled_ceiling_is_refused() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = mission(dir.path(), 3, 90.0);
    let fence = ["--param", "FENCE_ENABLE=1", "--param", "FENCE_ALT_MAX=60"];
    let (out, sent) = upload(&file, &fence, &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!sent, "{stderr}");
    assert!(
        stderr.contains("item 2: 90.0 m above home") && stderr.contains("FENCE_ALT_MAX 60.0 m"),
        "{stderr}"
    );
    // The same ceiling with the fence disabled: a note, and sent.
    let (out, sent) = upload(&file, &["--param", "FENCE_ALT_MAX=60"], &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        sent && stderr.contains("the fence is disabled (FENCE_ENABLE 0)"),
        "{stderr}"
    );
}

#[test]
fn a_rate_the_firmware_would_not_fly_is_refused_by_name() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = mission(dir.path(), 3, 40.0);
    let (out, sent) = upload(&file, &["--param", "WPNAV_SPEED_UP=0"], &[]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!sent, "{stderr}");
    assert!(
        stderr.contains("parameter WPNAV_SPEED_UP = 0 (vehicle)"),
        "{stderr}"
    );
}

#[test]
fn px4_parameters_are_read_by_their_names() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = mission(dir.path(), 3, 40.0);
    let (out, _) = upload(
        &file,
        &["--firmware", "px4", "--param", "MPC_Z_VEL_MAX_UP=1.5"],
        &[],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    // MPC_XY_CRUISE default 5 m/s; the lower of MPC_Z_V_AUTO_UP (3) and
    // MPC_Z_VEL_MAX_UP (1.5).
    assert!(
        stderr
            .contains("vehicle parameters (read from the vehicle): 5.0 m/s horizontal, 1.5 m/s up"),
        "{stderr}"
    );
}
