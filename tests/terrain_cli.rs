//! Terrain for the vehicle, end to end: a 5 km terrain-frame mission is
//! planned, uploaded to `dhole mock-autopilot --request-terrain 100` with
//! `dhole upload --serve-terrain`, and the mock, asking for the blocks
//! around every waypoint as ArduPilot does, has every one within 10 s.
//! In-process, the heights it received match the plan's terrain at the
//! grid points to a metre, and the mock sends no terrain request before a
//! ground station asks for the EXTRA3 stream, as ArduPilot sends none.

use dhole::apterrain::{HeightSource, MapHeights};
use dhole::link::address::Address;
use dhole::link::gcs::driver::{GcsConfig, Session};
use dhole::link::gcs::terrain::{extra3_request, TerrainServer};
use dhole::link::gcs::terrain_driver::{serve_terrain, ServeUntil};
use dhole::link::vehicle::mock::{MockConfig, MockVehicle, Personality};
use dhole::link::vehicle::mock_runner::{serve, MockServer, ServeOptions};
use dhole::mission::raw::RawMission;
use dhole::mission::read_raw_mission;
use dhole::plan::pipeline::anchor_for;
use dhole::plan::PlanRecord;
use mavlink::dialects::ardupilotmega::MavMessage;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

/// A 5 km terrain-frame mission over scaled-up paper terrain, with a small
/// planning budget (the terrain, not the path, is under test).
const MISSION: &str = r#"
name = "valley-5km"
start = [200.0, 200.0, 40.0]
goal = [3700.0, 3800.0, 80.0]
[map]
size_x = 4000.0
size_y = 4000.0
z_max = 800.0
grid_step = 20.0
[terrain]
peak_height = [150.0, 300.0]
peak_radius = [300.0, 500.0]
hill_height = [50.0, 125.0]
hill_sigma = [200.0, 400.0]
peak_spacing = 900.0
clear_radius = 700.0
max_height = 300.0
clear_height = 10.0
[home]
lat = -35.363262
lon = 149.165237
alt_amsl = 584.0
[planner]
population = 10
iterations = 10
h_safe = 30.0
d_min = 200.0
obstacle_band = 30.0
[vehicle]
cruise_speed = 10.0
max_alt_above_home = 700.0
alt_ref = "terrain"
"#;

fn plan(dir: &Path) {
    plan_with(dir, "", "out");
}

/// MISSION with `vehicle` appended to its `[vehicle]` table, planned into `out`.
fn plan_with(dir: &Path, vehicle: &str, out: &str) {
    std::fs::write(dir.join("m.toml"), format!("{MISSION}{vehicle}\n")).unwrap();
    let out = crate::common::dhole()
        .args(["plan", "m.toml", "--quiet", "--no-render", "--out", out])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

use crate::common::run_limited;

/// A mock in terrain mode: (child, its stdout lines, the GCS address).
fn terrain_mock() -> (
    std::process::Child,
    std::sync::mpsc::Receiver<String>,
    String,
) {
    let mut mock = crate::common::dhole()
        .args([
            "mock-autopilot",
            "--listen",
            "udpin:127.0.0.1:0",
            "--request-terrain",
            "100",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let stdout = mock.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<String>();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let first = rx
        .recv_timeout(Duration::from_secs(10))
        .expect("mock address");
    let connect = first
        .trim()
        .strip_prefix("listening on ")
        .unwrap()
        .replacen("udpin:", "udpout:", 1);
    (mock, rx, connect)
}

#[test]
fn upload_serves_the_terrain_the_mock_asks_for_within_10_s() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan(d);
    let (mut mock, rx, connect) = terrain_mock();
    let out = run_limited(
        &[
            "upload",
            "out/mission.plan",
            "--connect",
            &connect,
            "--wait-ms",
            "3000",
            "--serve-terrain",
            "--terrain-idle",
            "3",
        ],
        d,
        Duration::from_secs(60),
    );
    let shown = String::from_utf8_lossy(&out.stdout).to_string();
    let complete = rx.recv_timeout(Duration::from_secs(5));
    let _ = mock.kill();
    let _ = mock.wait();
    assert!(
        out.status.success(),
        "{shown}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(shown.contains("terrain request: block at ("), "{shown}");
    assert!(shown.contains("terrain served: "), "{shown}");
    let complete = complete.expect("the mock reported its terrain complete");
    // "terrain complete: B blocks, S sub-grids, R requests, in T s"
    let secs: f64 = complete
        .rsplit("in ")
        .next()
        .and_then(|t| t.trim_end_matches(" s").parse().ok())
        .unwrap_or_else(|| panic!("unexpected line {complete:?}"));
    println!("{complete}");
    assert!(secs < 10.0, "{complete}");
    let blocks: usize = complete
        .strip_prefix("terrain complete: ")
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap();
    assert!(blocks >= 9, "{complete}");
}

#[test]
fn terrain_server_serves_a_vehicle_that_holds_the_mission() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan(d);
    let (mut mock, rx, connect) = terrain_mock();
    let up = run_limited(
        &[
            "upload",
            "out/mission.plan",
            "--connect",
            &connect,
            "--wait-ms",
            "3000",
        ],
        d,
        Duration::from_secs(30),
    );
    assert!(
        up.status.success(),
        "{}",
        String::from_utf8_lossy(&up.stderr)
    );
    let out = run_limited(
        &[
            "terrain-server",
            "--plan",
            "out/plan.json",
            "--connect",
            &connect,
            "--wait-ms",
            "3000",
            "--idle-exit",
            "3",
        ],
        d,
        Duration::from_secs(60),
    );
    let complete = rx.recv_timeout(Duration::from_secs(5));
    let _ = mock.kill();
    let _ = mock.wait();
    let shown = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{shown}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(shown.contains("terrain served: "), "{shown}");
    let complete = complete.expect("the mock reported its terrain complete");
    assert!(complete.starts_with("terrain complete: "), "{complete}");
    // Bad input: no terrain to serve.
    let bad = run_limited(
        &[
            "terrain-server",
            "--plan",
            "missing.json",
            "--connect",
            &connect,
        ],
        d,
        Duration::from_secs(10),
    );
    assert_eq!(bad.status.code(), Some(2));
}

/// A mock ArduPilot in terrain mode (100 m grid) on a loopback port, and a
/// session to it that has uploaded `mission`.
async fn terrain_mock_holding(mission: &RawMission) -> (MockServer, Session) {
    let server = serve(
        &"udpin:127.0.0.1:0".parse::<Address>().unwrap(),
        MockVehicle::new(MockConfig::new(Personality::ArduPilot)),
        ServeOptions {
            terrain: Some(100),
            ..Default::default()
        },
    )
    .await
    .unwrap();
    let addr = server
        .address()
        .to_string()
        .replacen("udpin:", "udpout:", 1);
    let mut session = Session::open(&GcsConfig::new(addr.parse().unwrap()))
        .await
        .unwrap();
    session.upload(mission, &mut |_| {}).await.unwrap();
    (server, session)
}

#[test]
fn heights_received_match_the_plan_terrain_to_a_metre() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan(d);
    let record: PlanRecord =
        serde_json::from_slice(&std::fs::read(d.join("out/plan.json")).unwrap()).unwrap();
    let mission = read_raw_mission(&d.join("out/mission.plan")).unwrap();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        tokio::time::timeout(Duration::from_secs(60), async {
            let (server, mut session) = terrain_mock_holding(&mission).await;
            let terrain = record.ground().unwrap();
            let anchor = anchor_for(record.start, &terrain, record.home.unwrap()).unwrap();
            let heights = MapHeights {
                surface: terrain,
                anchor,
            };
            let mut ts = TerrainServer::new(heights, 500.0);
            let stats = serve_terrain(
                &mut session,
                &mut ts,
                ServeUntil {
                    idle: Some(Duration::from_secs(3)),
                },
                &mut |_| {},
            )
            .await
            .unwrap();
            let p = server.terrain_progress().expect("terrain mode");
            assert_eq!(p.complete, p.blocks, "{p:?} {stats:?}");
            let terrain = record.ground().unwrap();
            let check = MapHeights {
                surface: terrain,
                anchor,
            };
            let got = server.terrain_received();
            assert_eq!(got.len(), p.blocks * 28 * 32);
            let worst = got
                .iter()
                .map(|(b, (x, y), h)| {
                    let (lat, lon) = b.point(*x, *y);
                    (f64::from(*h) - check.height_amsl(lat, lon).unwrap()).abs()
                })
                .fold(0.0, f64::max);
            assert!(worst <= 1.0, "heights off by {worst} m");
        })
        .await
        .expect("time limit");
    });
}

#[test]
fn the_mock_asks_for_terrain_only_once_extra3_is_requested_as_ardupilot_does() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan(d);
    let mission = read_raw_mission(&d.join("out/mission.plan")).unwrap();
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap();
    rt.block_on(async {
        tokio::time::timeout(Duration::from_secs(60), async {
            let (_server, mut session) = terrain_mock_holding(&mission).await;
            // A terrain-frame mission is stored, but nobody asked for EXTRA3.
            let quiet = async {
                loop {
                    if let (_, MavMessage::TERRAIN_REQUEST(_)) = session.recv().await.unwrap() {
                        return;
                    }
                }
            };
            assert!(
                tokio::time::timeout(Duration::from_millis(1500), quiet)
                    .await
                    .is_err(),
                "TERRAIN_REQUEST sent before EXTRA3 was requested"
            );
            let e = session.endpoints();
            session
                .send(&extra3_request(e.target_system, e.target_component))
                .await
                .unwrap();
            loop {
                if let (_, MavMessage::TERRAIN_REQUEST(_)) = session.recv().await.unwrap() {
                    break;
                }
            }
        })
        .await
        .expect("no TERRAIN_REQUEST within 60 s of asking for EXTRA3");
    });
}

/// The `.DAT` files of a folder, by name.
fn dat_files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

#[test]
fn the_mission_files_terrain_placement_places_exports_and_served_blocks_and_the_option_overrides_it(
) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    plan_with(d, "", "default");
    plan_with(d, "terrain_placement = \"pre-4.1\"", "out");
    let export = |plan: &str, out: &str, extra: &[&str]| {
        let mut args = vec!["export", plan, "--format", "ardupilot-terrain", "-o", out];
        args.extend_from_slice(extra);
        let o = run_limited(&args, d, Duration::from_secs(30));
        let shown = String::from_utf8_lossy(&o.stdout).to_string();
        assert!(o.status.success(), "{shown}");
        shown
    };
    // Export: the file's placement, unless the option says otherwise.
    let shown = export("out/plan.json", "from-file", &[]);
    assert!(shown.contains("placed as ArduPilot pre-4.1"), "{shown}");
    let shown = export(
        "out/plan.json",
        "overridden",
        &["--terrain-placement", "4.1"],
    );
    assert!(shown.contains("placed as ArduPilot 4.1,"), "{shown}");
    export(
        "default/plan.json",
        "by-option",
        &["--terrain-placement", "pre-4.1"],
    );
    let shown = export("default/plan.json", "by-default", &[]);
    assert!(shown.contains("placed as ArduPilot 4.1,"), "{shown}");
    let from_file = dat_files(&d.join("from-file"));
    assert_eq!(from_file, dat_files(&d.join("by-option")));
    assert_eq!(
        dat_files(&d.join("overridden")),
        dat_files(&d.join("by-default"))
    );
    assert_ne!(from_file, dat_files(&d.join("by-default")));

    // Served: the mock asks for blocks where ArduPilot 4.1 places them, so
    // a plan saying pre-4.1 refuses them, and the option serves them.
    let (mut mock, rx, connect) = terrain_mock();
    let up = run_limited(
        &[
            "upload",
            "out/plan.json",
            "--connect",
            &connect,
            "--wait-ms",
            "3000",
            "--serve-terrain",
            "--terrain-idle",
            "3",
        ],
        d,
        Duration::from_secs(60),
    );
    let shown = String::from_utf8_lossy(&up.stdout).to_string();
    assert!(up.status.success(), "{shown}");
    assert!(
        shown.contains("grid placed as ArduPilot pre-4.1"),
        "{shown}"
    );
    assert!(
        shown.contains("terrain refused: ") && shown.contains("pass --terrain-placement 4.1"),
        "{shown}"
    );
    let out = run_limited(
        &[
            "terrain-server",
            "--plan",
            "out/plan.json",
            "--connect",
            &connect,
            "--wait-ms",
            "3000",
            "--idle-exit",
            "3",
            "--terrain-placement",
            "4.1",
        ],
        d,
        Duration::from_secs(60),
    );
    let mut complete = None;
    while let Ok(line) = rx.recv_timeout(Duration::from_secs(5)) {
        if line.starts_with("terrain complete: ") {
            complete = Some(line);
            break;
        }
    }
    let _ = mock.kill();
    let _ = mock.wait();
    let shown = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{shown}");
    assert!(shown.contains("grid placed as ArduPilot 4.1 "), "{shown}");
    assert!(!shown.contains("terrain refused: "), "{shown}");
    assert!(
        complete.is_some(),
        "the mock never had its terrain complete"
    );
}

#[test]
fn a_mock_asking_terrain_at_another_grid_than_its_terrain_spacing_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_limited(
        &[
            "mock-autopilot",
            "--listen",
            "udpin:127.0.0.1:0",
            "--request-terrain",
            "100",
            "--param",
            "TERRAIN_SPACING=30",
        ],
        dir.path(),
        Duration::from_secs(20),
    );
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--request-terrain 100") && err.contains("TERRAIN_SPACING=30"),
        "{err}"
    );
}
