//! A vehicle that refuses uploads with MAV_MISSION_NO_SPACE for a moment
//! after it boots (ArduPilot does) gets the upload once it has room;
//! one that keeps refusing fails the upload (exit 1) after the bounded
//! wait (`link::gcs::driver::NO_SPACE_WINDOW`, 12 s).

use crate::common::link as link_common;

use std::process::Output;
use std::time::{Duration, Instant};

fn run(args: &[&str], limit: Duration) -> Output {
    crate::common::output_within(crate::common::dhole().args(args), limit)
}

fn mission_file(dir: &std::path::Path) -> std::path::PathBuf {
    let path = dir.join("m.waypoints");
    dhole::mission::write_raw_mission(
        &path,
        &link_common::mission(dhole::mission::raw::Firmware::ArduPilot, 3),
    )
    .expect("write mission");
    path
}

#[test]
fn no_space_right_after_boot_is_waited_out() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = mission_file(dir.path());
    let mock = link_common::mock(&[
        "--listen",
        "tcpin:127.0.0.1:0",
        "--firmware",
        "ardupilot",
        "--no-space-ms",
        "2500",
    ]);
    let t = Instant::now();
    let out = run(
        &[
            "upload",
            file.to_str().expect("path"),
            "--connect",
            &mock.connect,
            "--verify",
        ],
        Duration::from_secs(60),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("MAV_MISSION_NO_SPACE"), "{stderr}");
    assert!(
        t.elapsed() >= Duration::from_millis(2000),
        "{:?}",
        t.elapsed()
    );
}

#[test]
fn a_vehicle_that_keeps_refusing_fails_after_the_bounded_wait() {
    let dir = tempfile::tempdir().expect("temp dir");
    let file = mission_file(dir.path());
    let mock = link_common::mock(&[
        "--listen",
        "tcpin:127.0.0.1:0",
        "--firmware",
        "ardupilot",
        "--no-space-ms",
        "600000",
    ]);
    let t = Instant::now();
    let out = run(
        &[
            "upload",
            file.to_str().expect("path"),
            "--connect",
            &mock.connect,
        ],
        Duration::from_secs(60),
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("NO_SPACE"), "{stderr}");
    let took = t.elapsed();
    // 0.5 + 1 + 2 + 4 + 4 s of back-off, then the refusal stands.
    assert!(
        took >= Duration::from_secs(11) && took < Duration::from_secs(30),
        "{took:?}"
    );
}
