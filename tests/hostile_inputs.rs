//! Hostile or unlucky inputs a user can hand dhole by mistake or on
//! purpose, each refused the way docs/safety.md says: a FIFO where a file
//! is expected, a small DEM that decompresses to gigabytes, a signing
//! state from the future, fence and rally lists the mission's firmware
//! cannot take, a check whose verdict must be one line, and a download
//! to a path that cannot be written. Every command runs under a timeout:
//! a hang is a failure, not a stuck test run.

use serde_json::Value;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What a command did within its time.
struct Ran {
    /// None when it was killed at the timeout.
    code: Option<i32>,
    text: String,
    took: Duration,
}

/// Run `dhole ARGS` in `dir`, killed after `limit`.
fn dhole_within(args: &[&str], dir: &Path, limit: Duration) -> Ran {
    let t0 = Instant::now();
    let out_path = dir.join(format!(".out-{}", std::process::id()));
    let err_path = dir.join(format!(".err-{}", std::process::id()));
    let mut child = crate::common::dhole()
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out_path).unwrap())
        .stderr(std::fs::File::create(&err_path).unwrap())
        .spawn()
        .expect("run dhole");
    let code = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s.code().unwrap_or(-1));
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let text = format!(
        "{}{}",
        std::fs::read_to_string(&out_path).unwrap_or_default(),
        std::fs::read_to_string(&err_path).unwrap_or_default()
    );
    let _ = std::fs::remove_file(&out_path);
    let _ = std::fs::remove_file(&err_path);
    Ran {
        code,
        text,
        took: t0.elapsed(),
    }
}

fn dhole(args: &[&str], dir: &Path) -> Ran {
    dhole_within(args, dir, Duration::from_secs(120))
}

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn mkfifo(path: &Path) {
    let st = Command::new("mkfifo").arg(path).status().expect("mkfifo");
    assert!(st.success(), "mkfifo {}", path.display());
}

/// The no-fly example with a small budget (planning is not what these
/// tests judge), `extra` appended.
fn small_mission(dir: &Path, extra: &str) -> PathBuf {
    let mut toml = std::fs::read_to_string(repo("missions/paper-nofly.toml")).unwrap();
    toml.push_str("\n[planner]\nbudget = 3000\n");
    toml.push_str(extra);
    let path = dir.join("m.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

fn plan_small(dir: &Path, extra: &str) -> Ran {
    small_mission(dir, extra);
    dhole(
        &["plan", "m.toml", "--quiet", "--no-render", "--out", "out"],
        dir,
    )
}

#[test]
fn a_fifo_named_as_any_input_file_is_refused_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for name in [
        "N41W085.hgt",
        "dem.tif",
        "m.toml",
        "x.plan",
        "plan.json",
        "key",
        "state",
        "obstacles.geojson",
    ] {
        mkfifo(&d.join(name));
    }
    std::fs::write(d.join("real.key"), "00".repeat(32)).unwrap();
    let jacksboro = std::fs::read_to_string(repo("missions/jacksboro.toml"))
        .unwrap()
        .replace(
            "dem = \"dem/jacksboro.tif\"",
            &format!("dem = {:?}", repo("missions/dem/jacksboro.tif")),
        )
        .replace(
            "obstacles = \"jacksboro-obstacles.geojson\"",
            "obstacles = \"obstacles.geojson\"",
        );
    std::fs::write(d.join("obst.toml"), jacksboro).unwrap();
    let mission = repo("missions/paper.toml");
    let mission = mission.to_str().unwrap();
    let cases: Vec<Vec<&str>> = vec![
        vec!["dem", "N41W085.hgt"],
        vec!["dem", "dem.tif"],
        vec!["plan", "m.toml", "--quiet", "--no-render", "--out", "o"],
        vec!["check", "x.plan", "--mission", mission],
        vec!["check", "plan.json"],
        vec!["export", "plan.json", "-o", "e.plan"],
        vec!["render", "plan.json", "-o", "r.png"],
        vec!["plan", "obst.toml", "--quiet", "--no-render", "--out", "o"],
        vec![
            "mock-autopilot",
            "--listen",
            "udpin:127.0.0.1:0",
            "--signing-key",
            "key",
        ],
        vec![
            "mock-autopilot",
            "--listen",
            "udpin:127.0.0.1:0",
            "--signing-key",
            "real.key",
            "--signing-state",
            "state",
        ],
    ];
    for args in cases {
        let r = dhole_within(&args, d, Duration::from_secs(20));
        assert_eq!(r.code, Some(2), "dhole {args:?}: {}", r.text);
        assert!(
            r.text.contains("not a regular file (a FIFO)"),
            "dhole {args:?}: {}",
            r.text
        );
    }
}

/// A Deflate GeoTIFF of `cols` x `rows` float64 zeros in one strip, with
/// WGS84 geokeys: small on disk, `cols * rows * 8` bytes decoded.
fn deflate_bomb(path: &Path, cols: u32, rows: u32) {
    let mut z = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
    let zeros = vec![0u8; 1 << 20];
    let mut left = u64::from(cols) * u64::from(rows) * 8;
    while left > 0 {
        let n = left.min(zeros.len() as u64) as usize;
        z.write_all(&zeros[..n]).unwrap();
        left -= n as u64;
    }
    let data = z.finish().unwrap();
    // Tags in ascending order; SHORT 3, LONG 4, DOUBLE 12.
    let keys: [u16; 20] = [
        1, 1, 0, 4, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326, 2054, 0, 1, 9102,
    ];
    let scale = [1.0 / 3600.0, 1.0 / 3600.0, 0.0f64];
    let tie = [0.0, 0.0, 0.0, -85.0, 42.0, 0.0f64];
    let n_tags = 14u16;
    let ifd = 8u32;
    let extra = ifd + 2 + 12 * u32::from(n_tags) + 4;
    let keys_at = extra;
    let scale_at = keys_at + 40;
    let tie_at = scale_at + 24;
    let data_at = tie_at + 48;
    let mut b: Vec<u8> = b"II*\0".to_vec();
    b.extend(ifd.to_le_bytes());
    b.extend(n_tags.to_le_bytes());
    let tag = |b: &mut Vec<u8>, id: u16, ty: u16, count: u32, value: u32| {
        b.extend(id.to_le_bytes());
        b.extend(ty.to_le_bytes());
        b.extend(count.to_le_bytes());
        b.extend(value.to_le_bytes());
    };
    tag(&mut b, 256, 4, 1, cols);
    tag(&mut b, 257, 4, 1, rows);
    tag(&mut b, 258, 3, 1, 64);
    tag(&mut b, 259, 3, 1, 8);
    tag(&mut b, 262, 3, 1, 1);
    tag(&mut b, 273, 4, 1, data_at);
    tag(&mut b, 277, 3, 1, 1);
    tag(&mut b, 278, 4, 1, rows);
    tag(&mut b, 279, 4, 1, data.len() as u32);
    tag(&mut b, 284, 3, 1, 1);
    tag(&mut b, 339, 3, 1, 3);
    tag(&mut b, 33550, 12, 3, scale_at);
    tag(&mut b, 33922, 12, 6, tie_at);
    tag(&mut b, 34735, 3, 20, keys_at);
    b.extend(0u32.to_le_bytes());
    assert_eq!(b.len() as u32, keys_at);
    for k in keys {
        b.extend(k.to_le_bytes());
    }
    for v in scale.iter().chain(&tie) {
        b.extend(v.to_le_bytes());
    }
    assert_eq!(b.len() as u32, data_at);
    b.extend(&data);
    std::fs::write(path, b).unwrap();
}

#[test]
fn a_decompression_bomb_is_refused_before_it_is_decoded() {
    let dir = tempfile::tempdir().unwrap();
    let bomb = dir.path().join("bomb.tif");
    deflate_bomb(&bomb, 10_000, 10_000);
    assert!(std::fs::metadata(&bomb).unwrap().len() < 4 << 20);
    let r = dhole(&["dem", "bomb.tif"], dir.path());
    assert_eq!(r.code, Some(2), "{}", r.text);
    assert!(
        r.text
            .contains("take 1145 MiB to read; at most 512 MiB are allowed"),
        "{}",
        r.text
    );
    // A small one of the same kind still reads.
    let fine = dir.path().join("fine.tif");
    deflate_bomb(&fine, 100, 100);
    let r = dhole(&["dem", "fine.tif"], dir.path());
    assert_eq!(r.code, Some(0), "{}", r.text);
}

#[test]
fn a_signing_state_from_the_future_is_refused_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("k"), "00".repeat(32)).unwrap();
    let now = dhole::link::signing::clock_10us();
    let hour = 3600 * 100_000;
    for (state, line, why) in [
        (format!("own {}\n", 1u64 << 48), 2, "48 bits"),
        (format!("own {}\n", u64::MAX), 2, "48 bits"),
        (
            format!("own {now}\nstream 0 255 190 {}\n", now + hour),
            3,
            "ahead of this clock",
        ),
    ] {
        std::fs::write(
            dir.path().join("s"),
            format!("# dhole signing state 1\n{state}"),
        )
        .unwrap();
        let r = dhole_within(
            &[
                "mock-autopilot",
                "--listen",
                "udpin:127.0.0.1:0",
                "--signing-key",
                "k",
                "--signing-state",
                "s",
            ],
            dir.path(),
            Duration::from_secs(20),
        );
        assert_eq!(r.code, Some(2), "{state}: {}", r.text);
        assert!(
            r.text.contains(&format!("line {line}: ")) && r.text.contains(why),
            "{state}: {}",
            r.text
        );
    }
}

#[test]
fn plan_refuses_a_no_fly_polygon_the_firmware_cannot_take() {
    let dir = tempfile::tempdir().unwrap();
    let ring: Vec<String> = (0..300)
        .map(|k| {
            let a = k as f64 / 300.0 * std::f64::consts::TAU;
            format!("[{:.4}, {:.4}]", 80.0 + 6.0 * a.cos(), 20.0 + 6.0 * a.sin())
        })
        .collect();
    let r = plan_small(
        dir.path(),
        &format!(
            "\n[[fence.no_fly]]\nname = \"ring\"\npolygon = [{}]\n",
            ring.join(", ")
        ),
    );
    assert_eq!(r.code, Some(2), "{}", r.text);
    assert!(
        r.text.contains("300 vertices; ArduPilot takes at most 255"),
        "{}",
        r.text
    );
    // Refused before planning, not after.
    assert!(r.took < Duration::from_secs(60), "took {:?}", r.took);
    assert!(!dir.path().join("out/mission.plan").exists());
    assert!(!dir.path().join("out/plan.json").exists());
}

#[test]
fn export_refuses_more_rally_points_than_px4_stores() {
    let dir = tempfile::tempdir().unwrap();
    let rally: String = (0..40)
        .map(|k| {
            format!(
                "\n[[rally]]\nname = \"r{k}\"\nat = [{:.1}, 85.0, 80.0]\n",
                5.0 + 2.0 * k as f64
            )
        })
        .collect();
    let r = plan_small(dir.path(), &rally);
    assert_eq!(r.code, Some(0), "{}", r.text);
    let r = dhole(
        &[
            "export",
            "out/plan.json",
            "--firmware",
            "px4",
            "-o",
            "px4.plan",
        ],
        dir.path(),
    );
    assert_eq!(r.code, Some(2), "{}", r.text);
    assert!(
        r.text
            .contains("rallyPoints: 42 items; PX4 stores at most 32"),
        "{}",
        r.text
    );
    assert!(!dir.path().join("px4.plan").exists());
    // ArduPilot takes them.
    let r = dhole(
        &[
            "export",
            "out/plan.json",
            "--firmware",
            "ardupilot",
            "-o",
            "ap.plan",
        ],
        dir.path(),
    );
    assert_eq!(r.code, Some(0), "{}", r.text);
}

/// Plan the small mission and edit its mission.plan's first rally point.
fn plan_with_rally(dir: &Path, edit: impl Fn(&mut Value)) {
    let r = plan_small(dir, "");
    assert_eq!(r.code, Some(0), "{}", r.text);
    let path = dir.join("out/mission.plan");
    let mut doc: Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    edit(&mut doc["rallyPoints"]["points"][0]);
    std::fs::write(&path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
}

#[test]
fn check_gives_one_verdict_covering_the_rally_points() {
    let dir = tempfile::tempdir().unwrap();
    plan_with_rally(dir.path(), |p| {
        // About 1.1 km north: outside the 100 m map the fence is.
        let lat = p[0].as_f64().unwrap();
        p[0] = (lat + 0.01).into();
    });
    let r = dhole(&["check", "out/mission.plan"], dir.path());
    assert_eq!(r.code, Some(1), "{}", r.text);
    let verdicts: Vec<&str> = r
        .text
        .lines()
        .filter(|l| l.starts_with("PASS") || l.starts_with("FAIL"))
        .collect();
    assert_eq!(verdicts.len(), 1, "{}", r.text);
    assert!(
        verdicts[0].starts_with("FAIL: 1 violation(s) (1 of them fence or rally"),
        "{}",
        r.text
    );
}

#[test]
fn check_refuses_a_rally_altitude_upload_would_refuse() {
    let dir = tempfile::tempdir().unwrap();
    plan_with_rally(dir.path(), |p| p[2] = 40_000.0.into());
    let r = dhole(&["check", "out/mission.plan"], dir.path());
    assert_eq!(r.code, Some(2), "{}", r.text);
    assert!(
        r.text.contains("rallyPoints.points[0]: altitude 40000 m above home does not fit ArduPilot's int16 metres"),
        "{}",
        r.text
    );
}

#[test]
fn download_refuses_an_unwritable_output_before_the_link_opens() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("afile"), "x").unwrap();
    // Nothing listens there: reaching the link would wait for a vehicle
    // and end with exit 3.
    let r = dhole_within(
        &[
            "download",
            "-o",
            "afile/x.plan",
            "--connect",
            "udpout:127.0.0.1:9",
            "--wait-ms",
            "3000",
        ],
        dir.path(),
        Duration::from_secs(30),
    );
    assert_eq!(r.code, Some(2), "{}", r.text);
    assert!(
        r.text
            .contains("afile is not a directory; nothing was downloaded"),
        "{}",
        r.text
    );
    assert!(r.took < Duration::from_secs(3), "took {:?}", r.took);
    std::fs::create_dir(dir.path().join("adir.plan")).unwrap();
    let r = dhole_within(
        &[
            "download",
            "-o",
            "adir.plan",
            "--connect",
            "udpout:127.0.0.1:9",
        ],
        dir.path(),
        Duration::from_secs(30),
    );
    assert_eq!(r.code, Some(2), "{}", r.text);
    assert!(r.text.contains("is a directory"), "{}", r.text);
}

#[test]
fn the_terrain_server_refuses_spacing_0_and_corners_off_its_block_layout() {
    use dhole::apterrain::{subgrid_heights, BlockId, Placement};
    use dhole::link::gcs::terrain::TerrainServer;
    use dhole::link::MavMessage;
    use mavlink::dialects::ardupilotmega::TERRAIN_REQUEST_DATA;
    let source =
        |lat: f64, lon: f64| Some(600.0 + (lat + 35.0) * 10_000.0 + (lon - 149.0) * 3_000.0);
    let mut s = TerrainServer::new(source, 1000.0);
    let block = BlockId::containing(-35.36, 149.16, 100, Placement::Current);
    let request = |lat: i32, spacing: u16| {
        MavMessage::TERRAIN_REQUEST(TERRAIN_REQUEST_DATA {
            mask: 1,
            lat,
            lon: block.lon,
            grid_spacing: spacing,
        })
    };
    s.handle(&request(block.lat, 0));
    assert_eq!(s.stats().refused, 1);
    assert!(s.poll(0.0).is_none());
    // A corner 1234 units (about 14 m) off the vehicle's block layout.
    let odd = BlockId {
        lat: block.lat + 1234,
        ..block
    };
    // Refused: a vehicle asking there places its blocks by another
    // convention, and heights at its own points would be at the wrong place.
    s.handle(&request(odd.lat, 100));
    assert!(s.poll(0.0).is_none());
    assert_eq!(s.stats().refused, 2);
    // The block itself is answered.
    s.handle(&request(block.lat, 100));
    let Some(MavMessage::TERRAIN_DATA(d)) = s.poll(0.0) else {
        panic!("no answer for the vehicle's own block")
    };
    assert_eq!(Some(d.data), subgrid_heights(&source, &block, 0));
}
