//! GeoJSON export (RFC 7946) for GIS tools: the planned path as a 3D
//! LineString, the flown legs as another, and every positioned mission item
//! as a Point carrying its index, command and altitudes.
//!
//! Positions are `[lon, lat, alt]` with the altitude in metres AMSL (RFC
//! 7946 asks for ellipsoidal heights; see `frames` on why the two are
//! treated alike over a mission-sized area). Built with the `geojson`
//! crate's types, so the output is valid GeoJSON by construction.

use crate::frames::Geodetic;
use crate::mission::formats::plan_json::WaypointRecord;
use crate::mission::raw::RawHome;
use geojson::{Feature, FeatureCollection, Geometry, JsonObject, Value};
use serde_json::json;
use std::io::{self, Write};

/// Name of a MAV_CMD for exports and reports.
pub(crate) fn command_name(command: u16) -> String {
    match command {
        16 => "WAYPOINT".into(),
        19 => "LOITER_TIME".into(),
        20 => "RETURN_TO_LAUNCH".into(),
        21 => "LAND".into(),
        22 => "TAKEOFF".into(),
        178 => "DO_CHANGE_SPEED".into(),
        n => format!("MAV_CMD_{n}"),
    }
}

/// A GeoJSON position [lon, lat, alt], rounded to 1e-9 degrees and 1 mm
/// so the file is the same on every platform.
fn position(lon: f64, lat: f64, alt: f64) -> Vec<f64> {
    let r = |v: f64, k: f64| (v * k).round() / k;
    vec![r(lon, 1e9), r(lat, 1e9), r(alt, 1e3)]
}

fn mm(v: Option<f64>) -> Option<f64> {
    v.map(|v| (v * 1e3).round() / 1e3)
}

fn props(pairs: serde_json::Value) -> Option<JsonObject> {
    match pairs {
        serde_json::Value::Object(m) => Some(m),
        _ => None,
    }
}

/// Build the feature collection: `path` (the spline samples), `legs` (the
/// positioned items in flight order), `home`, and one Point per item.
pub fn feature_collection(
    home: RawHome,
    records: &[WaypointRecord],
    path: &[Geodetic],
) -> FeatureCollection {
    let mut features = Vec::new();
    let line: Vec<Vec<f64>> = path
        .iter()
        .map(|g| position(g.lon_deg, g.lat_deg, g.height_m))
        .collect();
    features.push(Feature {
        geometry: Some(Geometry::new(Value::LineString(line))),
        properties: props(json!({"name": "path", "kind": "spline", "altitude": "amsl"})),
        ..Default::default()
    });
    let positioned: Vec<&WaypointRecord> = records
        .iter()
        .filter(|r| r.lat.is_some() && r.lon.is_some())
        .collect();
    let legs: Vec<Vec<f64>> = positioned
        .iter()
        .filter_map(|r| Some(position(r.lon?, r.lat?, r.alt_amsl?)))
        .collect();
    features.push(Feature {
        geometry: Some(Geometry::new(Value::LineString(legs))),
        properties: props(json!({"name": "legs", "kind": "mission", "altitude": "amsl"})),
        ..Default::default()
    });
    features.push(Feature {
        geometry: Some(Geometry::new(Value::Point(position(
            home.lon,
            home.lat,
            home.alt_amsl,
        )))),
        properties: props(json!({"name": "home", "index": 0, "alt_amsl": home.alt_amsl})),
        ..Default::default()
    });
    for r in positioned {
        let (Some(lat), Some(lon), Some(amsl)) = (r.lat, r.lon, r.alt_amsl) else {
            continue;
        };
        features.push(Feature {
            geometry: Some(Geometry::new(Value::Point(position(lon, lat, amsl)))),
            properties: props(json!({
                "name": format!("{} {}", r.index, command_name(r.command)),
                "index": r.index,
                "command": r.command,
                "frame": r.frame,
                "local": r.local.map(|p| p.map(|v| (v * 1e3).round() / 1e3)),
                "alt_rel": mm(r.alt_rel),
                "alt_amsl": mm(r.alt_amsl),
                "alt_terrain": mm(r.alt_terrain),
                "lift_m": mm(Some(r.lift_m)),
            })),
            ..Default::default()
        });
    }
    FeatureCollection {
        bbox: None,
        features,
        foreign_members: None,
    }
}

/// Write the GeoJSON document.
pub fn write_geojson(
    w: &mut dyn Write,
    home: RawHome,
    records: &[WaypointRecord],
    path: &[Geodetic],
) -> io::Result<()> {
    let fc = feature_collection(home, records, path);
    serde_json::to_writer_pretty(&mut *w, &fc).map_err(io::Error::other)?;
    w.write_all(b"\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(index: usize, command: u16, pos: Option<(f64, f64, f64)>) -> WaypointRecord {
        WaypointRecord {
            index,
            command,
            frame: if pos.is_some() { 3 } else { 2 },
            params: [Some(0.0), None, None, None],
            local: pos.map(|_| [1.0, 2.0, 3.0]),
            lat: pos.map(|p| p.0),
            lon: pos.map(|p| p.1),
            alt_rel: pos.map(|p| p.2 - 584.0),
            alt_amsl: pos.map(|p| p.2),
            alt_terrain: pos.map(|_| 10.0),
            lift_m: 0.25,
            autocontinue: true,
        }
    }

    #[test]
    fn points_and_lines_parse_back() {
        let home = RawHome {
            lat: -35.0,
            lon: 149.0,
            alt_amsl: 584.0,
        };
        let recs = [
            rec(1, 22, Some((-35.0, 149.0, 594.0))),
            rec(2, 178, None),
            rec(3, 16, Some((-35.0001, 149.0002, 600.0))),
        ];
        let path = [Geodetic {
            lat_deg: -35.0,
            lon_deg: 149.0,
            height_m: 594.0,
        }];
        let mut out = Vec::new();
        write_geojson(&mut out, home, &recs, &path).unwrap();
        let gj: geojson::GeoJson = std::str::from_utf8(&out).unwrap().parse().unwrap();
        let geojson::GeoJson::FeatureCollection(fc) = gj else {
            panic!("not a collection")
        };
        // path, legs, home, and the two positioned items (no DO_CHANGE_SPEED point).
        assert_eq!(fc.features.len(), 5);
        let wp = &fc.features[4];
        assert_eq!(wp.property("index"), Some(&json!(3)));
        assert_eq!(wp.property("command"), Some(&json!(16)));
        let Some(Geometry {
            value: Value::Point(p),
            ..
        }) = &wp.geometry
        else {
            panic!()
        };
        assert_eq!(p, &vec![149.0002, -35.0001, 600.0]);
        let Some(Geometry {
            value: Value::LineString(l),
            ..
        }) = &fc.features[1].geometry
        else {
            panic!()
        };
        assert_eq!(l.len(), 2);
    }
}
