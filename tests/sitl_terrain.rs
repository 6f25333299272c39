//! Terrain the real vehicle uses: ArduCopter SITL at the home of
//! missions/jacksboro.toml (real SRTM ground, 236..1076 m), asked with
//! TERRAIN_CHECK for its terrain height at every fifth waypoint of the
//! planned route (sitl/terrain_check.py, pymavlink).
//!
//! 1. Served: `dhole terrain-server` holds the vehicle's first link and
//!    answers what it asks for; the checks go in on a second link. Every
//!    check is answered, nothing stays pending, and every height is within
//!    1 m of a reference computed here independently of dhole's grid code
//!    (ArduPilot 4.1+ placement, whole-metre grid heights from the DEM,
//!    the firmware's bilinear interpolation). The `.DAT` file the vehicle
//!    wrote from what it was served matches dhole's export byte for byte
//!    wherever both hold a block.
//! 2. From disk: a fresh vehicle with dhole's `export --format
//!    ardupilot-terrain` files in its terrain/ folder and nothing served
//!    answers the same checks with the same heights.
//!
//! The SITL binary is `$DHOLE_SITL`, else the default location
//! `sitl_common::binary` also looks in. Without it (or without pymavlink) the test reports
//! itself skipped, and fails when DHOLE_REQUIRE_TOOLS or
//! DHOLE_REQUIRE_SITL is set. SITL instances 71 and 72 (TCP ports
//! 6470..6473 and 6480..6483), above the 1..=60 that tests starting a
//! vehicle before any data is in place share through lock files: the
//! second vehicle here must boot with dhole's files already in its
//! terrain/ folder, because the firmware reads a block from disk once and
//! then only asks a ground station for it.

use crate::common::run_in;
use crate::common::sitl as sitl_common;

use dhole::plan::PlanRecord;
use dhole::terrain::dem::Dem;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn skip_or_fail(what: &str) {
    if std::env::var_os("DHOLE_REQUIRE_SITL").is_some() {
        panic!("{what} (DHOLE_REQUIRE_SITL is set, so this test must run)");
    }
    eprintln!("SKIPPED: {what}");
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

/// A child process killed on drop.
struct Killed(Child);
impl Drop for Killed {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// ArduCopter SITL, instance `instance`, at `home`, in `dir`; returns once
/// it waits for its first client.
fn start_sitl(bin: &Path, dir: &Path, instance: u16, home: [f64; 3]) -> Killed {
    let log = std::fs::File::create(dir.join("sitl.log")).unwrap();
    let defaults = bin.with_file_name("copter.parm");
    let mut cmd = Command::new(bin);
    cmd.args([
        "--model",
        "+",
        "--speedup",
        "10",
        "-I",
        &instance.to_string(),
        "-w",
    ])
    .arg("--home")
    .arg(format!("{},{},{},0", home[0], home[1], home[2]))
    .current_dir(dir)
    .stdout(log.try_clone().unwrap())
    .stderr(log);
    if defaults.is_file() {
        cmd.arg("--defaults").arg(&defaults);
    }
    let child = Killed(cmd.spawn().expect("start SITL"));
    let started = Instant::now();
    loop {
        let text = std::fs::read_to_string(dir.join("sitl.log")).unwrap_or_default();
        if text.contains("Waiting for connection") {
            return child;
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "SITL did not start:\n{text}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// One TERRAIN_REPORT answering a check.
#[derive(Debug, Clone)]
struct Report {
    lat: i64,
    lon: i64,
    spacing: u64,
    height: f64,
}

/// Run sitl/terrain_check.py on `connect` for `points`; (reports, final line).
fn terrain_check(
    connect: &str,
    points: &[(f64, f64)],
    timeout_s: u32,
) -> (Vec<Report>, serde_json::Value) {
    let mut child = Killed(
        Command::new("python3")
            .arg(root().join("sitl/terrain_check.py"))
            .args(["--connect", connect, "--timeout", &timeout_s.to_string()])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .expect("python3"),
    );
    {
        let mut stdin = child.0.stdin.take().unwrap();
        for (lat, lon) in points {
            writeln!(stdin, "{lat:.7} {lon:.7}").unwrap();
        }
    }
    let stdout = child.0.stdout.take().unwrap();
    let mut reports = Vec::new();
    let mut last = serde_json::Value::Null;
    for line in std::io::BufReader::new(stdout).lines() {
        let v: serde_json::Value = serde_json::from_str(&line.unwrap()).unwrap();
        if v.get("final").is_some() {
            last = v;
        } else {
            reports.push(Report {
                lat: v["lat"].as_i64().unwrap(),
                lon: v["lon"].as_i64().unwrap(),
                spacing: v["spacing"].as_u64().unwrap(),
                height: v["terrain_height"].as_f64().unwrap_or(f64::NAN),
            });
        }
    }
    (reports, last)
}

/// ArduPilot 4.1+'s placement of the terrain grid, written out again here
/// from the firmware's rules (AP_Terrain::calculate_grid_info over
/// Location::get_distance_NE, single-precision scaling constants and
/// cosine), so that
/// the test does not check dhole's grid with itself.
pub(crate) mod reference {
    fn f32r(v: f64) -> f64 {
        v as f32 as f64
    }
    const K: f64 = 0.011_131_884_502_145_034;
    const K_INV: f64 = 89.832_049_533_689_22;

    /// cos(latitude) in single precision, no less than 0.01.
    fn lon_scale(lat_e7: f64) -> f64 {
        let c = f32r(f32r(1.0e-7) * f32r(std::f64::consts::PI / 180.0));
        f32r(f32r(f32r(lat_e7) * c).cos()).max(0.01)
    }

    /// Grid node `(i, j)` (whole grid steps north and east of the integer
    /// degree south-west of it) in degrees: the point whose
    /// get_distance_NE from the degree is (i s, j s).
    pub fn node(deg: (i64, i64), i: i64, j: i64, s: f64) -> (f64, f64) {
        let (lat0, lon0) = (deg.0 as f64 * 1e7, deg.1 as f64 * 1e7);
        let lat = lat0 + i as f64 * s * f32r(K_INV);
        let lon = lon0 + j as f64 * s * f32r(K_INV) / lon_scale((lat0 + lat) / 2.0);
        (lat * 1e-7, lon * 1e-7)
    }

    /// The firmware's terrain height at (lat, lon) 1e-7 degrees: bilinear
    /// between the four grid nodes around it, each holding `ground` there
    /// rounded to whole metres.
    pub fn height(lat: i64, lon: i64, s: f64, ground: &dyn Fn(f64, f64) -> f64) -> f64 {
        let deg = (lat.div_euclid(10_000_000), lon.div_euclid(10_000_000));
        let (lat0, lon0) = (deg.0 * 10_000_000, deg.1 * 10_000_000);
        let n = f32r((lat - lat0) as f64 * f32r(K));
        let e = f32r((lon - lon0) as f64 * f32r(K) * lon_scale(((lat + lat0) / 2) as f64));
        let (i, j) = ((n / s).floor(), (e / s).floor());
        let (fx, fy) = (n / s - i, e / s - j);
        let h = |di: i64, dj: i64| {
            let (a, b) = node(deg, i as i64 + di, j as i64 + dj, s);
            ground(a, b).round()
        };
        let avg1 = (1.0 - fx) * h(0, 0) + fx * h(1, 0);
        let avg2 = (1.0 - fx) * h(0, 1) + fx * h(1, 1);
        (1.0 - fy) * avg1 + fy * avg2
    }
}

/// Every fifth positioned waypoint of the planned route (degrees), from
/// mission.waypoints.
fn route_points(dir: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(dir.join("mission.waypoints")).unwrap();
    let all: Vec<(f64, f64)> = text
        .lines()
        .skip(2)
        .filter_map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            (f.get(3) == Some(&"16")).then(|| (f[8].parse().unwrap(), f[9].parse().unwrap()))
        })
        .collect();
    all.iter().step_by(2).copied().collect()
}

fn judge(name: &str, reports: &[Report], last: &serde_json::Value, want: &dyn Fn(&Report) -> f64) {
    let answered = reports.iter().filter(|r| r.spacing != 0).count();
    assert_eq!(
        answered,
        reports.len(),
        "{name}: {answered} of {} checks answered; last report {last}",
        reports.len()
    );
    assert_eq!(last["pending"], 0, "{name}: still pending: {last}");
    let mut worst: f64 = 0.0;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for r in reports {
        assert_eq!(r.spacing, 100, "{name}: {r:?}");
        let w = want(r);
        worst = worst.max((r.height - w).abs());
        lo = lo.min(r.height);
        hi = hi.max(r.height);
        assert!(
            (r.height - w).abs() <= 1.0,
            "{name}: vehicle says {} m at ({}, {}), reference {w:.2} m",
            r.height,
            r.lat,
            r.lon
        );
    }
    eprintln!(
        "{name}: {} checks answered, none pending; vehicle heights {lo:.1}..{hi:.1} m, worst difference from the reference {worst:.3} m",
        reports.len()
    );
}

#[test]
fn sitl_uses_dhole_terrain_served_and_from_dat_files() {
    let Some(bin) = sitl_common::binary() else {
        skip_or_fail(
            "sitl_terrain: no SITL binary (set DHOLE_SITL to your arducopter SITL binary)",
        );
        return;
    };
    if !pymavlink_available() {
        skip_or_fail("sitl_terrain: python3 with pymavlink not found (pip install pymavlink)");
        return;
    }
    let started = Instant::now();
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let mission = root().join("missions/jacksboro.toml");
    let out = run_in(&["plan", mission.to_str().unwrap(), "--out", "plan"], d);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let plan_dir = d.join("plan");
    let plan_json = plan_dir.join("plan.json");
    let record: PlanRecord = serde_json::from_slice(&std::fs::read(&plan_json).unwrap()).unwrap();
    let home = record.home.unwrap();
    let dem_rec = record
        .terrain
        .dem
        .clone()
        .expect("jacksboro is planned over its DEM");
    let dem = Dem::load(&dem_rec.file).unwrap();
    let ground = |lat: f64, lon: f64| dem.height(lat, lon).unwrap() + dem_rec.shift_m;
    let points = route_points(&plan_dir);
    assert!(points.len() >= 20, "{}", points.len());
    let want = |r: &Report| reference::height(r.lat, r.lon, 100.0, &ground);

    let out = run_in(
        &[
            "export",
            plan_json.to_str().unwrap(),
            "--format",
            "ardupilot-terrain",
            "-o",
            "dat",
        ],
        d,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let dat_file = "N36W085.DAT";
    let exported = std::fs::read(d.join("dat").join(dat_file)).unwrap();

    // 1. Served by dhole terrain-server on the vehicle's first link.
    let served = d.join("served");
    std::fs::create_dir(&served).unwrap();
    let sitl = start_sitl(&bin, &served, 71, [home.lat, home.lon, home.alt_amsl]);
    let server = Killed(
        crate::common::dhole()
            .args(["terrain-server", "--plan"])
            .arg(&plan_json)
            .args(["--connect", "tcpout:127.0.0.1:6470"])
            .stdout(std::fs::File::create(d.join("server.log")).unwrap())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let (reports, last) = terrain_check("tcp:127.0.0.1:6472", &points, 150);
    drop(server);
    drop(sitl);
    let shown = std::fs::read_to_string(d.join("server.log")).unwrap_or_default();
    assert!(shown.contains("terrain request: block at ("), "{shown}");
    judge("served", &reports, &last, &want);

    // The vehicle's own file, written from what it was served, holds the
    // same blocks at the same offsets as dhole's export.
    let written = std::fs::read(served.join("terrain").join(dat_file)).unwrap();
    let mut same = 0;
    for (n, block) in written.chunks(2048).enumerate() {
        let theirs = &block[..1821.min(block.len())];
        if theirs.iter().all(|&b| b == 0) {
            continue;
        }
        let Some(ours) = exported.get(n * 2048..n * 2048 + 1821) else {
            continue;
        };
        if ours.iter().all(|&b| b == 0) {
            continue;
        }
        assert_eq!(
            ours, theirs,
            "IO block {n} of {dat_file} differs from the vehicle's"
        );
        same += 1;
    }
    assert!(
        same >= 9,
        "only {same} blocks in common with the vehicle's file"
    );
    eprintln!(
        "served: the vehicle's {dat_file} equals dhole's export in all {same} blocks both hold"
    );

    // 2. From dhole's .DAT files, nothing served.
    let disk = d.join("disk");
    std::fs::create_dir(&disk).unwrap();
    let out = run_in(
        &[
            "export",
            plan_json.to_str().unwrap(),
            "--format",
            "ardupilot-terrain",
            "-o",
            disk.join("terrain").to_str().unwrap(),
        ],
        d,
    );
    assert!(out.status.success());
    let sitl = start_sitl(&bin, &disk, 72, [home.lat, home.lon, home.alt_amsl]);
    let (reports, last) = terrain_check("tcp:127.0.0.1:6480", &points, 90);
    drop(sitl);
    judge("from .DAT", &reports, &last, &want);
    eprintln!("sitl_terrain took {:.1} s", started.elapsed().as_secs_f64());
}
