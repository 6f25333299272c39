//! What the integration tests that talk to the mock autopilot share: the
//! mission they upload, a running `dhole mock-autopilot`, and how they
//! handle a missing tool.
// Each test binary uses only some of these.
#![allow(dead_code)]

use dhole::mission::raw::{Firmware, RawHome, RawItem, RawMission};
use std::io::{BufRead, BufReader};
use std::process::{Child, Stdio};
use std::time::Duration;

pub fn mission(firmware: Firmware, n: usize) -> RawMission {
    let mut items = vec![RawItem {
        command: 22,
        frame: 3,
        params: [0.0, 0.0, 0.0, f32::NAN],
        lat: 47.397_742_1,
        lon: 8.545_594_3,
        alt: 25.0,
        autocontinue: true,
    }];
    for i in 0..n {
        items.push(RawItem {
            command: 16,
            frame: 3,
            params: [0.0, 2.0, 0.0, f32::NAN],
            lat: 47.397_742_1 + 1.234_567e-4 * i as f64,
            lon: 8.545_594_3 + 9.876_543e-5 * i as f64,
            alt: 25.0 + 0.5 * i as f32,
            autocontinue: true,
        });
    }
    items.push(RawItem {
        command: 20,
        frame: 2,
        params: [0.0; 4],
        lat: 0.0,
        lon: 0.0,
        alt: 0.0,
        autocontinue: true,
    });
    RawMission {
        firmware,
        home: Some(RawHome {
            lat: 47.397_742,
            lon: 8.545_594,
            alt_amsl: 488.0,
        }),
        items,
    }
}

/// A tool a test needs is missing: under CI (`DHOLE_REQUIRE_TOOLS` set,
/// as `.ci/run` sets it after installing the tools) that is a failure;
/// elsewhere the test says it was skipped and why.
pub fn tool_missing(what: &str) {
    if std::env::var_os("DHOLE_REQUIRE_TOOLS").is_some() {
        panic!("{what} (DHOLE_REQUIRE_TOOLS is set, so this test must run)");
    }
    eprintln!("SKIPPED: {what}");
}

/// A running mock autopilot, killed on drop.
pub struct Mock {
    pub child: Child,
    /// The address a GCS uses to reach it (udpout:/tcpout: for udpin:/tcpin:).
    pub connect: String,
}

impl Drop for Mock {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Start `dhole mock-autopilot ARGS` and wait (at most 10 s) for the
/// address it reports listening on.
pub fn mock(args: &[&str]) -> Mock {
    let mut child = super::dhole()
        .arg("mock-autopilot")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("spawn mock");
    let stdout = child.stdout.take().expect("stdout");
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = BufReader::new(stdout).read_line(&mut line);
        let _ = tx.send(line);
    });
    let line = match rx.recv_timeout(Duration::from_secs(10)) {
        Ok(l) => l,
        Err(_) => {
            let _ = child.kill();
            panic!("mock-autopilot did not report its address");
        }
    };
    let bound = line
        .trim()
        .strip_prefix("listening on ")
        .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
        .to_string();
    let connect = bound
        .replacen("udpin:", "udpout:", 1)
        .replacen("tcpin:", "tcpout:", 1);
    Mock { child, connect }
}
