//! A terrain-frame mission flown by the real autopilot over the DEM:
//! missions/jacksboro.toml planned with `[vehicle] alt_ref = "terrain"`
//! (every waypoint MAV_FRAME_GLOBAL_TERRAIN_ALT, its height above the
//! DEM's ground), sent to ArduCopter SITL with `dhole upload --verify
//! --serve-terrain`, which then answers the vehicle's TERRAIN_REQUEST
//! from the DEM on the same link.
//!
//! SITL's physics ground is flat at home altitude, so what is judged is
//! the vehicle's terrain database and what it commands from it:
//! 1. After serving, the vehicle's TERRAIN_REPORT says nothing is pending
//!    and blocks are loaded, and its terrain height under itself at home
//!    is the firmware's grid over the DEM there (within 1 m; the DEM
//!    itself within 5 m); it arms in AUTO, which ArduPilot refuses while
//!    the terrain a terrain-frame mission needs is missing.
//! 2. Flying the first legs in AUTO, the target the vehicle reports
//!    (POSITION_TARGET_GLOBAL_INT, its waypoint converted to AMSL through
//!    its terrain database) at each waypoint is within 1 m of the
//!    firmware's own arithmetic on the DEM: whole-metre heights on
//!    a 100 m grid, interpolated (written out independently in
//!    tests/sitl_terrain.rs), shifted so that the terrain at home is
//!    home's altitude (AP_Terrain's reference offset), plus the waypoint's
//!    height above terrain; and within 12 m of the DEM's ground there plus
//!    that height (the grid's own error over these ridges). The vehicle's
//!    own altitude AMSL on reaching each waypoint is reported beside it.
//!
//! The whole 24-minute flight is `sitl/fly-terrain.sh` (docs/sitl-flights.md);
//! here the first [`LEGS`] waypoints, a few minutes of simulated time.
//! Skipped without a SITL binary unless `DHOLE_REQUIRE_SITL` is set.

use crate::common::sitl as sitl_common;
use crate::common::text;
use crate::sitl_terrain::reference;

use dhole::link::MavMessage;
use dhole::plan::PlanRecord;
use dhole::terrain::dem::Dem;
use mavlink::dialects::ardupilotmega as ap;
use mavlink::{MavConnection, MavHeader};
use sitl_common::{Home, Options, Sitl};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Simulated seconds per wall second asked of SITL (see tests/sitl_flight.rs).
const SPEEDUP: u32 = 20;
/// The waypoints flown and judged: the take-off and the climb onto the
/// first ridge (about 2 km, 300 m of climb).
const LEGS: u16 = 22;
/// Wall-clock bound on the flown part: a hang guard.
const FLIGHT_WALL: Duration = Duration::from_secs(300);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// missions/jacksboro.toml with `alt_ref = "terrain"`, its files named by
/// absolute path, written into `dir`.
fn terrain_mission(dir: &Path) -> PathBuf {
    let missions = root().join("missions");
    let src = std::fs::read_to_string(missions.join("jacksboro.toml")).unwrap();
    let dem = missions.join("dem/jacksboro.tif");
    let obstacles = missions.join("jacksboro-obstacles.geojson");
    let out = src
        .replace(
            "dem = \"dem/jacksboro.tif\"",
            &format!("dem = {:?}", dem.display().to_string()),
        )
        .replace(
            "obstacles = \"jacksboro-obstacles.geojson\"",
            &format!("obstacles = {:?}", obstacles.display().to_string()),
        )
        .replace("[vehicle]\n", "[vehicle]\nalt_ref = \"terrain\"\n");
    assert!(out.contains("alt_ref = \"terrain\""), "no [vehicle] table");
    let path = dir.join("jacksboro-terrain.toml");
    std::fs::write(&path, out).unwrap();
    path
}

#[derive(Default, Debug)]
struct Seen {
    armed: Option<bool>,
    current: u16,
    /// The latest TERRAIN_REPORT and when it came.
    report: Option<(Instant, ap::TERRAIN_REPORT_DATA)>,
    /// Distinct targets in the order first reported: (lat, lon) 1e-7
    /// degrees, alt AMSL metres.
    targets: Vec<(i32, i32, f32)>,
    /// The vehicle's altitude AMSL (metres) when it reported each
    /// waypoint reached.
    reached: Vec<(u16, f64)>,
    alt_amsl: f64,
    texts: Vec<String>,
}

/// A ground station on SERIAL2 asking for what is judged.
struct Observer {
    conn: Arc<mavlink::Connection<MavMessage>>,
    seen: Arc<Mutex<Seen>>,
    stop: Arc<AtomicBool>,
}

const GCS: MavHeader = MavHeader {
    system_id: 253,
    component_id: 190,
    sequence: 0,
};

impl Observer {
    fn open(addr: &str) -> Observer {
        let conn = Arc::new(mavlink::connect::<MavMessage>(addr).expect("connect SERIAL2"));
        let seen = Arc::new(Mutex::new(Seen::default()));
        let stop = Arc::new(AtomicBool::new(false));
        {
            let (conn, seen, stop) = (conn.clone(), seen.clone(), stop.clone());
            std::thread::spawn(move || {
                while !stop.load(Ordering::Relaxed) {
                    let (header, msg) = match conn.recv() {
                        Ok(m) => m,
                        // A read timeout is not the end of the link.
                        Err(mavlink::error::MessageReadError::Io(e))
                            if matches!(
                                e.kind(),
                                std::io::ErrorKind::WouldBlock
                                    | std::io::ErrorKind::TimedOut
                                    | std::io::ErrorKind::Interrupted
                            ) =>
                        {
                            continue
                        }
                        Err(mavlink::error::MessageReadError::Io(_)) => break,
                        Err(_) => continue,
                    };
                    if header.system_id != 1 {
                        continue;
                    }
                    let mut s = seen.lock().expect("observer state");
                    match msg {
                        MavMessage::HEARTBEAT(h) if header.component_id == 1 => {
                            s.armed = Some(
                                h.base_mode
                                    .contains(ap::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                            )
                        }
                        MavMessage::MISSION_CURRENT(m) => s.current = m.seq,
                        MavMessage::TERRAIN_REPORT(r) => s.report = Some((Instant::now(), r)),
                        MavMessage::GLOBAL_POSITION_INT(p) => s.alt_amsl = p.alt as f64 / 1000.0,
                        MavMessage::MISSION_ITEM_REACHED(r) => {
                            let alt = s.alt_amsl;
                            s.reached.push((r.seq, alt));
                        }
                        MavMessage::POSITION_TARGET_GLOBAL_INT(t) => {
                            let t = (t.lat_int, t.lon_int, t.alt);
                            if s.targets.last() != Some(&t) {
                                s.targets.push(t);
                            }
                        }
                        MavMessage::STATUSTEXT(t) => s.texts.push(
                            String::from_utf8_lossy(&t.text.to_vec())
                                .trim_end_matches('\0')
                                .to_string(),
                        ),
                        _ => {}
                    }
                }
            });
        }
        let o = Observer { conn, seen, stop };
        // EXTRA3 as well, the stream ArduPilot sends TERRAIN_REPORT in.
        #[allow(deprecated)]
        let stream = MavMessage::REQUEST_DATA_STREAM(ap::REQUEST_DATA_STREAM_DATA {
            req_message_rate: 2,
            target_system: 1,
            target_component: 1,
            req_stream_id: ap::MavDataStream::MAV_DATA_STREAM_EXTRA3,
            start_stop: 1,
        });
        o.conn.send(&GCS, &stream).expect("send to SITL");
        // TERRAIN_REPORT, the target, positions, the current item: 2 Hz.
        for id in [136.0, 87.0, 33.0, 42.0] {
            o.command(ap::MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL, [id, 500_000.0]);
        }
        o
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

    fn with<T>(&self, f: impl FnOnce(&Seen) -> T) -> T {
        f(&self.seen.lock().expect("observer state"))
    }
}

impl Drop for Observer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[test]
fn sitl_flies_a_terrain_frame_mission_on_dem_heights_served_by_upload() {
    let started = Instant::now();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mission = terrain_mission(d);
    let o = crate::common::dhole()
        .args(["plan", mission.to_str().unwrap(), "--quiet", "--no-render"])
        .args(["--out", "out"])
        .current_dir(d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let plan_json = d.join("out/plan.json");
    let record: PlanRecord = serde_json::from_slice(&std::fs::read(&plan_json).unwrap()).unwrap();
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&plan_json).unwrap()).unwrap();
    let home = record.home.unwrap();
    let dem_rec = record.terrain.dem.clone().expect("planned over its DEM");
    let dem = Dem::load(&dem_rec.file).unwrap();
    let ground = |lat: f64, lon: f64| dem.height(lat, lon).unwrap() + dem_rec.shift_m;
    // (mission index, lat, lon, height above terrain) of every waypoint.
    let waypoints: Vec<(u16, f64, f64, f64)> = plan["waypoints"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|w| w["frame"] == 10)
        .map(|w| {
            (
                w["index"].as_u64().unwrap() as u16,
                w["lat"].as_f64().unwrap(),
                w["lon"].as_f64().unwrap(),
                w["alt_terrain"].as_f64().unwrap(),
            )
        })
        .collect();
    assert!(waypoints.len() > 100, "{}", waypoints.len());

    let Some(sitl) = Sitl::start_with(
        Home {
            lat: home.lat,
            lon: home.lon,
            alt_amsl: home.alt_amsl,
            heading_deg: 0.0,
        },
        &Options {
            speedup: SPEEDUP,
            params: vec![("AUTO_OPTIONS".into(), 3.0)],
        },
    ) else {
        return;
    };
    let obs = Observer::open(&sitl.serial2());

    // 1. Upload, verify, then serve the terrain the vehicle asks for.
    let up = crate::common::dhole()
        .args(["upload", plan_json.to_str().unwrap(), "--connect"])
        .arg(sitl.connect())
        .args(["--wait-ms", "20000", "--verify", "--serve-terrain"])
        .args(["--terrain-idle", "5"])
        .current_dir(d)
        .output()
        .unwrap();
    let shown = text(&up);
    assert_eq!(up.status.code(), Some(0), "{shown}");
    assert!(shown.contains("terrain request: block at ("), "{shown}");
    let served = shown
        .lines()
        .filter(|l| l.contains("terrain request: block at ("))
        .count();
    // The first report sent after serving ended that has nothing
    // pending, or the last within 30 s.
    let done = Instant::now();
    let report = loop {
        std::thread::sleep(Duration::from_millis(250));
        let fresh = obs.with(|s| s.report.clone().filter(|r| r.0 > done));
        match fresh {
            Some((_, r)) if r.pending == 0 || done.elapsed() > Duration::from_secs(30) => break r,
            None if done.elapsed() > Duration::from_secs(30) => {
                panic!(
                    "no TERRAIN_REPORT from the vehicle within 30 s of serving (last one: {:?}); vehicle said {:?}",
                    obs.with(|s| s.report.clone()),
                    obs.with(|s| s.texts.clone())
                )
            }
            _ => {}
        }
    };
    assert_eq!(report.pending, 0, "{report:?}\n{shown}");
    assert!(report.loaded > 0, "{report:?}");
    assert_eq!(report.spacing, 100, "{report:?}");
    let at_home = ground(home.lat, home.lon);
    let (home_lat, home_lon) = (
        (home.lat * 1e7).round() as i64,
        (home.lon * 1e7).round() as i64,
    );
    let grid_home = reference::height(home_lat, home_lon, 100.0, &ground);
    assert!(
        (report.terrain_height as f64 - grid_home).abs() <= 1.0,
        "vehicle's terrain at home {} m, the firmware's grid over the DEM {grid_home:.2} m",
        report.terrain_height
    );
    assert!(
        (report.terrain_height as f64 - at_home).abs() <= 5.0,
        "vehicle's terrain at home {} m, DEM {at_home:.1} m",
        report.terrain_height
    );
    eprintln!(
        "after {served} block request(s) served: TERRAIN_REPORT pending {} loaded {}, terrain under the vehicle {:.1} m (DEM {at_home:.1} m, the firmware's grid over it {grid_home:.1} m)",
        report.pending, report.loaded, report.terrain_height
    );
    // AP_Terrain shifts the heights it converts altitudes with so that the
    // terrain at home is home's own altitude (its reference offset).
    let offset = home.alt_amsl - grid_home;

    // 2. AUTO, arm (refused while the mission's terrain is missing), fly.
    let t = Instant::now();
    while obs.with(|s| s.armed) != Some(true) {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "SITL did not arm in AUTO within 60 s: {:?}\n{}",
            obs.with(|s| s.texts.clone()),
            sitl.log()
        );
        obs.command(ap::MavCmd::MAV_CMD_DO_SET_MODE, [1.0, 3.0]);
        obs.command(ap::MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [1.0, 0.0]);
        std::thread::sleep(Duration::from_millis(1000));
    }
    let armed_at = Instant::now();
    while obs.with(|s| s.current) <= LEGS {
        assert!(
            armed_at.elapsed() < FLIGHT_WALL,
            "at item {} after {FLIGHT_WALL:?}: {:?}",
            obs.with(|s| s.current),
            obs.with(|s| s.texts.clone())
        );
        assert_eq!(
            obs.with(|s| s.armed),
            Some(true),
            "disarmed in flight: {:?}",
            obs.with(|s| s.texts.clone())
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    let flown = armed_at.elapsed();
    let (targets, reached, last, texts) = obs.with(|s| {
        (
            s.targets.clone(),
            s.reached.clone(),
            s.report.clone(),
            s.texts.clone(),
        )
    });
    drop(obs);
    drop(sitl);

    let mut judged = 0;
    let (mut worst_grid, mut worst_dem): (f64, f64) = (0.0, 0.0);
    for &(index, lat, lon, agl) in waypoints.iter().filter(|w| w.0 >= 2 && w.0 < LEGS) {
        let (tlat, tlon) = ((lat * 1e7).round() as i64, (lon * 1e7).round() as i64);
        let Some(&(_, _, alt)) = targets
            .iter()
            .find(|t| (t.0 as i64 - tlat).abs() <= 20 && (t.1 as i64 - tlon).abs() <= 20)
        else {
            panic!("no target reported at waypoint {index} ({lat}, {lon}): {targets:?}");
        };
        let alt = alt as f64;
        let grid = reference::height(tlat, tlon, 100.0, &ground) + offset + agl;
        let exact = ground(lat, lon) + agl;
        worst_grid = worst_grid.max((alt - grid).abs());
        worst_dem = worst_dem.max((alt - exact).abs());
        let flew = reached.iter().find(|r| r.0 == index).map(|r| r.1);
        eprintln!(
            "waypoint {index:3}: {agl:6.1} m above terrain; vehicle's target {alt:7.1} m AMSL, DEM ground + height {exact:7.1} m, firmware's arithmetic {grid:7.1} m; vehicle at {}",
            flew.map_or("-".into(), |a| format!("{a:.1} m"))
        );
        assert!(
            (alt - grid).abs() <= 1.0,
            "waypoint {index}: target {alt:.2} m AMSL, the firmware's grid over the DEM (offset {offset:.2} m to home) gives {grid:.2} m"
        );
        // The firmware's 100 m grid of whole metres misses the DEM by up
        // to about 7 m over these ridges, and the offset to home adds its
        // own (docs/sitl-flights.md): a bound on that, not on dhole.
        assert!(
            (alt - exact).abs() <= 12.0,
            "waypoint {index}: target {alt:.2} m AMSL, DEM ground + height above terrain {exact:.2} m"
        );
        judged += 1;
    }
    assert!(judged >= (LEGS - 2) as usize, "{judged} waypoints judged");
    if let Some((_, r)) = last {
        assert_eq!(r.pending, 0, "terrain pending in flight: {r:?}");
    }
    eprintln!(
        "{judged} waypoints judged: target within {worst_grid:.2} m of the firmware's arithmetic on the DEM, {worst_dem:.2} m of DEM ground + height above terrain; flown in {:.1} s of wall clock; whole test {:.1} s; vehicle said: {}",
        flown.as_secs_f64(),
        started.elapsed().as_secs_f64(),
        texts.join(" | ")
    );
}
