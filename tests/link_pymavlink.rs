//! Interoperability with an independent MAVLink stack: `dhole upload
//! --verify`, `download` and `clear` against sitl/pymavlink_vehicle.py, a
//! vehicle written with pymavlink (its own codec, CRCs and framing), in
//! MAVLink 2 and in MAVLink 1. What the vehicle holds is read from its own
//! store file, not from dhole's download. Skips, loudly, where python3 or
//! pymavlink is missing (`pip install pymavlink`).

use crate::common::link as link_common;

use dhole::link::items::deg_to_e7;
use dhole::mission::raw::{Firmware, RawHome, RawItem, RawMission};
use dhole::mission::{read_raw_mission, write_raw_mission};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

struct Vehicle(Child);
impl Drop for Vehicle {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn pymavlink_available() -> bool {
    Command::new("python3")
        .args(["-c", "import pymavlink"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

fn dhole(args: &[&str]) -> Output {
    crate::common::output_within(crate::common::dhole().args(args), Duration::from_secs(30))
}

fn held(path: &std::path::Path) -> Vec<(u16, u8, i32, i32, f32)> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .map(|l| {
            let v: Vec<f64> = serde_json::from_str(l).expect("store line");
            (
                v[0] as u16,
                v[1] as u8,
                v[2] as i32,
                v[3] as i32,
                v[4] as f32,
            )
        })
        .collect()
}

#[test]
fn upload_verify_download_clear_against_pymavlink_in_mavlink_2_and_1() {
    if !pymavlink_available() {
        link_common::tool_missing("upload_verify_download_clear_against_pymavlink_in_mavlink_2_and_1: python3 with pymavlink not found (pip install pymavlink)");
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/sitl/pymavlink_vehicle.py");
    let dir = tempfile::tempdir().unwrap();
    let mut items = vec![RawItem {
        command: 22,
        frame: 3,
        params: [0.0, 0.0, 0.0, f32::NAN],
        lat: 47.397_742_1,
        lon: 8.545_594_3,
        alt: 25.0,
        autocontinue: true,
    }];
    for i in 0..6 {
        items.push(RawItem {
            command: 16,
            frame: if i % 2 == 0 { 3 } else { 0 },
            params: [0.0, 2.0, 0.0, f32::NAN],
            lat: -33.856_784_4 + 1.1e-4 * f64::from(i),
            lon: 151.215_296_7 - 2.3e-4 * f64::from(i),
            alt: 40.0 + i as f32,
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
    let sent = RawMission {
        firmware: Firmware::Generic,
        home: Some(RawHome {
            lat: 47.39,
            lon: 8.54,
            alt_amsl: 400.0,
        }),
        items,
    };
    let file = dir.path().join("m.plan");
    write_raw_mission(&file, &sent).unwrap();
    for mode in [None, Some("--mavlink1")] {
        let store = dir.path().join("held.jsonl");
        let _ = std::fs::remove_file(&store);
        let mut cmd = Command::new("python3");
        cmd.arg(script)
            .args(["--port", "0", "--store", store.to_str().unwrap()]);
        cmd.args(mode);
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("python3");
        let stdout = child.stdout.take().unwrap();
        let vehicle = Vehicle(child);
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = BufReader::new(stdout).read_line(&mut line);
            let _ = tx.send(line);
        });
        let line = rx
            .recv_timeout(Duration::from_secs(20))
            .expect("pymavlink vehicle started");
        let addr = line.trim().replacen("listening on udpin:", "udpout:", 1);
        let link = [
            "--connect",
            addr.as_str(),
            "--timeout-ms",
            "300",
            "--wait-ms",
            "5000",
        ];
        let out = dhole(
            &[
                &["upload", file.to_str().unwrap(), "--verify"][..],
                &link[..],
            ]
            .concat(),
        );
        let text = format!(
            "{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(out.status.code(), Some(0), "{mode:?}: {text}");
        assert!(text.contains("verified"), "{text}");
        // The vehicle's own record, decoded by pymavlink.
        let got = held(&store);
        assert_eq!(
            got.len(),
            sent.items.len(),
            "{mode:?}: generic vehicle: no home item"
        );
        for (g, s) in got.iter().zip(&sent.items) {
            assert_eq!(
                (g.0, g.1, g.2, g.3, g.4),
                (
                    s.command,
                    s.frame,
                    deg_to_e7(s.lat),
                    deg_to_e7(s.lon),
                    s.alt
                ),
                "{mode:?}"
            );
        }
        let back = dir.path().join("back.waypoints");
        let out = dhole(&[&["download", "-o", back.to_str().unwrap()][..], &link[..]].concat());
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let back = read_raw_mission(&back).unwrap();
        assert_eq!(back.items.len(), sent.items.len());
        let out = dhole(&[&["clear"][..], &link[..]].concat());
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(held(&store).is_empty());
        drop(vehicle);
    }
}
