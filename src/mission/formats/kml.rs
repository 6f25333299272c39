//! KML export for Google Earth: the planned path, the flown legs and each
//! positioned mission item as Placemarks, all with absolute (AMSL)
//! altitudes so that the track floats where the vehicle will fly, not
//! clamped to Google's own terrain.

use crate::frames::Geodetic;
use crate::mission::fence::raw::{RawFence, RawRally};
use crate::mission::formats::geojson::command_name;
use crate::mission::formats::plan_json::WaypointRecord;
use crate::mission::raw::RawHome;
use std::io::{self, Write};

/// Escape text for XML element content.
fn xml(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn coord(lon: f64, lat: f64, alt: f64) -> String {
    format!("{lon:.8},{lat:.8},{alt:.3}")
}

fn line(w: &mut dyn Write, name: &str, coords: &[String]) -> io::Result<()> {
    writeln!(w, "    <Placemark>")?;
    writeln!(w, "      <name>{}</name>", xml(name))?;
    writeln!(w, "      <LineString>")?;
    writeln!(w, "        <altitudeMode>absolute</altitudeMode>")?;
    writeln!(w, "        <coordinates>{}</coordinates>", coords.join(" "))?;
    writeln!(w, "      </LineString>")?;
    writeln!(w, "    </Placemark>")
}

fn point(w: &mut dyn Write, name: &str, description: &str, c: String) -> io::Result<()> {
    writeln!(w, "    <Placemark>")?;
    writeln!(w, "      <name>{}</name>", xml(name))?;
    writeln!(w, "      <description>{}</description>", xml(description))?;
    writeln!(w, "      <Point>")?;
    writeln!(w, "        <altitudeMode>absolute</altitudeMode>")?;
    writeln!(w, "        <coordinates>{c}</coordinates>")?;
    writeln!(w, "      </Point>")?;
    writeln!(w, "    </Placemark>")
}

/// Write the KML document.
pub fn write_kml(
    w: &mut dyn Write,
    name: &str,
    home: RawHome,
    records: &[WaypointRecord],
    path: &[Geodetic],
) -> io::Result<()> {
    write_kml_with(w, name, home, records, path, &RawFence::default(), &[])
}

/// Write the KML document with the fence and rally points.
pub fn write_kml_with(
    w: &mut dyn Write,
    name: &str,
    home: RawHome,
    records: &[WaypointRecord],
    path: &[Geodetic],
    fence: &RawFence,
    rally: &[RawRally],
) -> io::Result<()> {
    writeln!(w, r#"<?xml version="1.0" encoding="UTF-8"?>"#)?;
    writeln!(w, r#"<kml xmlns="http://www.opengis.net/kml/2.2">"#)?;
    writeln!(w, "  <Document>")?;
    writeln!(w, "    <name>{}</name>", xml(name))?;
    let path: Vec<String> = path
        .iter()
        .map(|g| coord(g.lon_deg, g.lat_deg, g.height_m))
        .collect();
    line(w, "path", &path)?;
    let legs: Vec<String> = records
        .iter()
        .filter_map(|r| Some(coord(r.lon?, r.lat?, r.alt_amsl?)))
        .collect();
    line(w, "legs", &legs)?;
    point(
        w,
        "home",
        &format!("home, {:.2} m AMSL", home.alt_amsl),
        coord(home.lon, home.lat, home.alt_amsl),
    )?;
    for r in records {
        let (Some(lat), Some(lon), Some(amsl)) = (r.lat, r.lon, r.alt_amsl) else {
            continue;
        };
        let desc = format!(
            "item {} {}: {:.2} m above home, {:.2} m AMSL, {:.2} m above terrain, lifted {:.2} m",
            r.index,
            command_name(r.command),
            r.alt_rel.unwrap_or(f64::NAN),
            amsl,
            r.alt_terrain.unwrap_or(f64::NAN),
            r.lift_m
        );
        point(
            w,
            &format!("{} {}", r.index, command_name(r.command)),
            &desc,
            coord(lon, lat, amsl),
        )?;
    }
    crate::mission::fence::export::write_kml_placemarks(w, fence, rally, home)?;
    writeln!(w, "  </Document>")?;
    writeln!(w, "</kml>")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absolute_altitudes_and_escaped_names() {
        let home = RawHome {
            lat: -35.0,
            lon: 149.0,
            alt_amsl: 584.0,
        };
        let path = [Geodetic {
            lat_deg: -35.0,
            lon_deg: 149.0,
            height_m: 594.0,
        }];
        let mut out = Vec::new();
        write_kml(&mut out, "a<b>&c", home, &[], &path).unwrap();
        let s = String::from_utf8(out).unwrap();
        assert!(s.contains("<name>a&lt;b&gt;&amp;c</name>"));
        assert!(s.contains("<coordinates>149.00000000,-35.00000000,594.000</coordinates>"));
        assert_eq!(
            s.matches("<altitudeMode>absolute</altitudeMode>").count(),
            3
        );
        assert!(!s.contains("clampToGround"));
    }
}
