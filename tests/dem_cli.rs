//! Bad input on real ground: each case exits 2 with a message naming the
//! file and the problem, without a panic and without writing any output.

use crate::common::dem as dem_support;

use dem_support::{wgs84_keys, Spec};
use std::path::Path;

const STEP: f64 = 1.0 / 1200.0;

/// A 200 x 200 3" plane (500 m rising 1 m per sample east) with its
/// north-west corner at 36.6 N, 84.35 W; `void` samples (col, row) are
/// voids.
fn plane(void: &[(usize, usize)]) -> Spec {
    let n = 200;
    let z = (0..n * n)
        .map(|k| {
            if void.contains(&(k % n, k / n)) {
                f64::NAN
            } else {
                500.0 + (k % n) as f64
            }
        })
        .collect();
    Spec::new(n, n, z, -84.35, 36.6, [STEP, STEP])
}

const MISSION: &str = r#"
name = "bad"
start = { lat = 36.55, lon = -84.30, agl = 30.0 }
goal = { lat = 36.53, lon = -84.27, agl = 30.0 }

[terrain]
dem = "dem.tif"
margin = 300.0

[planner]
population = 10
iterations = 5

[vehicle]
max_alt_above_home = 500.0
"#;

/// Run `dhole plan` on `mission` (with `files` beside it) and return its
/// stderr after checking exit 2 and that nothing was written.
fn refused(mission: &str, files: &[(&str, Vec<u8>)]) -> String {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.toml"), mission).unwrap();
    for (name, bytes) in files {
        std::fs::write(dir.path().join(name), bytes).unwrap();
    }
    let out = dir.path().join("out");
    let o = crate::common::dhole()
        .args(["plan", "m.toml", "--out", "out", "--quiet"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(),
        "output written: {err}"
    );
    assert!(err.contains("m.toml"), "{err}");
    err
}

fn has(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "{p:?} not in: {err}");
    }
}

#[test]
fn a_good_synthetic_mission_plans() {
    // The control for every case below: the same mission and DEM plan.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.toml"), MISSION).unwrap();
    std::fs::write(dir.path().join("dem.tif"), plane(&[]).bytes()).unwrap();
    let o = crate::common::dhole()
        .args(["plan", "m.toml", "--out", "out", "--quiet", "--no-render"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("out/plan.json").is_file());
}

#[test]
fn a_home_altitude_off_the_dem_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    // The DEM has 559.5 m under the start (36.55 N, 84.30 W).
    let mission = MISSION.replace(
        "[terrain]",
        "[home]\nlat = 36.55\nlon = -84.30\nalt_amsl = 575.0\n\n[terrain]",
    );
    std::fs::write(dir.path().join("m.toml"), mission).unwrap();
    std::fs::write(dir.path().join("dem.tif"), plane(&[]).bytes()).unwrap();
    let o = crate::common::dhole()
        .args(["plan", "m.toml", "--out", "out", "--quiet", "--no-render"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning: m.toml: home.alt_amsl 575.0 m differs from the DEM under the start (559.5 m) by 15.5 m"),
        "{err}"
    );
    // Home elsewhere than below the start is refused.
    let moved = MISSION.replace(
        "[terrain]",
        "[home]\nlat = 36.56\nlon = -84.30\nalt_amsl = 560.0\n\n[terrain]",
    );
    let err = refused(&moved, &[("dem.tif", plane(&[]).bytes())]);
    has(&err, &["key `home`", "ground point below the start"]);
}

#[test]
fn broken_dem_files_are_refused() {
    let good = plane(&[]).bytes();
    let err = refused(MISSION, &[("dem.tif", good[..good.len() / 2].to_vec())]);
    has(&err, &["dem.tif", "truncated", "strip"]);

    let mut s = plane(&[]);
    s.compression = 34887;
    let err = refused(MISSION, &[("dem.tif", s.bytes())]);
    has(&err, &["dem.tif", "unsupported compression", "LERC"]);

    let mut s = plane(&[]);
    s.geokeys = Some(vec![(1024, 1), (1025, 1), (3072, 32616)]);
    let err = refused(MISSION, &[("dem.tif", s.bytes())]);
    has(&err, &["dem.tif", "unsupported projection", "EPSG:32616"]);

    let mut s = plane(&[]);
    s.geokeys = None;
    let err = refused(MISSION, &[("dem.tif", s.bytes())]);
    has(&err, &["dem.tif", "missing geokeys"]);

    let mut s = plane(&[]);
    s.geokeys = Some(wgs84_keys(false)[1..].to_vec());
    let err = refused(MISSION, &[("dem.tif", s.bytes())]);
    has(&err, &["dem.tif", "missing geokeys", "GTModelTypeGeoKey"]);

    let err = refused(MISSION, &[]);
    has(&err, &["dem.tif", "cannot read"]);
}

#[test]
fn missions_leaving_the_dem_or_over_voids_are_refused() {
    let dem = ("dem.tif", plane(&[]).bytes());
    let far = MISSION.replace("lat = 36.53, lon = -84.27", "lat = 36.53, lon = -84.10");
    let err = refused(&far, std::slice::from_ref(&dem));
    has(&err, &["key `goal`", "dem.tif", "outside the DEM"]);

    let wide = MISSION.replace("margin = 300.0", "margin = 6000.0");
    let err = refused(&wide, std::slice::from_ref(&dem));
    has(&err, &["key `terrain.margin`", "leaves the DEM", "dem.tif"]);

    // Sample (60, 60) is at 36.55 N, 84.30 W: the start.
    let holed = ("dem.tif", plane(&[(60, 60)]).bytes());
    let err = refused(MISSION, &[holed]);
    has(&err, &["key `start`", "dem.tif", "over a void"]);

    // A void between start and goal: the map crosses it.
    let holed = ("dem.tif", plane(&[(80, 70)]).bytes());
    let err = refused(MISSION, &[holed]);
    has(&err, &["leaves the DEM", "void"]);

    let mapped = MISSION.replace("[terrain]", "[map]\nsize_x = 5000.0\n\n[terrain]");
    let err = refused(&mapped, std::slice::from_ref(&dem));
    has(&err, &["key `map`", "leave [map] out"]);

    let local = MISSION.replace(
        "start = { lat = 36.55, lon = -84.30, agl = 30.0 }",
        "start = [10.0, 10.0, 10.0]",
    );
    let err = refused(&local, std::slice::from_ref(&dem));
    has(&err, &["key `start`", "{ lat, lon, agl }"]);
}

#[test]
fn a_bad_obstacle_file_is_refused() {
    let dem = ("dem.tif", plane(&[]).bytes());
    let mission = MISSION.replace(
        "margin = 300.0",
        "margin = 300.0\nobstacles = \"obs.geojson\"",
    );
    let bowtie = br#"{"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "bowtie", "nofly": true},
         "geometry": {"type": "Polygon", "coordinates": [[[-84.29, 36.54], [-84.28, 36.55], [-84.28, 36.54], [-84.29, 36.55], [-84.29, 36.54]]]}}]}"#;
    let err = refused(&mission, &[dem.clone(), ("obs.geojson", bowtie.to_vec())]);
    has(
        &err,
        &["obs.geojson", "feature 0 (\"bowtie\")", "crosses itself"],
    );

    let point = br#"{"type": "FeatureCollection", "features": [
        {"type": "Feature", "properties": {"name": "mast", "height_m": 40, "ref": "agl"},
         "geometry": {"type": "Point", "coordinates": [-84.29, 36.54]}}]}"#;
    let err = refused(&mission, &[dem.clone(), ("obs.geojson", point.to_vec())]);
    has(&err, &["obs.geojson", "radius_m"]);

    let err = refused(&mission, &[dem, ("obs.geojson", b"{\"type\": ".to_vec())]);
    has(&err, &["obs.geojson", "not JSON"]);
}

#[test]
fn dem_command_reads_and_refuses() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = crate::common::dhole()
        .args([
            "dem",
            "missions/dem/jacksboro.tif",
            "--at",
            "36.485,-84.2308333",
        ])
        .current_dir(root)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    assert!(
        text.contains("403 x 344") && text.contains("1076.00 m"),
        "{text}"
    );
    let o = crate::common::dhole()
        .args(["dem", "missions/dem/jacksboro.tif", "--at", "37.0,-84.2"])
        .current_dir(root)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("jacksboro.tif") && err.contains("outside the DEM"),
        "{err}"
    );
}
