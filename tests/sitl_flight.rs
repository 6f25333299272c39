//! Missions flown by the real autopilot: ArduCopter SITL takes the plan
//! from `dhole upload`, flies it in AUTO, and `dhole track`
//! judges the telemetry a ground station recorded (the vehicle's own
//! GLOBAL_POSITION_INT) against the plan's ground, obstacles, no-fly
//! zones and legs, independently of the plan's own verdicts.
//!
//! The flights here are the short ones (paper.toml, paper-nofly.toml);
//! sitl/fly-all.sh flies jacksboro.toml as well (half an hour of
//! simulated time). Skipped without a SITL binary unless
//! `DHOLE_REQUIRE_SITL` is set (see tests/sitl_common).

use crate::common::sitl as sitl_common;
use crate::common::{run_in, text};

use dhole::link::MavMessage;
use mavlink::dialects::ardupilotmega as ap;
use mavlink::{MavConnection, MavHeader, MavlinkVersion};
use sitl_common::{Home, Options, Sitl};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

/// Simulated seconds per wall second asked of SITL. On two shared cores
/// it sustains about a quarter of this (see docs/sitl-flights.md); a
/// higher figure buys no more.
const SPEEDUP: u32 = 20;
/// Wall-clock bound on one flight, arming to disarming: a hang guard, not
/// a speed target (on a loaded machine SITL runs far below its speed-up).
const FLIGHT_WALL: Duration = Duration::from_secs(480);

fn plan(dir: &Path, mission: &str) -> PathBuf {
    let m = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("missions")
        .join(mission);
    let o = run_in(
        &[
            "plan",
            m.to_str().unwrap(),
            "--quiet",
            "--no-render",
            "--out",
            "out",
        ],
        dir,
    );
    assert!(o.status.success(), "{}", text(&o));
    dir.join("out/plan.json")
}

/// What the recorder thread shares.
#[derive(Default)]
struct Recorded {
    tlog: Vec<u8>,
    armed: Option<bool>,
    texts: Vec<String>,
}

/// A ground station on SERIAL2 that writes every message the vehicle
/// sends as a .tlog record (UNIX microseconds, then the frame).
struct Recorder {
    conn: Arc<mavlink::Connection<MavMessage>>,
    state: Arc<Mutex<Recorded>>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

const GCS: MavHeader = MavHeader {
    system_id: 253,
    component_id: 190,
    sequence: 0,
};

impl Recorder {
    fn open(addr: &str) -> Recorder {
        let conn = Arc::new(mavlink::connect::<MavMessage>(addr).expect("connect SERIAL2"));
        let state = Arc::new(Mutex::new(Recorded::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (conn, state, stop) = (conn.clone(), state.clone(), stop.clone());
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let (header, msg) = match conn.recv() {
                        Ok(m) => m,
                        Err(mavlink::error::MessageReadError::Io(_)) => break,
                        Err(_) => continue,
                    };
                    let now = SystemTime::now()
                        .duration_since(UNIX_EPOCH)
                        .map_or(0, |d| d.as_micros() as u64);
                    let mut s = state.lock().expect("recorder state");
                    s.tlog.extend_from_slice(&now.to_be_bytes());
                    let _ =
                        mavlink::write_versioned_msg(&mut s.tlog, MavlinkVersion::V2, header, &msg);
                    match &msg {
                        MavMessage::HEARTBEAT(h) if header.system_id == 1 => {
                            s.armed = Some(
                                h.base_mode
                                    .contains(ap::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                            )
                        }
                        MavMessage::STATUSTEXT(t) => s.texts.push(
                            String::from_utf8_lossy(&t.text.to_vec())
                                .trim_end_matches('\0')
                                .to_string(),
                        ),
                        _ => {}
                    }
                }
            })
        };
        let r = Recorder {
            conn,
            state,
            stop,
            thread: Some(thread),
        };
        // Positions at 5 Hz of simulated time, and the landed state.
        r.command(ap::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, [33.0, 200_000.0]);
        r.command(
            ap::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL,
            [245.0, 1_000_000.0],
        );
        r
    }

    fn command(&self, command: ap::MavCmd, p: [f32; 2]) {
        let msg = MavMessage::COMMAND_LONG(ap::COMMAND_LONG_DATA {
            target_system: 1,
            target_component: 1,
            command,
            confirmation: 0,
            param1: p[0],
            param2: p[1],
            param3: 0.0,
            param4: 0.0,
            param5: 0.0,
            param6: 0.0,
            param7: 0.0,
        });
        self.conn.send(&GCS, &msg).expect("send to SITL");
    }

    fn armed(&self) -> Option<bool> {
        self.state.lock().expect("recorder state").armed
    }

    fn finish(mut self) -> (Vec<u8>, Vec<String>) {
        self.stop.store(true, Ordering::Relaxed);
        // The vehicle sends a HEARTBEAT every second: recv returns.
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        let mut s = self.state.lock().expect("recorder state");
        (std::mem::take(&mut s.tlog), std::mem::take(&mut s.texts))
    }
}

/// Upload `mission`'s plan to SITL, fly it in AUTO, and
/// judge the recorded track. Returns `dhole track`'s output.
fn fly(mission: &str) -> Option<String> {
    let dir = tempfile::tempdir().unwrap();
    let plan_path = plan(dir.path(), mission);
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&plan_path).unwrap()).unwrap();
    let home = Home {
        lat: plan["home"]["lat"].as_f64().unwrap(),
        lon: plan["home"]["lon"].as_f64().unwrap(),
        alt_amsl: plan["home"]["alt_amsl"].as_f64().unwrap(),
        heading_deg: 0.0,
    };
    let options = Options {
        speedup: SPEEDUP,
        // Arm and take off in AUTO without a throttle stick.
        params: vec![("AUTO_OPTIONS".into(), 3.0)],
    };
    let sitl = Sitl::start_with(home, &options)?;
    let rec = Recorder::open(&sitl.serial2());

    let up = run_in(
        &[
            "upload",
            plan_path.to_str().unwrap(),
            "--connect",
            &sitl.connect(),
            "--wait-ms",
            "20000",
        ],
        dir.path(),
    );
    assert_eq!(up.status.code(), Some(0), "{}", text(&up));

    // AUTO (custom mode 3), then arm; pre-arm checks may need a moment.
    let start = Instant::now();
    while rec.armed() != Some(true) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "SITL did not arm in AUTO within 60 s:\n{}",
            sitl.log()
        );
        rec.command(ap::MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 3.0]);
        rec.command(ap::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0]);
        std::thread::sleep(Duration::from_millis(1000));
    }
    let armed_at = Instant::now();
    while rec.armed() != Some(false) {
        assert!(
            armed_at.elapsed() < FLIGHT_WALL,
            "{mission}: still flying after {FLIGHT_WALL:?} of wall clock"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    // A second more on the ground, then stop recording.
    std::thread::sleep(Duration::from_millis(1000));
    let (tlog, texts) = rec.finish();
    eprintln!(
        "{mission}: flown in {:.1} s of wall clock; vehicle said: {}",
        armed_at.elapsed().as_secs_f64(),
        texts.join(" | ")
    );
    let tlog_path = dir.path().join("flight.tlog");
    std::fs::write(&tlog_path, &tlog).unwrap();
    let o = run_in(
        &[
            "track",
            tlog_path.to_str().unwrap(),
            "--plan",
            plan_path.to_str().unwrap(),
            "--flat-ground-sim",
            "-o",
            "track.png",
        ],
        dir.path(),
    );
    let out = text(&o);
    eprintln!("{out}");
    assert!(matches!(o.status.code(), Some(0 | 1)), "{out}");
    assert!(dir.path().join("track.png").is_file(), "{out}");
    Some(out)
}

fn assert_safe(out: &str) {
    for name in [
        "take-off",
        "clearance",
        "surface",
        "zones",
        "legs",
        "landing",
    ] {
        let line = out
            .lines()
            .find(|l| l.get(5..).is_some_and(|r| r.starts_with(name)))
            .unwrap_or_else(|| panic!("no `{name}` line:\n{out}"));
        assert!(line.starts_with("ok"), "{name}:\n{out}");
    }
}

/// One after the other: two vehicles at once on two shared cores each
/// run at half the speed, and the suite's wall time is what counts.
#[test]
fn paper_missions_flown_in_auto_keep_h_safe_stay_out_of_zones_and_land_at_the_goal() {
    let Some(out) = fly("paper.toml") else { return };
    assert_safe(&out);
    let out = fly("paper-nofly.toml").expect("SITL ran once already");
    assert_safe(&out);
    assert!(out.contains("no fence or no-fly zone broken"), "{out}");
}
