//! The hostile-input corpus: tests/hostile/make-corpus.py writes FIFOs, a
//! decompression bomb, broken GeoTIFFs and tiles, bad obstacle files,
//! signing states from the future, missions past the firmware's limits,
//! ... and the command line that reads each, into a temporary directory.
//! Every case runs the real binary under a timeout; the run must end with
//! 0 panics, 0 hangs and 0 false successes (an exit code other than the
//! refusal the case expects). The counts and each failing case are
//! printed:
//!
//!     cargo test --test tests hostile_corpus:: -- --nocapture

use crate::common::link as link_common;

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest a case may run. A refusal is immediate; the few cases that
/// plan take a few seconds; anything left running this long is a hang.
const LIMIT: Duration = Duration::from_secs(90);

#[test]
fn the_hostile_corpus_gives_no_panic_no_hang_and_no_false_success() {
    let dir = tempfile::tempdir().unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile/make-corpus.py");
    let made = Command::new("python3")
        .arg(&script)
        .arg(dir.path())
        .output();
    let made = match made {
        Ok(m) => m,
        Err(e) => {
            link_common::tool_missing(&format!("python3 is needed to make the corpus: {e}"));
            return;
        }
    };
    assert!(
        made.status.success(),
        "{}",
        String::from_utf8_lossy(&made.stderr)
    );
    let cases: Vec<Value> =
        serde_json::from_slice(&std::fs::read(dir.path().join("cases.json")).unwrap()).unwrap();
    assert!(cases.len() >= 40, "{} cases", cases.len());
    let (mut panics, mut hangs, mut false_successes, mut wrong) = (0, 0, 0, Vec::new());
    for c in &cases {
        let name = c["name"].as_str().unwrap();
        let args: Vec<&str> = c["args"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a.as_str().unwrap())
            .collect();
        let expect: Vec<i64> = c["expect"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e.as_i64().unwrap())
            .collect();
        let err_path = dir.path().join(".stderr");
        let mut child = crate::common::dhole()
            .args(&args)
            .current_dir(dir.path())
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(&err_path).unwrap())
            .spawn()
            .unwrap();
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break Some(s);
            }
            if t0.elapsed() > LIMIT {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let stderr = std::fs::read_to_string(&err_path).unwrap_or_default();
        let code = status.and_then(|s| s.code());
        let verdict = match (status, code) {
            (None, _) => {
                hangs += 1;
                "HANG"
            }
            _ if stderr.contains("panicked") || code == Some(101) || code.is_none() => {
                panics += 1;
                "PANIC"
            }
            (_, Some(k)) if expect.contains(&i64::from(k)) => "ok",
            (_, Some(0)) => {
                false_successes += 1;
                "FALSE SUCCESS"
            }
            _ => "UNEXPECTED CODE",
        };
        println!(
            "{verdict:>15}  {name}: exit {code:?} in {:.1} s (expected {expect:?})",
            t0.elapsed().as_secs_f64()
        );
        if verdict != "ok" {
            wrong.push(format!(
                "{name} ({verdict}, exit {code:?}): {}",
                stderr.trim()
            ));
        }
    }
    println!(
        "{} cases: {panics} panics, {hangs} hangs, {false_successes} false successes, {} not as expected",
        cases.len(),
        wrong.len()
    );
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}
