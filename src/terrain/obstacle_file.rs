//! Obstacle files: a GeoJSON FeatureCollection (RFC 7946, WGS84 lon/lat)
//! of Polygons and of Points with a radius, each feature an obstacle.
//!
//! Properties of a feature:
//! - `name` (string, optional): used in messages;
//! - `height_m` (number) with `ref` (`"agl"` or `"amsl"`): the top, in
//!   metres above the ground or above mean sea level;
//! - or, with ED-269's names, `upperLimit` (number) with
//!   `upperVerticalReference` (`"AGL"` or `"AMSL"`) and `uom` (`"m"`, the
//!   default, or `"ft"`);
//! - `nofly: true`, or no top at all: a no-fly zone the path must go
//!   around at any altitude;
//! - `radius_m` (number > 0): required for a Point.
//!
//! An AGL top over a footprint is taken as flat at the highest ground under
//! the footprint plus the height, so it is never lower than the obstacle.

use super::obstacles::{Footprint, Obstacle, Top};
use serde_json::Value as Json;
use std::path::{Path, PathBuf};

/// Largest obstacle file read, bytes.
pub(crate) const MAX_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// An obstacle file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub(crate) enum ObstacleFileError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The obstacle file.
        file: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// Not GeoJSON, or not a FeatureCollection.
    #[error("{file}: {reason}")]
    Format {
        /// The obstacle file.
        file: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// One feature is unusable.
    #[error("{file}: feature {index}{name}: {reason}")]
    Feature {
        /// The obstacle file.
        file: PathBuf,
        /// 0-based index in the collection.
        index: usize,
        /// ` ("name")` when the feature has one, else empty.
        name: String,
        /// What is wrong.
        reason: String,
    },
}

/// An obstacle's footprint in WGS84 degrees.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum GeoFootprint {
    /// Outer ring, [lat, lon] per vertex, not closed.
    Polygon(Vec<[f64; 2]>),
    /// A disc around [lat, lon].
    Circle {
        /// Centre [lat, lon], degrees.
        centre: [f64; 2],
        /// Radius, metres.
        radius_m: f64,
    },
}

/// An obstacle's top as the file gives it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum GeoTop {
    /// Metres above the ground.
    Agl(f64),
    /// Metres above mean sea level.
    Amsl(f64),
    /// No top: a no-fly zone.
    NoFly,
}

/// One obstacle as read from the file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct GeoObstacle {
    /// Name for messages.
    pub name: String,
    /// Footprint.
    pub(crate) footprint: GeoFootprint,
    /// Top.
    pub top: GeoTop,
}

/// Read an obstacle file.
pub fn read(path: &Path) -> Result<Vec<GeoObstacle>, ObstacleFileError> {
    use std::io::Read;
    let io = |source| ObstacleFileError::Io {
        file: path.to_path_buf(),
        source,
    };
    let mut text = String::new();
    crate::util::input::open_regular_file(path)
        .map_err(io)?
        .take(MAX_FILE_BYTES + 1)
        .read_to_string(&mut text)
        .map_err(io)?;
    if text.len() as u64 > MAX_FILE_BYTES {
        return Err(ObstacleFileError::Format {
            file: path.to_path_buf(),
            reason: format!("larger than {MAX_FILE_BYTES} bytes"),
        });
    }
    parse(&text, path)
}

/// Parse obstacle-file text; `file` names it in messages.
pub fn parse(text: &str, file: &Path) -> Result<Vec<GeoObstacle>, ObstacleFileError> {
    let format = |reason: String| ObstacleFileError::Format {
        file: file.to_path_buf(),
        reason,
    };
    let doc: Json = serde_json::from_str(text.trim_start_matches('\u{feff}')).map_err(|e| {
        format(format!(
            "line {}, column {}: not JSON: {e}",
            e.line(),
            e.column()
        ))
    })?;
    if doc.get("type").and_then(Json::as_str) != Some("FeatureCollection") {
        return Err(format(
            "not a GeoJSON FeatureCollection (top-level \"type\" must be \"FeatureCollection\")"
                .into(),
        ));
    }
    let features = doc
        .get("features")
        .and_then(Json::as_array)
        .ok_or_else(|| format("the FeatureCollection has no \"features\" array".into()))?;
    let mut out = Vec::new();
    for (index, f) in features.iter().enumerate() {
        let props = f.get("properties").and_then(Json::as_object);
        let name = props
            .and_then(|p| p.get("name"))
            .and_then(Json::as_str)
            .map(str::to_string);
        let bad = |reason: String| ObstacleFileError::Feature {
            file: file.to_path_buf(),
            index,
            name: name
                .as_ref()
                .map(|n| format!(" ({n:?})"))
                .unwrap_or_default(),
            reason,
        };
        let empty = serde_json::Map::new();
        let props = props.unwrap_or(&empty);
        let top = top(props).map_err(&bad)?;
        let geometry = f
            .get("geometry")
            .filter(|g| !g.is_null())
            .ok_or_else(|| bad("no geometry".into()))?;
        let footprints = footprints(geometry, props).map_err(&bad)?;
        for (k, footprint) in footprints.into_iter().enumerate() {
            let base = name.clone().unwrap_or_else(|| format!("feature {index}"));
            out.push(GeoObstacle {
                name: if k == 0 {
                    base
                } else {
                    format!("{base} part {k}")
                },
                footprint,
                top,
            });
        }
    }
    Ok(out)
}

fn number(props: &serde_json::Map<String, Json>, key: &str) -> Result<Option<f64>, String> {
    match props.get(key) {
        None | Some(Json::Null) => Ok(None),
        Some(v) => match v.as_f64() {
            Some(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(format!("property {key:?} must be a number, got {v}")),
        },
    }
}

fn top(props: &serde_json::Map<String, Json>) -> Result<GeoTop, String> {
    let nofly = match props.get("nofly") {
        None | Some(Json::Null) => false,
        Some(Json::Bool(b)) => *b,
        Some(v) => return Err(format!("property \"nofly\" must be true or false, got {v}")),
    };
    let (height, reference, key) = if let Some(h) = number(props, "height_m")? {
        (Some(h), props.get("ref"), "ref")
    } else if let Some(h) = number(props, "upperLimit")? {
        let feet = match props.get("uom").and_then(Json::as_str) {
            None => false,
            Some(u) if u.eq_ignore_ascii_case("m") => false,
            Some(u) if u.eq_ignore_ascii_case("ft") => true,
            Some(u) => {
                return Err(format!(
                    "property \"uom\" must be \"m\" or \"ft\", got {u:?}"
                ))
            }
        };
        (
            Some(if feet { h * 0.3048 } else { h }),
            props.get("upperVerticalReference"),
            "upperVerticalReference",
        )
    } else {
        (None, None, "")
    };
    if nofly {
        return Ok(GeoTop::NoFly);
    }
    let Some(h) = height else {
        return Ok(GeoTop::NoFly);
    };
    match reference.and_then(Json::as_str) {
        Some(r) if r.eq_ignore_ascii_case("agl") => {
            if h <= 0.0 {
                return Err(format!("an AGL top must be above the ground, got {h} m"));
            }
            Ok(GeoTop::Agl(h))
        }
        Some(r) if r.eq_ignore_ascii_case("amsl") => Ok(GeoTop::Amsl(h)),
        Some(r) => Err(format!(
            "property {key:?} must be \"agl\" or \"amsl\", got {r:?}"
        )),
        None => Err(format!(
            "a top height needs property {key:?} (\"agl\" or \"amsl\") to say what it is measured from"
        )),
    }
}

/// [lat, lon] of a GeoJSON position [lon, lat, ...].
fn position(p: &Json) -> Result<[f64; 2], String> {
    let a = p
        .as_array()
        .filter(|a| a.len() >= 2)
        .ok_or_else(|| format!("a position must be [lon, lat], got {p}"))?;
    let (lon, lat) = match (a[0].as_f64(), a[1].as_f64()) {
        (Some(lon), Some(lat)) => (lon, lat),
        _ => return Err(format!("a position must be [lon, lat] numbers, got {p}")),
    };
    if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
        return Err(format!(
            "position [{lon}, {lat}] is not on the earth (lon, lat order)"
        ));
    }
    Ok([lat, lon])
}

fn footprints(
    g: &Json,
    props: &serde_json::Map<String, Json>,
) -> Result<Vec<GeoFootprint>, String> {
    let kind = g.get("type").and_then(Json::as_str).unwrap_or("");
    let coords = g
        .get("coordinates")
        .ok_or_else(|| format!("{kind} geometry has no coordinates"))?;
    match kind {
        "Point" => {
            let centre = position(coords)?;
            let radius_m = number(props, "radius_m")?
                .ok_or("a Point obstacle needs property \"radius_m\" (metres)")?;
            if radius_m <= 0.0 {
                return Err(format!("radius_m must be > 0, got {radius_m}"));
            }
            Ok(vec![GeoFootprint::Circle { centre, radius_m }])
        }
        "Polygon" => Ok(vec![polygon(coords)?]),
        "MultiPolygon" => coords
            .as_array()
            .ok_or("MultiPolygon coordinates must be an array of polygons")?
            .iter()
            .map(polygon)
            .collect(),
        other => Err(format!(
            "geometry type {other:?} is not an obstacle: use Polygon, MultiPolygon or Point with radius_m"
        )),
    }
}

/// The outer ring of a Polygon's coordinates; holes are ignored (the hole
/// is then treated as part of the obstacle, which is the safe side).
fn polygon(coords: &Json) -> Result<GeoFootprint, String> {
    let ring = coords
        .as_array()
        .and_then(|rings| rings.first())
        .and_then(Json::as_array)
        .ok_or("Polygon coordinates must be an array of rings")?;
    let pts = ring.iter().map(position).collect::<Result<Vec<_>, _>>()?;
    if pts.len() < 4 {
        return Err(format!(
            "a Polygon ring needs at least 4 positions (a closed triangle), got {}",
            pts.len()
        ));
    }
    if pts.first() != pts.last() {
        return Err(
            "a Polygon ring must be closed: its last position must repeat the first".into(),
        );
    }
    let mut v = pts[..pts.len() - 1].to_vec();
    v.dedup();
    if v.len() < 3 {
        return Err("a Polygon ring needs at least 3 distinct corners".into());
    }
    if let Some((i, j)) = self_intersection(&v) {
        return Err(format!(
            "the Polygon ring crosses itself (edges {} and {})",
            i + 1,
            j + 1
        ));
    }
    Ok(GeoFootprint::Polygon(v))
}

/// The first two non-adjacent edges of the closed ring that meet, if any (in the
/// plane of lat/lon, which is as good as any projection for this test on
/// obstacle-sized rings).
fn self_intersection(v: &[[f64; 2]]) -> Option<(usize, usize)> {
    let n = v.len();
    let orient = |a: [f64; 2], b: [f64; 2], c: [f64; 2]| {
        let x = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
        if x > 0.0 {
            1
        } else if x < 0.0 {
            -1
        } else {
            0
        }
    };
    let within = |a: [f64; 2], b: [f64; 2], p: [f64; 2]| {
        p[0] >= a[0].min(b[0])
            && p[0] <= a[0].max(b[0])
            && p[1] >= a[1].min(b[1])
            && p[1] <= a[1].max(b[1])
    };
    let meet = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]| {
        let (o1, o2, o3, o4) = (
            orient(a, b, c),
            orient(a, b, d),
            orient(c, d, a),
            orient(c, d, b),
        );
        (o1 != o2 && o3 != o4)
            || (o1 == 0 && within(a, b, c))
            || (o2 == 0 && within(a, b, d))
            || (o3 == 0 && within(c, d, a))
            || (o4 == 0 && within(c, d, b))
    };
    // Only edges that may share a point, in the order of a scan over every
    // pair: a ring of many vertices is checked in about linear time.
    crate::util::plane::near_edge_pairs(v)
        .into_iter()
        .filter(|&(i, j)| !(j == i + 1 || (i == 0 && j == n - 1)))
        .find(|&(i, j)| meet(v[i], v[(i + 1) % n], v[j], v[(j + 1) % n]))
}

/// Whether an obstacle's position looks written in (lat, lon) order: it
/// lies outside `extent` ([lat_min, lat_max, lon_min, lon_max], degrees),
/// and the same numbers read the other way round lie inside it. GeoJSON
/// positions are [lon, lat]; the other order is a common slip that the
/// range checks cannot catch where both numbers are below 90.
pub(crate) fn looks_swapped(o: &GeoObstacle, extent: [f64; 4]) -> bool {
    let [lat_min, lat_max, lon_min, lon_max] = extent;
    let inside = |lat: f64, lon: f64| {
        (lat_min..=lat_max).contains(&lat) && (lon_min..=lon_max).contains(&lon)
    };
    let [lat, lon] = match &o.footprint {
        GeoFootprint::Polygon(v) => match v.first() {
            Some(p) => *p,
            None => return false,
        },
        GeoFootprint::Circle { centre, .. } => *centre,
    };
    !inside(lat, lon) && inside(lon, lat)
}

/// Obstacles in the map frame, and how many were skipped.
///
/// `to_map(lat, lon)` gives the map [x, y] of a ground position;
/// `ground(x, y)` the terrain's map height there (an error text when there
/// is none); `amsl_to_z(x, y, amsl)` the map altitude of an AMSL altitude
/// above (x, y). An AGL top is the highest ground under the footprint
/// (sampled every `step` metres and at every corner) plus the height.
///
/// A footprint wholly outside `area` (map [x, y] from `area[0]` to
/// `area[1]`, the planning area) is skipped: no path planned or checked
/// there can meet it, and data sets covering a whole country are mostly
/// such. One that reaches into the area, even by a corner, is kept whole.
pub fn to_map(
    file: &Path,
    obstacles: &[GeoObstacle],
    to_map: &dyn Fn(f64, f64) -> [f64; 2],
    ground: &dyn Fn(f64, f64) -> Result<f64, String>,
    amsl_to_z: &dyn Fn(f64, f64, f64) -> f64,
    step: f64,
    area: [[f64; 2]; 2],
) -> Result<(Vec<Obstacle>, usize), ObstacleFileError> {
    let mut out = Vec::new();
    let mut skipped = 0;
    for (index, o) in obstacles.iter().enumerate() {
        let bad = |reason: String| ObstacleFileError::Feature {
            file: file.to_path_buf(),
            index,
            name: format!(" ({:?})", o.name),
            reason,
        };
        let footprint = match &o.footprint {
            GeoFootprint::Polygon(v) => {
                Footprint::Polygon(v.iter().map(|p| to_map(p[0], p[1])).collect())
            }
            GeoFootprint::Circle { centre, radius_m } => Footprint::Circle {
                centre: to_map(centre[0], centre[1]),
                radius: *radius_m,
            },
        };
        if !reaches(&footprint, area) {
            skipped += 1;
            continue;
        }
        let anchor = match &footprint {
            Footprint::Polygon(v) => v[0],
            Footprint::Circle { centre, .. } => *centre,
        };
        let top = match o.top {
            GeoTop::NoFly => Top::NoFly,
            GeoTop::Amsl(h) => Top::At(amsl_to_z(anchor[0], anchor[1], h)),
            GeoTop::Agl(h) => {
                let g = highest_ground(&footprint, ground, step).map_err(bad)?;
                Top::At(g + h)
            }
        };
        out.push(Obstacle {
            name: o.name.clone(),
            footprint,
            top,
        });
    }
    Ok((out, skipped))
}

/// Whether feature `o` may reach into `strip`: its footprint's bounding
/// box in the strip's own axes meets the strip. `to_map` is the
/// conversion [`to_map`] is given.
pub(crate) fn reaches_strip(
    o: &GeoObstacle,
    to_map: &dyn Fn(f64, f64) -> [f64; 2],
    strip: &super::strip::Strip,
) -> bool {
    let uv = |p: [f64; 2]| {
        let q = to_map(p[0], p[1]);
        strip.to_uv(q[0], q[1])
    };
    let (lo, hi) = match &o.footprint {
        GeoFootprint::Polygon(v) => v.iter().fold(
            ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
            |(l, h), &p| {
                let (u, w) = uv(p);
                ([l[0].min(u), l[1].min(w)], [h[0].max(u), h[1].max(w)])
            },
        ),
        GeoFootprint::Circle { centre, radius_m } => {
            let (u, w) = uv(*centre);
            ([u - radius_m, w - radius_m], [u + radius_m, w + radius_m])
        }
    };
    hi[0] >= 0.0 && hi[1] >= 0.0 && lo[0] <= strip.size[0] && lo[1] <= strip.size[1]
}

/// Whether the footprint's bounding box meets the box `area` (closed).
fn reaches(f: &Footprint, [lo, hi]: [[f64; 2]; 2]) -> bool {
    let (flo, fhi) = match f {
        Footprint::Polygon(v) => {
            v.iter()
                .fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(l, h), p| {
                    (
                        [l[0].min(p[0]), l[1].min(p[1])],
                        [h[0].max(p[0]), h[1].max(p[1])],
                    )
                })
        }
        Footprint::Circle { centre, radius } => (
            [centre[0] - radius, centre[1] - radius],
            [centre[0] + radius, centre[1] + radius],
        ),
    };
    // NaN compares false everywhere and is kept, for the checks to refuse.
    !(fhi[0] < lo[0] || flo[0] > hi[0] || fhi[1] < lo[1] || flo[1] > hi[1])
}

/// The highest ground over a footprint: at its corners (or centre) and on
/// a lattice of `step` metres over its bounding box.
fn highest_ground(
    f: &Footprint,
    ground: &dyn Fn(f64, f64) -> Result<f64, String>,
    step: f64,
) -> Result<f64, String> {
    let (lo, hi, mut pts) = match f {
        Footprint::Polygon(v) => {
            let lo = v
                .iter()
                .fold([f64::INFINITY; 2], |m, p| [m[0].min(p[0]), m[1].min(p[1])]);
            let hi = v.iter().fold([f64::NEG_INFINITY; 2], |m, p| {
                [m[0].max(p[0]), m[1].max(p[1])]
            });
            (lo, hi, v.clone())
        }
        Footprint::Circle { centre, radius } => (
            [centre[0] - radius, centre[1] - radius],
            [centre[0] + radius, centre[1] + radius],
            vec![*centre],
        ),
    };
    let n = [
        ((hi[0] - lo[0]) / step).ceil().clamp(1.0, 2000.0) as usize,
        ((hi[1] - lo[1]) / step).ceil().clamp(1.0, 2000.0) as usize,
    ];
    for i in 0..=n[0] {
        for j in 0..=n[1] {
            let p = [
                lo[0] + (hi[0] - lo[0]) * i as f64 / n[0] as f64,
                lo[1] + (hi[1] - lo[1]) * j as f64 / n[1] as f64,
            ];
            if f.contains(p) {
                pts.push(p);
            }
        }
    }
    let mut best = f64::NEG_INFINITY;
    for p in pts {
        best = best.max(ground(p[0], p[1])?);
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> &'static Path {
        Path::new("obstacles.geojson")
    }

    fn one(feature: &str) -> Result<Vec<GeoObstacle>, ObstacleFileError> {
        parse(
            &format!(r#"{{"type": "FeatureCollection", "features": [{feature}]}}"#),
            file(),
        )
    }

    #[test]
    fn positions_in_lat_lon_order_are_noticed() {
        let jacksboro = [36.446, 36.733, -84.414, -84.078];
        let mast = |lon: f64, lat: f64| {
            one(&format!(
                r#"{{"type": "Feature", "properties": {{"name": "m", "height_m": 60, "ref": "agl", "radius_m": 15}},
                  "geometry": {{"type": "Point", "coordinates": [{lon}, {lat}]}}}}"#
            ))
            .unwrap()
            .remove(0)
        };
        assert!(!looks_swapped(&mast(-84.2, 36.5), jacksboro));
        assert!(looks_swapped(&mast(36.5, -84.2), jacksboro));
        // Elsewhere either way: not a swap, just another place.
        assert!(!looks_swapped(&mast(10.0, 50.0), jacksboro));
    }

    #[test]
    fn reads_masts_buildings_and_no_fly_zones() {
        let text = r#"{"type": "FeatureCollection", "features": [
          {"type": "Feature", "properties": {"name": "mast", "height_m": 60, "ref": "agl", "radius_m": 15},
           "geometry": {"type": "Point", "coordinates": [-84.2, 36.5]}},
          {"type": "Feature", "properties": {"name": "block", "upperLimit": 1500, "upperVerticalReference": "AMSL", "uom": "ft"},
           "geometry": {"type": "Polygon", "coordinates": [[[-84.3, 36.6], [-84.29, 36.6], [-84.29, 36.61], [-84.3, 36.6]]]}},
          {"type": "Feature", "properties": {"name": "town"},
           "geometry": {"type": "Polygon", "coordinates": [[[-84.3, 36.6], [-84.29, 36.6], [-84.29, 36.61], [-84.3, 36.61], [-84.3, 36.6]]]}},
          {"type": "Feature", "properties": {"name": "range", "height_m": 900, "ref": "amsl", "nofly": true},
           "geometry": {"type": "Polygon", "coordinates": [[[-84.3, 36.6], [-84.29, 36.6], [-84.29, 36.61], [-84.3, 36.6]]]}}
        ]}"#;
        let o = parse(text, file()).unwrap();
        assert_eq!(o.len(), 4);
        assert_eq!(
            o[0].footprint,
            GeoFootprint::Circle {
                centre: [36.5, -84.2],
                radius_m: 15.0
            }
        );
        assert_eq!(o[0].top, GeoTop::Agl(60.0));
        assert!(matches!(o[1].top, GeoTop::Amsl(h) if (h - 457.2).abs() < 1e-9));
        assert_eq!(o[2].top, GeoTop::NoFly);
        assert_eq!(o[3].top, GeoTop::NoFly);
        let GeoFootprint::Polygon(v) = &o[2].footprint else {
            panic!()
        };
        assert_eq!(v.len(), 4);
    }

    #[test]
    fn bad_geometry_is_named_by_feature_and_reason() {
        let cases = [
            (
                r#"{"type": "Feature", "properties": {"name": "m"}, "geometry": {"type": "Point", "coordinates": [1, 2]}}"#,
                "feature 0 (\"m\"): a Point obstacle needs property \"radius_m\"",
            ),
            (
                r#"{"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1]]]}}"#,
                "feature 0: a Polygon ring needs at least 4 positions",
            ),
            (
                r#"{"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 0], [1, 1], [0, 1]]]}}"#,
                "must be closed",
            ),
            (
                r#"{"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [1, 1], [1, 0], [0, 1], [0, 0]]]}}"#,
                "crosses itself",
            ),
            (
                r#"{"type": "Feature", "properties": {}, "geometry": {"type": "LineString", "coordinates": [[0, 0], [1, 1]]}}"#,
                "geometry type \"LineString\" is not an obstacle",
            ),
            (
                r#"{"type": "Feature", "properties": {"radius_m": 5}, "geometry": {"type": "Point", "coordinates": [36.5, -95.0]}}"#,
                "not on the earth (lon, lat order)",
            ),
            (
                r#"{"type": "Feature", "properties": {"height_m": 30, "radius_m": 5}, "geometry": {"type": "Point", "coordinates": [1, 2]}}"#,
                "needs property \"ref\"",
            ),
            (
                r#"{"type": "Feature", "properties": {"height_m": 30, "ref": "wgs84", "radius_m": 5}, "geometry": {"type": "Point", "coordinates": [1, 2]}}"#,
                "must be \"agl\" or \"amsl\"",
            ),
            (
                r#"{"type": "Feature", "properties": {}, "geometry": null}"#,
                "no geometry",
            ),
        ];
        for (feature, want) in cases {
            let e = one(feature).unwrap_err().to_string();
            assert!(e.starts_with("obstacles.geojson: "), "{e}");
            assert!(e.contains(want), "{e}\nwanted: {want}");
        }
        let e = parse("[1, 2", file()).unwrap_err().to_string();
        assert!(e.contains("not JSON"), "{e}");
        let e = parse(r#"{"type": "Feature"}"#, file())
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a GeoJSON FeatureCollection"), "{e}");
    }

    #[test]
    fn agl_tops_stand_on_the_highest_ground_under_the_footprint() {
        let o = one(
            r#"{"type": "Feature", "properties": {"height_m": 10, "ref": "agl"},
                "geometry": {"type": "Polygon", "coordinates": [[[0, 0], [0.001, 0], [0.001, 0.001], [0, 0.001], [0, 0]]]}}"#,
        )
        .unwrap();
        // Map x = 100 000 lon, y = 100 000 lat: a 100 m square; ground
        // rises eastwards 1 m per metre.
        let m = to_map(
            file(),
            &o,
            &|lat, lon| [lon * 1e5, lat * 1e5],
            &|x, _| Ok(x),
            &|_, _, h| h,
            7.0,
            [[-1e9; 2], [1e9; 2]],
        )
        .unwrap()
        .0;
        assert!(
            matches!(m[0].top, Top::At(t) if (t - 110.0).abs() < 1e-6),
            "{:?}",
            m[0].top
        );
        let e = to_map(
            file(),
            &o,
            &|lat, lon| [lon * 1e5, lat * 1e5],
            &|_, _| Err("over a void".into()),
            &|_, _, h| h,
            7.0,
            [[-1e9; 2], [1e9; 2]],
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("over a void"), "{e}");
    }
}
