//! Interoperability with MAVSDK as the vehicle: sitl/mavsdk_vehicle.py
//! runs MAVSDK's MissionRawServer (the vehicle side of the mission
//! protocol) and ParamServer (ArduCopter's flight parameters), with
//! MAVSDK's own MAVLink stack. `dhole upload --verify` sends the default
//! plan of missions/paper.toml to it, and what MAVSDK decoded, written to
//! its store file, equals the mission file item by item: sequence,
//! frame, command, current, autocontinue, the four parameters, position
//! (1e-7 degrees) and altitude. MAVSDK's heartbeat says
//! MAV_AUTOPILOT_GENERIC, so the mission goes without ArduPilot's home
//! item. Skips, loudly, where python3 or mavsdk is missing (`pip install
//! mavsdk`); fails then under DHOLE_REQUIRE_TOOLS.

use crate::common::link as link_common;
use crate::common::text;

use dhole::link::items::deg_to_e7;
use dhole::mission::read_raw_mission;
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

fn mavsdk_available() -> bool {
    Command::new("python3")
        .args(["-c", "import mavsdk.plugins.mission_raw_server"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

fn dhole(args: &[&str], dir: &std::path::Path) -> Output {
    crate::common::run_limited(args, dir, Duration::from_secs(60))
}

/// f32 as MAVLink carries it: NaN equals NaN.
fn same(a: f64, b: f32) -> bool {
    (a.is_nan() && b.is_nan()) || a as f32 == b
}

#[test]
fn mavsdk_mission_raw_server_receives_the_paper_mission_as_dhole_sent_it() {
    if !mavsdk_available() {
        link_common::tool_missing("mavsdk_mission_raw_server_receives_the_paper_mission_as_dhole_sent_it: python3 with mavsdk not found (pip install mavsdk)");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mission = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper.toml");
    let o = dhole(
        &["plan", mission, "--quiet", "--no-render", "--out", "out"],
        d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let sent = read_raw_mission(&d.join("out/mission.plan")).unwrap();

    let store = d.join("received.jsonl");
    let mut child = Command::new("python3")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/sitl/mavsdk_vehicle.py"
        ))
        .args(["--port", "0", "--lifetime-s", "90", "--store"])
        .arg(&store)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("python3");
    let stdout = child.stdout.take().unwrap();
    let _vehicle = Vehicle(child);
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let line = rx
        .recv_timeout(Duration::from_secs(20))
        .expect("MAVSDK vehicle started");
    let addr = line
        .split_whitespace()
        .nth(2)
        .expect("listening on udpin:HOST:PORT")
        .replacen("udpin:", "udpout:", 1);
    let o = dhole(
        &[
            "upload",
            "out/mission.plan",
            "--connect",
            &addr,
            "--wait-ms",
            "10000",
            "--verify",
            "--only",
            "mission",
        ],
        d,
    );
    let shown = text(&o);
    assert_eq!(o.status.code(), Some(0), "{shown}");
    assert!(shown.contains("MAV_AUTOPILOT 0"), "{shown}");
    assert!(
        shown.contains("(read from the vehicle)"),
        "parameters from MAVSDK's ParamServer: {shown}"
    );
    assert!(shown.contains("verified: the vehicle holds"), "{shown}");
    let said = rx
        .recv_timeout(Duration::from_secs(10))
        .expect("MAVSDK reported the mission");
    assert!(said.starts_with("received "), "{said}");

    let stored = std::fs::read_to_string(&store).unwrap();
    let last: serde_json::Value =
        serde_json::from_str(stored.lines().last().expect("one mission stored")).unwrap();
    assert_eq!(last["result"], "SUCCESS", "{last}");
    let got = last["items"].as_array().unwrap();
    assert_eq!(
        got.len(),
        sent.items.len(),
        "no home item for a generic vehicle"
    );
    for (seq, (g, s)) in got.iter().zip(&sent.items).enumerate() {
        let g = g.as_array().unwrap();
        let n = |i: usize| g[i].as_f64().unwrap_or(f64::NAN);
        let what = format!("item {seq}: MAVSDK {g:?}, sent {s:?}");
        assert_eq!(n(0) as usize, seq, "{what}");
        assert_eq!(n(1) as u8, s.frame, "{what}");
        assert_eq!(n(2) as u16, s.command, "{what}");
        assert_eq!(n(3) as u8, u8::from(seq == 0), "{what}");
        assert_eq!(n(4) != 0.0, s.autocontinue, "{what}");
        for k in 0..4 {
            assert!(same(n(5 + k), s.params[k]), "param{}: {what}", k + 1);
        }
        assert_eq!(n(9) as i32, deg_to_e7(s.lat), "{what}");
        assert_eq!(n(10) as i32, deg_to_e7(s.lon), "{what}");
        assert!(same(n(11), s.alt), "{what}");
        assert_eq!(n(12) as u8, 0, "mission list: {what}");
    }
    eprintln!("MAVSDK received all {} items as sent ({line})", got.len());
}
