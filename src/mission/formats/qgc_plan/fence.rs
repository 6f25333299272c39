//! The `geoFence` and `rallyPoints` objects of a QGroundControl `.plan`,
//! written and read as QGroundControl's GeoFenceController,
//! QGCFencePolygon, QGCFenceCircle / QGCMapCircle and RallyPointController
//! do:
//!
//! ```json
//! "geoFence": {
//!     "circles": [ { "circle": { "center": [lat, lon], "radius": r },
//!                    "inclusion": true, "version": 1 } ],
//!     "polygons": [ { "inclusion": false, "polygon": [[lat, lon], ...],
//!                     "version": 1 } ],
//!     "breachReturn": [lat, lon, alt],            (optional)
//!     "version": 2
//! },
//! "rallyPoints": { "points": [[lat, lon, relAlt], ...], "version": 2 }
//! ```
//!
//! QGroundControl ignores a `geoFence` without a version or with version
//! 1 (its pre-2 form), refuses any other version but 2, and requires
//! `version` and `inclusion` on every polygon. Older QGroundControl wrote
//! circles without a `version`; those are read too.

use super::{round_deg, QgcPlanError};
use crate::mission::check_lat_lon;
use crate::mission::fence::raw::{RawCircle, RawFence, RawPolygon, RawRally};
use serde_json::{json, Map, Value};

/// Version of the `geoFence` object QGroundControl writes and reads.
pub(crate) const FENCE_VERSION: u64 = 2;
/// Version of each fence polygon and circle object.
pub(crate) const SHAPE_VERSION: u64 = 1;
/// Version of the `rallyPoints` object.
pub(crate) const RALLY_VERSION: u64 = 2;

fn num(v: f64) -> Value {
    serde_json::Number::from_f64(v)
        .map(Value::Number)
        .unwrap_or(Value::Null)
}

fn lat_lon(p: [f64; 2]) -> Value {
    json!([num(round_deg(p[0])), num(round_deg(p[1]))])
}

/// Metres rounded to the millimetre (what a file needs of a length).
fn mm(v: f64) -> f64 {
    (v * 1000.0).round() / 1000.0
}

/// The `geoFence` object for `fence`.
pub(crate) fn fence_json(fence: &RawFence) -> Value {
    let polygons: Vec<Value> = fence
        .polygons
        .iter()
        .map(|p| {
            json!({
                "inclusion": p.inclusion,
                "polygon": p.vertices.iter().map(|v| lat_lon(*v)).collect::<Vec<_>>(),
                "version": SHAPE_VERSION,
            })
        })
        .collect();
    let circles: Vec<Value> = fence
        .circles
        .iter()
        .map(|c| {
            json!({
                "circle": { "center": lat_lon(c.centre), "radius": num(mm(c.radius_m)) },
                "inclusion": c.inclusion,
                "version": SHAPE_VERSION,
            })
        })
        .collect();
    let mut obj = Map::new();
    obj.insert("circles".into(), Value::Array(circles));
    obj.insert("polygons".into(), Value::Array(polygons));
    if let Some([lat, lon, alt]) = fence.breach_return {
        obj.insert(
            "breachReturn".into(),
            json!([num(round_deg(lat)), num(round_deg(lon)), num(mm(alt))]),
        );
    }
    obj.insert("version".into(), json!(FENCE_VERSION));
    Value::Object(obj)
}

/// The `rallyPoints` object for `points`.
pub(crate) fn rally_json(points: &[RawRally]) -> Value {
    let pts: Vec<Value> = points
        .iter()
        .map(|r| {
            json!([
                num(round_deg(r.lat)),
                num(round_deg(r.lon)),
                num(mm(r.alt_rel))
            ])
        })
        .collect();
    json!({ "points": pts, "version": RALLY_VERSION })
}

fn key_err(key: impl Into<String>, reason: impl Into<String>) -> QgcPlanError {
    QgcPlanError::Key {
        key: key.into(),
        reason: reason.into(),
    }
}

fn field<'a>(
    obj: &'a Map<String, Value>,
    key: &str,
    path: &str,
) -> Result<&'a Value, QgcPlanError> {
    obj.get(key)
        .ok_or_else(|| key_err(format!("{path}.{key}"), "missing"))
}

fn object<'a>(v: &'a Value, key: &str) -> Result<&'a Map<String, Value>, QgcPlanError> {
    v.as_object()
        .ok_or_else(|| key_err(key, "expected an object"))
}

fn array<'a>(v: &'a Value, key: &str) -> Result<&'a Vec<Value>, QgcPlanError> {
    v.as_array()
        .ok_or_else(|| key_err(key, "expected an array"))
}

fn number(v: &Value, key: &str) -> Result<f64, QgcPlanError> {
    v.as_f64()
        .filter(|n| n.is_finite())
        .ok_or_else(|| key_err(key, "expected a number"))
}

fn version(obj: &Map<String, Value>, path: &str, want: u64) -> Result<(), QgcPlanError> {
    let key = format!("{path}.version");
    let v = number(field(obj, "version", path)?, &key)?;
    if v != want as f64 {
        return Err(key_err(
            key,
            format!("version {v} is not supported (QGroundControl writes {want})"),
        ));
    }
    Ok(())
}

/// `[lat, lon]` or `[lat, lon, alt]` (QGroundControl's loadGeoCoordinate):
/// returns lat, lon and the altitude if present.
fn coordinate(
    v: &Value,
    key: &str,
    need_alt: bool,
) -> Result<(f64, f64, Option<f64>), QgcPlanError> {
    let a = array(v, key)?;
    let ok_len = if need_alt {
        a.len() == 3
    } else {
        a.len() == 2 || a.len() == 3
    };
    if !ok_len {
        return Err(key_err(
            key,
            format!(
                "expected [lat, lon{}], found {} values",
                if need_alt { ", alt" } else { "" },
                a.len()
            ),
        ));
    }
    let lat = number(&a[0], key)?;
    let lon = number(&a[1], key)?;
    check_lat_lon(lat, lon).map_err(|r| key_err(key, r))?;
    let alt = a.get(2).map(|v| number(v, key)).transpose()?;
    Ok((lat, lon, alt))
}

fn inclusion(obj: &Map<String, Value>, path: &str) -> Result<bool, QgcPlanError> {
    field(obj, "inclusion", path)?
        .as_bool()
        .ok_or_else(|| key_err(format!("{path}.inclusion"), "expected a boolean"))
}

/// Read the `geoFence` object of a .plan document (`None` when absent).
pub(crate) fn read_fence(v: Option<&Value>) -> Result<RawFence, QgcPlanError> {
    let Some(v) = v else {
        return Ok(RawFence::default());
    };
    let obj = object(v, "geoFence")?;
    // QGroundControl ignores the fence of its version-1 files.
    match obj.get("version").and_then(Value::as_f64) {
        None | Some(1.0) => return Ok(RawFence::default()),
        _ => version(obj, "geoFence", FENCE_VERSION)?,
    }
    let mut fence = RawFence::default();
    for (i, p) in array(field(obj, "polygons", "geoFence")?, "geoFence.polygons")?
        .iter()
        .enumerate()
    {
        let path = format!("geoFence.polygons[{i}]");
        let po = object(p, &path)?;
        version(po, &path, SHAPE_VERSION)?;
        let inclusion = inclusion(po, &path)?;
        let vk = format!("{path}.polygon");
        let vertices = array(field(po, "polygon", &path)?, &vk)?
            .iter()
            .enumerate()
            .map(|(j, c)| coordinate(c, &format!("{vk}[{j}]"), false).map(|(a, b, _)| [a, b]))
            .collect::<Result<Vec<_>, _>>()?;
        fence.polygons.push(RawPolygon {
            inclusion,
            vertices,
        });
    }
    for (i, c) in array(field(obj, "circles", "geoFence")?, "geoFence.circles")?
        .iter()
        .enumerate()
    {
        let path = format!("geoFence.circles[{i}]");
        let co = object(c, &path)?;
        if co.contains_key("version") {
            version(co, &path, SHAPE_VERSION)?;
        }
        let inclusion = inclusion(co, &path)?;
        let ck = format!("{path}.circle");
        let circle = object(field(co, "circle", &path)?, &ck)?;
        let (lat, lon, _) = coordinate(
            field(circle, "center", &ck)?,
            &format!("{ck}.center"),
            false,
        )?;
        let radius_m = number(field(circle, "radius", &ck)?, &format!("{ck}.radius"))?;
        if radius_m <= 0.0 {
            return Err(key_err(
                format!("{ck}.radius"),
                format!("must be > 0, got {radius_m}"),
            ));
        }
        fence.circles.push(RawCircle {
            inclusion,
            centre: [lat, lon],
            radius_m,
        });
    }
    if let Some(b) = obj.get("breachReturn") {
        let (lat, lon, alt) = coordinate(b, "geoFence.breachReturn", true)?;
        fence.breach_return = Some([lat, lon, alt.unwrap_or(0.0)]);
    }
    Ok(fence)
}

/// Read the `rallyPoints` object of a .plan document (none when absent).
pub(crate) fn read_rally(v: Option<&Value>) -> Result<Vec<RawRally>, QgcPlanError> {
    let Some(v) = v else { return Ok(Vec::new()) };
    let obj = object(v, "rallyPoints")?;
    version(obj, "rallyPoints", RALLY_VERSION)?;
    array(field(obj, "points", "rallyPoints")?, "rallyPoints.points")?
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let (lat, lon, alt) = coordinate(p, &format!("rallyPoints.points[{i}]"), true)?;
            Ok(RawRally {
                lat,
                lon,
                alt_rel: alt.unwrap_or(0.0),
            })
        })
        .collect()
}

/// The fence and rally points of a .plan text.
pub fn read_plan_fence(text: &str) -> Result<(RawFence, Vec<RawRally>), QgcPlanError> {
    let doc: Value = serde_json::from_str(text).map_err(|e| QgcPlanError::Json {
        line: e.line(),
        column: e.column(),
        reason: e.to_string(),
    })?;
    let top = object(&doc, "(top level)")?;
    Ok((
        read_fence(top.get("geoFence"))?,
        read_rally(top.get("rallyPoints"))?,
    ))
}
