//! Absurd command-line numbers are refused at once with exit 2 and a
//! message naming the option and its limit (not an allocation failure, a
//! thousand threads, or minutes of work), each within 2 s.

use std::process::Stdio;
use std::time::{Duration, Instant};

fn mission() -> String {
    format!("{}/missions/paper.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn absurd_option_values_exit_2_naming_the_option_and_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out = out.to_str().unwrap();
    let m = mission();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["compare", &m, "--out", out, "--budget", "100000000000"],
            "--budget 100000000000: must be in 1..=100000000",
        ),
        (
            vec!["compare", &m, "--out", out, "--runs", "1000000000"],
            "--runs 1000000000: must be in 1..=10000",
        ),
        (
            vec![
                "compare",
                &m,
                "--out",
                out,
                "--runs",
                "10000",
                "--terrain-seeds",
                "1-3",
            ],
            "150000 runs in all (15 per run seed); at most 100000",
        ),
        (
            vec!["compare", &m, "--out", out, "--jobs", "100000"],
            "--jobs 100000: at most",
        ),
        (
            vec![
                "compare",
                &m,
                "--out",
                out,
                "--jobs",
                "100000",
                "--force-jobs",
            ],
            "--jobs 100000: at most 256, even with --force-jobs",
        ),
        (
            vec!["benchfn", "--out", out, "--runs", "1000000000"],
            "--runs 1000000000: must be in 1..=10000",
        ),
        (
            vec!["benchfn", "--out", out, "--jobs", "100000"],
            "--jobs 100000: at most",
        ),
        (
            vec![
                "benchfn",
                "--out",
                out,
                "--population",
                "100000",
                "--iterations",
                "100000",
            ],
            "at most 100000000",
        ),
        (
            vec![
                "upload",
                &m,
                "--connect",
                "udpout:127.0.0.1:9",
                "--busy-retries",
                "11",
            ],
            "--busy-retries 11: at most 10",
        ),
        (
            vec![
                "upload",
                &m,
                "--connect",
                "udpout:127.0.0.1:9",
                "--timeout-ms",
                "999999999",
            ],
            "at most 600000 ms",
        ),
        (
            vec![
                "mock-autopilot",
                "--listen",
                "udpin:127.0.0.1:0",
                "--alter-param",
                "7=1",
            ],
            "--alter-param 7=1: N must be 1, 2, 3 or 4",
        ),
    ];
    for (args, want) in cases {
        let t = Instant::now();
        let mut child = crate::common::dhole()
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        while child.try_wait().unwrap().is_none() {
            if t.elapsed() > Duration::from_secs(10) {
                let _ = child.kill();
                panic!("{args:?} was not refused at once");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{args:?} took {:?}",
            t.elapsed()
        );
    }
    assert!(!dir.path().join("out").exists(), "nothing is written");
}
