//! SRTM tiles given as a folder (`terrain.dem = "tiles/"`): a route across
//! a tile edge reads the two tiles it crosses and nothing more, so a
//! corrupt tile it does not need does not matter, and a needed tile that
//! is absent is refused by name with exit 2 and no outputs.

use std::path::{Path, PathBuf};

fn dhole(args: &[&str], dir: &Path) -> std::process::Output {
    crate::common::dhole()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run dhole")
}

/// A 3" tile with SW corner (lat, lon): gentle hills defined on the
/// earth's 3" lattice, so neighbouring tiles agree on their shared edge.
fn write_tile(dir: &Path, name: &str, lat: i32, lon: i32) -> PathBuf {
    let n = 1201;
    let mut bytes = Vec::with_capacity(2 * n * n);
    for row in 0..n {
        for col in 0..n {
            let g_lat = f64::from(lat + 1) - row as f64 / 1200.0;
            let g_lon = f64::from(lon) + col as f64 / 1200.0;
            let z = 400.0 + 60.0 * (g_lat * 150.0).sin() * (g_lon * 120.0).cos();
            bytes.extend((z.round() as i16).to_be_bytes());
        }
    }
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

const MISSION: &str = r#"
name = "tiles"
# 4 km east along 36.5 N, across the tile edge at 84 W.
start = { lat = 36.5, lon = -84.022, agl = 30.0 }
goal = { lat = 36.501, lon = -83.978, agl = 30.0 }

[terrain]
dem = "tiles/"

[planner]
h_safe = 30.0
seed = 3

[vehicle]
max_alt_above_home = 500.0
"#;

#[test]
fn a_route_across_a_tile_edge_reads_only_the_tiles_it_needs() {
    let dir = tempfile::tempdir().unwrap();
    let tiles = dir.path().join("tiles");
    std::fs::create_dir(&tiles).unwrap();
    write_tile(&tiles, "N36W085.hgt", 36, -85);
    let east = write_tile(&tiles, "N36W084.hgt", 36, -84);
    // A tile the route does not cross, corrupt: never opened.
    std::fs::write(tiles.join("N37W085.hgt"), b"not a tile").unwrap();
    std::fs::write(dir.path().join("m.toml"), MISSION).unwrap();

    let o = dhole(&["plan", "m.toml", "--quiet", "--out", "out"], dir.path());
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let plan = std::fs::read_to_string(dir.path().join("out/plan.json")).unwrap();
    let rec: serde_json::Value = serde_json::from_str(&plan).unwrap();
    let read = &rec["terrain"]["dem"]["tiles"];
    assert_eq!(read, &serde_json::json!([[36, -85], [36, -84]]), "{plan}");
    // The check rebuilds the ground from the folder and the record.
    let c = dhole(&["check", "mission.plan"], &dir.path().join("out"));
    assert!(
        c.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&c.stdout),
        String::from_utf8_lossy(&c.stderr)
    );

    // The eastern tile is needed: without it the plan is refused by name.
    std::fs::remove_file(&east).unwrap();
    let o = dhole(&["plan", "m.toml", "--quiet", "--out", "out2"], dir.path());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("N36W084.hgt") && err.contains("terrain.dem"),
        "{err}"
    );
    assert!(!dir.path().join("out2/plan.json").exists());
}
