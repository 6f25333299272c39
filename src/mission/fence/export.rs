//! The fence and rally points in the GIS exports: GeoJSON features and KML
//! Placemarks beside the path and the mission items.
//!
//! Fence shapes are drawn on the ground at home's altitude (a fence is a
//! vertical column; its footprint is what a map shows). Circles are
//! written as polygons of [`CIRCLE_SEGMENTS`] vertices, with the centre and
//! radius in the properties, since neither GeoJSON nor KML has circles.
//! Rally points carry their altitude AMSL.

use crate::frames::{Enu, Geodetic, LocalFrame};
use crate::mission::fence::raw::{RawFence, RawRally};
use crate::mission::raw::RawHome;
use geojson::{Feature, Geometry, JsonObject, Value};
use serde_json::json;
use std::io::{self, Write};

/// Vertices of the polygon a fence circle is drawn as.
pub(crate) const CIRCLE_SEGMENTS: usize = 72;

fn r9(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

fn r3(v: f64) -> f64 {
    (v * 1e3).round() / 1e3
}

/// A circle of `radius_m` around `centre` ([lat, lon]) as a closed ring of
/// [lat, lon] vertices, on the tangent plane at the centre.
fn circle_ring(centre: [f64; 2], radius_m: f64) -> Vec<[f64; 2]> {
    let Ok(frame) = LocalFrame::new(Geodetic {
        lat_deg: centre[0],
        lon_deg: centre[1],
        height_m: 0.0,
    }) else {
        return vec![centre];
    };
    (0..=CIRCLE_SEGMENTS)
        .map(|i| {
            let a = std::f64::consts::TAU * (i % CIRCLE_SEGMENTS) as f64 / CIRCLE_SEGMENTS as f64;
            let g = frame.to_geodetic(Enu {
                east: radius_m * a.sin(),
                north: radius_m * a.cos(),
                up: 0.0,
            });
            [g.lat_deg, g.lon_deg]
        })
        .collect()
}

/// Every shape of the fence as ([lat, lon] closed ring, inclusion, name,
/// circle centre and radius if it is a circle).
type Ring = (Vec<[f64; 2]>, bool, String, Option<([f64; 2], f64)>);

fn rings(fence: &RawFence) -> Vec<Ring> {
    let mut out: Vec<Ring> = Vec::new();
    for (i, p) in fence.polygons.iter().enumerate() {
        let mut ring = p.vertices.clone();
        if let Some(first) = ring.first().copied() {
            ring.push(first);
        }
        out.push((ring, p.inclusion, format!("fence polygon {i}"), None));
    }
    for (i, c) in fence.circles.iter().enumerate() {
        out.push((
            circle_ring(c.centre, c.radius_m),
            c.inclusion,
            format!("fence circle {i}"),
            Some((c.centre, c.radius_m)),
        ));
    }
    out
}

fn props(v: serde_json::Value) -> Option<JsonObject> {
    match v {
        serde_json::Value::Object(m) => Some(m),
        _ => None,
    }
}

/// GeoJSON features of the fence (Polygons at home's altitude) and the
/// rally points (Points, altitude AMSL).
pub fn features(fence: &RawFence, rally: &[RawRally], home: RawHome) -> Vec<Feature> {
    let mut out = Vec::new();
    for (ring, inclusion, name, circle) in rings(fence) {
        let coords: Vec<Vec<f64>> = ring
            .iter()
            .map(|p| vec![r9(p[1]), r9(p[0]), r3(home.alt_amsl)])
            .collect();
        let mut p = json!({
            "name": name,
            "kind": "fence",
            "fence": if inclusion { "inclusion" } else { "exclusion" },
        });
        if let Some((c, r)) = circle {
            p["center"] = json!([r9(c[1]), r9(c[0])]);
            p["radius_m"] = json!(r3(r));
        }
        out.push(Feature {
            geometry: Some(Geometry::new(Value::Polygon(vec![coords]))),
            properties: props(p),
            ..Default::default()
        });
    }
    for (i, r) in rally.iter().enumerate() {
        let amsl = home.alt_amsl + r.alt_rel;
        out.push(Feature {
            geometry: Some(Geometry::new(Value::Point(vec![
                r9(r.lon),
                r9(r.lat),
                r3(amsl),
            ]))),
            properties: props(json!({
                "name": format!("rally {i}"),
                "kind": "rally",
                "alt_rel": r3(r.alt_rel),
                "alt_amsl": r3(amsl),
            })),
            ..Default::default()
        });
    }
    out
}

fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// KML Placemarks of the fence (Polygons at home's altitude, absolute) and
/// the rally points, to go inside the document's `<Document>`.
pub(crate) fn write_kml_placemarks(
    w: &mut dyn Write,
    fence: &RawFence,
    rally: &[RawRally],
    home: RawHome,
) -> io::Result<()> {
    for (ring, inclusion, name, _) in rings(fence) {
        let coords: Vec<String> = ring
            .iter()
            .map(|p| format!("{:.8},{:.8},{:.3}", p[1], p[0], home.alt_amsl))
            .collect();
        writeln!(w, "    <Placemark>")?;
        writeln!(w, "      <name>{}</name>", xml(&name))?;
        writeln!(
            w,
            "      <description>{} fence</description>",
            if inclusion { "inclusion" } else { "exclusion" }
        )?;
        writeln!(w, "      <Polygon>")?;
        writeln!(w, "        <altitudeMode>absolute</altitudeMode>")?;
        writeln!(w, "        <outerBoundaryIs><LinearRing><coordinates>{}</coordinates></LinearRing></outerBoundaryIs>", coords.join(" "))?;
        writeln!(w, "      </Polygon>")?;
        writeln!(w, "    </Placemark>")?;
    }
    for (i, r) in rally.iter().enumerate() {
        let amsl = home.alt_amsl + r.alt_rel;
        writeln!(w, "    <Placemark>")?;
        writeln!(w, "      <name>rally {i}</name>")?;
        writeln!(
            w,
            "      <description>rally point, {:.2} m above home, {:.2} m AMSL</description>",
            r.alt_rel, amsl
        )?;
        writeln!(w, "      <Point>")?;
        writeln!(w, "        <altitudeMode>absolute</altitudeMode>")?;
        writeln!(
            w,
            "        <coordinates>{:.8},{:.8},{:.3}</coordinates>",
            r.lon, r.lat, amsl
        )?;
        writeln!(w, "      </Point>")?;
        writeln!(w, "    </Placemark>")?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::fence::raw::RawCircle;

    #[test]
    fn circles_are_drawn_closed_at_their_radius() {
        let fence = RawFence {
            circles: vec![RawCircle {
                inclusion: false,
                centre: [-35.0, 149.0],
                radius_m: 50.0,
            }],
            ..Default::default()
        };
        let home = RawHome {
            lat: -35.0,
            lon: 149.0,
            alt_amsl: 500.0,
        };
        let f = features(&fence, &[], home);
        assert_eq!(f.len(), 1);
        let Some(Geometry {
            value: Value::Polygon(rings),
            ..
        }) = &f[0].geometry
        else {
            panic!("polygon expected")
        };
        assert_eq!(rings[0].len(), CIRCLE_SEGMENTS + 1);
        assert_eq!(rings[0].first(), rings[0].last());
        // The first vertex is due north of the centre, 50 m away.
        let north_deg = rings[0][0][1] - (-35.0);
        assert!((north_deg * 111_000.0 - 50.0).abs() < 0.5, "{north_deg}");
        assert_eq!(f[0].properties.as_ref().unwrap()["fence"], "exclusion");
    }
}
