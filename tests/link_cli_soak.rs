//! The lossy soak, as a user meets it: the real `dhole upload --verify`
//! with its default options against `dhole mock-autopilot --loss 0.3
//! --duplicate 0.2 --delay-ms 20`, one mock per upload (seed = run), both
//! personalities in turn. What the vehicle really holds is read from the
//! mock's `--store` file after each upload.
//!
//! A run is verified (exit 0 and the vehicle holds the mission), a false
//! success (exit 0 but it does not: must never happen), or a clean failure
//! (exit 1 or 3 with a message). The acceptance: at least 95 % verified,
//! no false success, nothing else.
//!
//! It takes minutes, so it is ignored by default:
//! `cargo test --release --test tests link_cli_soak:: -- --ignored --nocapture`
//! (`SOAK_RUNS=N` for another count, `SOAK_JOBS=N` uploads at once,
//! default 4: the runs wait on the link, not the CPU; `SOAK_BIN=PATH` to
//! test a copy of the binary).

use crate::common::link as link_common;

use dhole::link::gcs::verify::compare;
use dhole::mission::raw::Firmware;
use dhole::mission::{read_raw_mission, write_raw_mission};
use link_common::mission;
use std::io::{BufRead, BufReader};
use std::process::Stdio;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The binary under test: `SOAK_BIN` (a copy, so that rebuilding the tree
/// during a long soak does not change it), or the one cargo built.
fn bin() -> String {
    std::env::var("SOAK_BIN").unwrap_or_else(|_| crate::common::DHOLE.to_string())
}

#[derive(Debug, Default)]
struct Counts {
    verified: u32,
    false_success: u32,
    clean_failure: u32,
    other: u32,
}

fn one(run: u32, dir: &std::path::Path) -> (&'static str, String, Duration) {
    let (fw, name) = if run.is_multiple_of(2) {
        (Firmware::ArduPilot, "ardupilot")
    } else {
        (Firmware::Px4, "px4")
    };
    let sent = mission(fw, 12);
    let file = dir.join(format!("run{run}.plan"));
    write_raw_mission(&file, &sent).unwrap();
    let store = dir.join(format!("store{run}.plan"));
    let seed = run.to_string();
    let mut child = crate::common::dhole_at(&bin())
        .args([
            "mock-autopilot",
            "--listen",
            "udpin:127.0.0.1:0",
            "--firmware",
            name,
        ])
        .args(["--loss", "0.3", "--duplicate", "0.2", "--delay-ms", "20"])
        .args(["--seed", &seed, "--store", store.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn mock");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    let connect = line
        .trim()
        .trim_start_matches("listening on ")
        .replacen("udpin:", "udpout:", 1);
    let t = Instant::now();
    let out = crate::common::dhole_at(&bin())
        .args([
            "upload",
            file.to_str().unwrap(),
            "--connect",
            &connect,
            "--verify",
        ])
        .output()
        .expect("run dhole upload");
    let took = t.elapsed();
    // Let the mock finish writing its store, then stop it.
    std::thread::sleep(Duration::from_millis(200));
    let _ = child.kill();
    let _ = child.wait();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let holds = read_raw_mission(&store).is_ok_and(|m| compare(&sent, &m).is_empty());
    let last = text.lines().last().unwrap_or("").to_string();
    let verdict = match out.status.code() {
        Some(0) if holds && text.contains("verified") => "verified",
        Some(0) => "false_success",
        Some(1 | 3) if text.contains("error:") => "clean_failure",
        _ => "other",
    };
    (verdict, last, took)
}

#[test]
#[ignore = "minutes of real-time uploads over a lossy link; run with --ignored"]
fn two_hundred_lossy_uploads_verify_95_percent_and_never_falsely() {
    let runs: u32 = std::env::var("SOAK_RUNS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200);
    let jobs: u32 = std::env::var("SOAK_JOBS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4);
    let dir = tempfile::tempdir().unwrap();
    let counts = Arc::new(Mutex::new(Counts::default()));
    let times = Arc::new(Mutex::new(Vec::new()));
    let next = Arc::new(AtomicU32::new(0));
    let started = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..jobs {
            let (counts, times, next) = (counts.clone(), times.clone(), next.clone());
            let dir = dir.path().to_path_buf();
            s.spawn(move || loop {
                let run = next.fetch_add(1, Ordering::SeqCst);
                if run >= runs {
                    return;
                }
                let (verdict, last, took) = one(run, &dir);
                let mut c = counts.lock().unwrap();
                match verdict {
                    "verified" => c.verified += 1,
                    "false_success" => c.false_success += 1,
                    "clean_failure" => c.clean_failure += 1,
                    _ => c.other += 1,
                }
                if verdict != "verified" {
                    println!("soak-cli: run {run}: {verdict}: {last}");
                }
                times.lock().unwrap().push(took);
            });
        }
    });
    let c = counts.lock().unwrap();
    let mut t = times.lock().unwrap().clone();
    t.sort();
    let p50 = t.get(t.len() / 2).copied().unwrap_or_default();
    let p95 = t.get(t.len() * 95 / 100).copied().unwrap_or_default();
    println!(
        "soak-cli: {runs} uploads in {:.0?}: {c:?}; {:.1} % verified; upload time p50 {p50:.1?}, p95 {p95:.1?}",
        started.elapsed(),
        100.0 * f64::from(c.verified) / f64::from(runs)
    );
    assert_eq!(c.false_success, 0, "false successes");
    assert_eq!(c.other, 0, "runs that neither verified nor failed cleanly");
    assert!(
        f64::from(c.verified) >= 0.95 * f64::from(runs),
        "only {} of {runs} verified",
        c.verified
    );
}
