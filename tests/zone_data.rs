//! Real zone data covers far more than one flight: an obstacle file of
//! 10 000 features, nearly all of them outside the planning area, loads
//! (the outside ones skipped and counted, the ones straddling the edge
//! kept as zones) and plans. The file is generated here.

use crate::common::text;
use serde_json::{json, Value};
use std::path::Path;
use std::time::Instant;

fn missions() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("missions")
}

/// A small closed square ring of `side` degrees at (lat, lon), GeoJSON order.
fn square(lat: f64, lon: f64, side: f64) -> Value {
    json!([[
        [lon, lat],
        [lon + side, lat],
        [lon + side, lat + side],
        [lon, lat + side],
        [lon, lat]
    ]])
}

#[test]
fn ten_thousand_features_most_outside_the_map_load_and_plan() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    #[cfg(unix)]
    std::os::unix::fs::symlink(missions().join("dem"), d.join("dem")).unwrap();
    let mut base: Value = serde_json::from_str(
        &std::fs::read_to_string(missions().join("jacksboro-obstacles.geojson")).unwrap(),
    )
    .unwrap();
    let mut features = base["features"].as_array().unwrap().clone();
    let own = features.len();
    // 9 900 buildings and zones over the country around, outside the map
    // (and the DEM): AGL tops there used to stop the plan.
    for k in 0..9_900 {
        let (lat, lon) = (
            37.0 + (k / 100) as f64 * 0.01,
            -85.0 + (k % 100) as f64 * 0.01,
        );
        let props = if k % 3 == 0 {
            json!({"name": format!("far zone {k}"), "nofly": true})
        } else {
            json!({"name": format!("far building {k}"), "height_m": 20, "ref": "agl"})
        };
        features.push(json!({"type": "Feature", "properties": props,
            "geometry": {"type": "Polygon", "coordinates": square(lat, lon, 0.002)}}));
    }
    // 90 masts in the north-east corner of the start-goal box, more than
    // the strip's half-width (2.2 km here) from the start-goal line: outside
    // the planning area, so skipped too.
    for k in 0..90 {
        let (lat, lon) = (
            36.5505 + (k / 10) as f64 * 0.0006,
            -84.1795 + (k % 10) as f64 * 0.0009,
        );
        features.push(json!({"type": "Feature",
            "properties": {"name": format!("mast {k}"), "height_m": 15, "ref": "agl", "radius_m": 5},
            "geometry": {"type": "Point", "coordinates": [lon, lat]}}));
    }
    // Zones across the map's south edge (the map ends 500 m south of the
    // start, near lat 36.5197): kept.
    let edge = features.len();
    while features.len() < own + 10_000 {
        let k = features.len() - edge;
        features.push(json!({"type": "Feature",
            "properties": {"name": format!("edge zone {k}"), "nofly": true},
            "geometry": {"type": "Polygon", "coordinates": square(36.5180, -84.2300 + k as f64 * 0.004, 0.003)}}));
    }
    let edge_zones = features.len() - edge;
    base["features"] = Value::Array(features);
    std::fs::write(d.join("many.geojson"), serde_json::to_vec(&base).unwrap()).unwrap();
    let text_toml = std::fs::read_to_string(missions().join("jacksboro.toml"))
        .unwrap()
        .replace("jacksboro-obstacles.geojson", "many.geojson")
        + "\n[fence]\n";
    let file = d.join("many.toml");
    std::fs::write(&file, text_toml).unwrap();

    let t = Instant::now();
    let cfg = dhole::config::load(&file).expect("the mission with 10 000 features loads");
    let load_s = t.elapsed().as_secs_f64();
    let warnings: Vec<&String> = cfg.geo.iter().flat_map(|g| &g.warnings).collect();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains(&format!("skipped 9990 of {} obstacles", own + 10_000))),
        "{warnings:?}"
    );
    let fence = cfg.fence().unwrap().expect("a fence");
    let names: Vec<&str> = fence.exclusion.iter().map(|z| z.name.as_str()).collect();
    assert!(names.contains(&"village"), "{names:?}");
    assert_eq!(
        names.iter().filter(|n| n.starts_with("edge zone")).count(),
        edge_zones,
        "{names:?}"
    );
    assert!(!names.iter().any(|n| n.starts_with("far")), "{names:?}");
    // Linear in the file: well under the time of the plan itself.
    assert!(load_s < 10.0, "loading took {load_s} s");

    let out = crate::common::dhole()
        .args(["plan", "many.toml", "--quiet", "--no-render"])
        .current_dir(d)
        .output()
        .unwrap();
    let t = text(&out);
    // The plan runs (exit 0, or 1 for a mission that fails its check),
    // never refused as bad input.
    assert!(matches!(out.status.code(), Some(0 | 1)), "{t}");
    assert!(t.contains("skipped 9990"), "{t}");
}
