//! QGroundControl `.plan` files (JSON), read and written the way
//! QGroundControl's own loader (PlanMasterController / MissionController /
//! SimpleMissionItem / MissionItem) expects them.
//!
//! What that loader insists on, and what the writer therefore always emits:
//! top-level `fileType: "Plan"`, `version: 1`, `groundStation`, and all three
//! of `mission`, `geoFence`, `rallyPoints` (a file without the fence or rally
//! object is refused); `mission.version` 2 with `firmwareType`,
//! `plannedHomePosition` `[lat, lon, alt AMSL]` (home is not an item) and
//! `items`; each `SimpleItem` with `frame`, `command`, `autoContinue`,
//! `doJumpId` and exactly seven `params` where NaN is `null`. Items with a
//! coordinate also carry `AltitudeMode` / `Altitude` / `AMSLAltAboveTerrain`
//! (QGroundControl validates the three together).
//!
//! The reader accepts what QGroundControl writes, including the older item
//! form with a separate `coordinate` array. Fence and rally points are not
//! part of a [`RawMission`]: [`fence`] writes and reads them. Complex items (survey,
//! corridor scan, structure scan) are refused with the item's key: their
//! waypoints exist only inside QGroundControl.
//!
//! A mission of three items, lowered for ArduPilot and written as a .plan:
//!
//! ```
//! use dhole::mission::limits::AltitudeReference;
//! use dhole::mission::lower::lower;
//! use dhole::mission::model::{Anchor, Item, MapPoint, Mission, Position};
//! use dhole::mission::formats::qgc_plan::{read_plan, write_plan, QgcPlanOptions};
//! use dhole::mission::raw::{Firmware, RawHome};
//!
//! let home = RawHome { lat: -35.363262, lon: 149.165237, alt_amsl: 584.0 };
//! let anchor = Anchor::new(home, MapPoint { x: 10.0, y: 10.0, z: 0.5 }).unwrap();
//! let at = |x, y, z, ground| Position::new(MapPoint { x, y, z }, ground);
//! let mission = Mission {
//!     anchor,
//!     items: vec![
//!         Item::Takeoff { at: at(10.0, 10.0, 10.5, 0.5), lift_m: 0.0 },
//!         Item::Waypoint { at: at(90.0, 90.0, 30.0, 0.2), lift_m: 0.0 },
//!         Item::Land { at: at(90.0, 90.0, 0.2, 0.2) },
//!     ],
//!     acceptance_radius: 1.0,
//! };
//! let raw = lower(&mission, Firmware::ArduPilot, AltitudeReference::Relative).unwrap();
//!
//! let mut out = Vec::new();
//! write_plan(&mut out, &raw, &QgcPlanOptions::for_mission(&raw)).unwrap();
//!
//! let plan: serde_json::Value = serde_json::from_slice(&out).unwrap();
//! assert_eq!(plan["fileType"], "Plan");
//! assert_eq!(plan["mission"]["items"].as_array().unwrap().len(), raw.items.len());
//! assert_eq!(plan["mission"]["plannedHomePosition"][0], -35.363262);
//! // And it reads back as the same items.
//! let back = read_plan(std::str::from_utf8(&out).unwrap()).unwrap();
//! assert_eq!(back.items.len(), raw.items.len());
//! ```

pub mod fence;

pub use fence::read_plan_fence;

use crate::mission::fence::raw::{RawFence, RawRally};
use crate::mission::raw::{Firmware, RawHome, RawItem, RawMission};
use crate::mission::{
    check_alt, check_lat_lon, frame_name, frame_supported, normalise_frame, MAX_ITEMS,
};
use serde_json::{json, Map, Value};
use std::io::Write;

/// What is wrong with a .plan text: the JSON position or the key, and why.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum QgcPlanError {
    /// Not valid JSON.
    #[error("line {line}, column {column}: invalid JSON: {reason}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// serde_json's description.
        reason: String,
    },
    /// A key is missing, has the wrong type or an unusable value.
    #[error("key `{key}`: {reason}")]
    Key {
        /// Dotted path of the key, e.g. `mission.items[3].params`.
        key: String,
        /// Why it is refused.
        reason: String,
    },
    /// More items than any autopilot accepts.
    #[error("key `mission.items`: {found} items, more than the {limit} a mission can hold")]
    TooManyItems {
        /// Items in the file.
        found: usize,
        /// The limit.
        limit: usize,
    },
    /// Writing the JSON failed.
    #[error("cannot write .plan: {0}")]
    Write(#[from] serde_json::Error),
}

/// Mission-wide values a .plan carries that a [`RawMission`] does not.
#[derive(Debug, Clone, PartialEq)]
pub struct QgcPlanOptions {
    /// `mission.cruiseSpeed`, m/s (fixed-wing cruise in QGroundControl).
    pub cruise_speed: f64,
    /// `mission.hoverSpeed`, m/s (the multirotor flight speed).
    pub hover_speed: f64,
    /// `groundStation` string.
    pub ground_station: String,
}

impl QgcPlanOptions {
    /// QGroundControl's defaults (15 m/s cruise, 5 m/s hover), with both
    /// speeds taken from the mission's first DO_CHANGE_SPEED if it has one,
    /// so QGroundControl's time estimate matches what the vehicle flies.
    pub fn for_mission(m: &RawMission) -> QgcPlanOptions {
        let speed = m
            .items
            .iter()
            .find(|it| it.command == CMD_DO_CHANGE_SPEED && it.params[1] > 0.0)
            .map(|it| json_f32(it.params[1]).as_f64().unwrap_or(5.0));
        QgcPlanOptions {
            cruise_speed: speed.unwrap_or(15.0),
            hover_speed: speed.unwrap_or(5.0),
            ground_station: "dhole".to_string(),
        }
    }
}

const CMD_DO_CHANGE_SPEED: u16 = 178;

/// Commands whose item has a coordinate and altitude in QGroundControl's
/// sense (it then stores the AltitudeMode triple).
fn specifies_altitude(command: u16) -> bool {
    matches!(command, 16..=19 | 21 | 22 | 31 | 82 | 84 | 85)
}

/// QGroundControl's AltitudeMode for a frame: 1 relative, 2 absolute,
/// 4 terrain frame.
fn altitude_mode(frame: u8) -> Option<u8> {
    match frame {
        3 => Some(1),
        0 => Some(2),
        10 => Some(4),
        _ => None,
    }
}

/// A float as JSON: NaN and infinities as `null` (QGroundControl's
/// convention for "unset"), otherwise the shortest decimal that reads back
/// as the same f32, so 0.1f32 is written `0.1` and not `0.10000000149`.
fn json_f32(v: f32) -> Value {
    if !v.is_finite() {
        return Value::Null;
    }
    let shortest: f64 = v.to_string().parse().unwrap_or(f64::from(v));
    json_f64(shortest)
}

/// Degrees rounded to 1e-9 (0.1 mm): far below any GNSS error, and it
/// keeps files identical across platforms whose trigonometry differs in
/// the last bit.
pub(crate) fn round_deg(v: f64) -> f64 {
    (v * 1e9).round() / 1e9
}

fn json_f64(v: f64) -> Value {
    serde_json::Number::from_f64(v)
        .map(Value::Number)
        .unwrap_or(Value::Null)
}

/// Write a mission as a QGroundControl .plan, with an empty fence and no
/// rally points.
pub fn write_plan(
    w: &mut dyn Write,
    m: &RawMission,
    options: &QgcPlanOptions,
) -> Result<(), QgcPlanError> {
    write_plan_with(w, m, options, &RawFence::default(), &[])
}

/// Write a mission, its fence and its rally points as a QGroundControl .plan.
pub fn write_plan_with(
    w: &mut dyn Write,
    m: &RawMission,
    options: &QgcPlanOptions,
    fence: &RawFence,
    rally: &[RawRally],
) -> Result<(), QgcPlanError> {
    let home = m.home_row();
    let items: Vec<Value> = m
        .items
        .iter()
        .enumerate()
        .map(|(i, it)| {
            let mut obj = Map::new();
            obj.insert("type".into(), json!("SimpleItem"));
            obj.insert("command".into(), json!(it.command));
            obj.insert("frame".into(), json!(it.frame));
            obj.insert("autoContinue".into(), json!(it.autocontinue));
            // doJumpId is the item's sequence number as QGroundControl
            // counts it: home is 0, the first item is 1.
            obj.insert("doJumpId".into(), json!(i + 1));
            let params = vec![
                json_f32(it.params[0]),
                json_f32(it.params[1]),
                json_f32(it.params[2]),
                json_f32(it.params[3]),
                json_f64(round_deg(it.lat)),
                json_f64(round_deg(it.lon)),
                json_f32(it.alt),
            ];
            obj.insert("params".into(), Value::Array(params));
            if let (true, Some(mode)) = (specifies_altitude(it.command), altitude_mode(it.frame)) {
                let amsl = match it.frame {
                    0 => json_f32(it.alt),
                    3 if m.home.is_some() => {
                        let rel = json_f32(it.alt).as_f64().unwrap_or(0.0);
                        // Rounded to the millimetre: an f32 altitude has no more.
                        json_f64(((home.alt_amsl + rel) * 1000.0).round() / 1000.0)
                    }
                    _ => Value::Null,
                };
                obj.insert("AltitudeMode".into(), json!(mode));
                obj.insert("Altitude".into(), json_f32(it.alt));
                obj.insert("AMSLAltAboveTerrain".into(), amsl);
            }
            Value::Object(obj)
        })
        .collect();
    let doc = json!({
        "fileType": "Plan",
        "version": 1,
        "groundStation": options.ground_station,
        "mission": {
            "version": 2,
            "firmwareType": m.firmware.mav_autopilot(),
            "vehicleType": 2,
            "cruiseSpeed": json_f64(options.cruise_speed),
            "hoverSpeed": json_f64(options.hover_speed),
            "plannedHomePosition": [json_f64(round_deg(home.lat)), json_f64(round_deg(home.lon)), json_f64(home.alt_amsl)],
            "items": items,
        },
        "geoFence": fence::fence_json(fence),
        "rallyPoints": fence::rally_json(rally),
    });
    // QGroundControl writes 4-space indented JSON; so do we, so that files
    // diff cleanly against ones saved from QGroundControl.
    let mut ser = serde_json::Serializer::with_formatter(
        &mut *w,
        serde_json::ser::PrettyFormatter::with_indent(b"    "),
    );
    serde::Serialize::serialize(&doc, &mut ser)?;
    w.write_all(b"\n").map_err(serde_json::Error::io)?;
    Ok(())
}

fn key_err(key: impl Into<String>, reason: impl Into<String>) -> QgcPlanError {
    QgcPlanError::Key {
        key: key.into(),
        reason: reason.into(),
    }
}

fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn get<'a>(obj: &'a Map<String, Value>, key: &str, path: &str) -> Result<&'a Value, QgcPlanError> {
    obj.get(key)
        .ok_or_else(|| key_err(join(path, key), "missing"))
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn as_object<'a>(v: &'a Value, key: &str) -> Result<&'a Map<String, Value>, QgcPlanError> {
    v.as_object()
        .ok_or_else(|| key_err(key, format!("expected an object, found {}", type_name(v))))
}

fn as_array<'a>(v: &'a Value, key: &str) -> Result<&'a Vec<Value>, QgcPlanError> {
    v.as_array()
        .ok_or_else(|| key_err(key, format!("expected an array, found {}", type_name(v))))
}

/// A number, or NaN for `null` (QGroundControl's NaN).
fn as_number_or_nan(v: &Value, key: &str) -> Result<f64, QgcPlanError> {
    match v {
        Value::Null => Ok(f64::NAN),
        Value::Number(n) => n
            .as_f64()
            .ok_or_else(|| key_err(key, "number out of range")),
        other => Err(key_err(
            key,
            format!("expected a number or null, found {}", type_name(other)),
        )),
    }
}

fn as_int(v: &Value, key: &str, max: u64) -> Result<u64, QgcPlanError> {
    let n = v
        .as_f64()
        .ok_or_else(|| key_err(key, format!("expected a number, found {}", type_name(v))))?;
    if n.fract() != 0.0 || n < 0.0 || n > max as f64 {
        return Err(key_err(
            key,
            format!("{n} is not a whole number in 0..={max}"),
        ));
    }
    Ok(n as u64)
}

/// Parse a .plan text.
pub fn read_plan(text: &str) -> Result<RawMission, QgcPlanError> {
    let doc: Value = serde_json::from_str(text).map_err(|e| QgcPlanError::Json {
        line: e.line(),
        column: e.column(),
        reason: e.to_string(),
    })?;
    let top = as_object(&doc, "(top level)")?;
    match get(top, "fileType", "")? {
        Value::String(s) if s == "Plan" => {}
        other => {
            return Err(key_err(
                "fileType",
                format!("expected \"Plan\", found {other}"),
            ))
        }
    }
    let mission = as_object(get(top, "mission", "")?, "mission")?;
    let version = as_int(
        get(mission, "version", "mission")?,
        "mission.version",
        u64::MAX,
    )?;
    if version != 2 {
        return Err(key_err(
            "mission.version",
            format!("version {version} is not supported (QGroundControl writes 2; re-save the file there)"),
        ));
    }
    let firmware_n = as_int(
        get(mission, "firmwareType", "mission")?,
        "mission.firmwareType",
        255,
    )?;
    let firmware = Firmware::from_mav_autopilot(firmware_n as u8);

    let home_v = as_array(
        get(mission, "plannedHomePosition", "mission")?,
        "mission.plannedHomePosition",
    )?;
    if home_v.len() != 3 {
        return Err(key_err(
            "mission.plannedHomePosition",
            format!("expected [lat, lon, alt], found {} values", home_v.len()),
        ));
    }
    let hk = "mission.plannedHomePosition";
    let (hlat, hlon) = (
        as_number_or_nan(&home_v[0], hk)?,
        as_number_or_nan(&home_v[1], hk)?,
    );
    let halt = as_number_or_nan(&home_v[2], hk)?;
    // [null, null, x] and [0, 0, x] are "no home"; a home with only some
    // of its numbers is refused rather than completed with zeros.
    let home = if (hlat.is_nan() && hlon.is_nan()) || (hlat == 0.0 && hlon == 0.0) {
        None
    } else {
        check_lat_lon(hlat, hlon).map_err(|r| key_err(hk, r))?;
        let home = RawHome {
            lat: hlat,
            lon: hlon,
            alt_amsl: halt,
        };
        crate::mission::validate::validate_home(&home).map_err(|e| key_err(hk, e.to_string()))?;
        Some(home)
    };

    let items_v = as_array(get(mission, "items", "mission")?, "mission.items")?;
    if items_v.len() > MAX_ITEMS {
        return Err(QgcPlanError::TooManyItems {
            found: items_v.len(),
            limit: MAX_ITEMS,
        });
    }
    let items = items_v
        .iter()
        .enumerate()
        .map(|(i, v)| {
            // Named by key and by item number as `dhole check` gives it.
            read_item(v, &format!("mission.items[{i}]")).map_err(|e| match e {
                QgcPlanError::Key { key, reason } => QgcPlanError::Key {
                    key,
                    reason: format!("item {}: {reason}", i + 1),
                },
                other => other,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RawMission {
        firmware,
        home,
        items,
    })
}

fn read_item(v: &Value, key: &str) -> Result<RawItem, QgcPlanError> {
    let obj = as_object(v, key)?;
    match get(obj, "type", key)? {
        Value::String(s) if s == "SimpleItem" => {}
        Value::String(s) if s == "ComplexItem" => {
            let kind = obj
                .get("complexItemType")
                .and_then(Value::as_str)
                .unwrap_or("unknown");
            return Err(key_err(
                key,
                format!("complex item ({kind}) is not supported: its waypoints exist only inside QGroundControl"),
            ));
        }
        other => {
            return Err(key_err(
                join(key, "type"),
                format!("expected \"SimpleItem\", found {other}"),
            ))
        }
    }
    let command = as_int(
        get(obj, "command", key)?,
        &join(key, "command"),
        u16::MAX as u64,
    )? as u16;
    let raw_frame = as_int(get(obj, "frame", key)?, &join(key, "frame"), 255)? as u8;
    let frame = normalise_frame(raw_frame);
    if !frame_supported(frame) {
        return Err(key_err(
            join(key, "frame"),
            format!(
                "frame {raw_frame} ({}) is not supported",
                frame_name(raw_frame)
            ),
        ));
    }
    let autocontinue = match get(obj, "autoContinue", key)? {
        Value::Bool(b) => *b,
        other => {
            return Err(key_err(
                join(key, "autoContinue"),
                format!("expected a boolean, found {}", type_name(other)),
            ))
        }
    };
    let pk = join(key, "params");
    let params_v = as_array(get(obj, "params", key)?, &pk)?;
    let mut p = [0f64; 7];
    match (params_v.len(), obj.get("coordinate")) {
        (7, _) => {
            for (slot, v) in p.iter_mut().zip(params_v) {
                *slot = as_number_or_nan(v, &pk)?;
            }
        }
        // The older item form: four params and a separate [lat, lon, alt].
        (4, Some(coord)) => {
            let ck = join(key, "coordinate");
            let c = as_array(coord, &ck)?;
            if c.len() != 3 {
                return Err(key_err(
                    ck,
                    format!("expected [lat, lon, alt], found {} values", c.len()),
                ));
            }
            for (slot, v) in p.iter_mut().zip(params_v.iter().chain(c)) {
                *slot = as_number_or_nan(v, &pk)?;
            }
        }
        (n, _) => return Err(key_err(pk, format!("expected 7 values, found {n}"))),
    }
    for (i, v) in p.iter().enumerate().take(4) {
        if v.is_infinite() || (v.is_finite() && v.abs() > f64::from(f32::MAX)) {
            return Err(key_err(
                &pk,
                format!("param{} = {v} does not fit a MAVLink float", i + 1),
            ));
        }
    }
    // Only the unused x/y/z of an item without a position (RTL, DO_*) read
    // null as 0; a position with a null in it is refused.
    let positioned = crate::mission::validate::has_position(command);
    let zero_nan = |v: f64| if v.is_nan() && !positioned { 0.0 } else { v };
    let (lat, lon, alt) = (zero_nan(p[4]), zero_nan(p[5]), zero_nan(p[6]));
    check_lat_lon(lat, lon).map_err(|r| key_err(&pk, r))?;
    check_alt(alt).map_err(|r| key_err(&pk, r))?;
    Ok(RawItem {
        command,
        frame,
        params: [p[0] as f32, p[1] as f32, p[2] as f32, p[3] as f32],
        lat,
        lon,
        alt: alt as f32,
        autocontinue,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file as QGroundControl 4.x saves it (trimmed to two items).
    const QGC: &str = r#"{
    "fileType": "Plan",
    "geoFence": { "circles": [], "polygons": [], "version": 2 },
    "groundStation": "QGroundControl",
    "mission": {
        "cruiseSpeed": 15,
        "firmwareType": 12,
        "globalPlanAltitudeMode": 1,
        "hoverSpeed": 5,
        "items": [
            { "AMSLAltAboveTerrain": null, "Altitude": 50, "AltitudeMode": 1, "autoContinue": true,
              "command": 22, "doJumpId": 1, "frame": 3,
              "params": [0, 0, 0, null, 47.3977419, 8.5455938, 50], "type": "SimpleItem" },
            { "AMSLAltAboveTerrain": null, "Altitude": 50, "AltitudeMode": 1, "autoContinue": true,
              "command": 16, "doJumpId": 2, "frame": 6,
              "params": [0, 0, 0, null, 47.3983, 8.5461, 50], "type": "SimpleItem" },
            { "autoContinue": true, "command": 20, "doJumpId": 3, "frame": 2,
              "params": [0, 0, 0, 0, 0, 0, 0], "type": "SimpleItem" }
        ],
        "plannedHomePosition": [47.3977419, 8.5455938, 487.9],
        "vehicleType": 2,
        "version": 2
    },
    "rallyPoints": { "points": [], "version": 2 },
    "version": 1
}"#;

    #[test]
    fn reads_qgc_file() {
        let m = read_plan(QGC).unwrap();
        assert_eq!(m.firmware, Firmware::Px4);
        assert_eq!(
            m.home,
            Some(RawHome {
                lat: 47.3977419,
                lon: 8.5455938,
                alt_amsl: 487.9
            })
        );
        assert_eq!(m.items.len(), 3);
        assert!(m.items[0].params[3].is_nan());
        assert_eq!(m.items[1].frame, 3, "frame 6 normalises to 3");
        assert_eq!((m.items[2].command, m.items[2].frame), (20, 2));
    }

    #[test]
    fn written_file_has_what_qgc_requires() {
        let m = read_plan(QGC).unwrap();
        let mut out = Vec::new();
        write_plan(&mut out, &m, &QgcPlanOptions::for_mission(&m)).unwrap();
        let v: Value = serde_json::from_slice(&out).unwrap();
        assert_eq!(v["fileType"], "Plan");
        assert_eq!(v["version"], 1);
        assert!(v["groundStation"].is_string());
        assert_eq!(v["geoFence"]["version"], 2);
        assert_eq!(v["rallyPoints"]["version"], 2);
        let mission = &v["mission"];
        assert_eq!(mission["version"], 2);
        assert_eq!(mission["firmwareType"], 12);
        assert_eq!(mission["vehicleType"], 2);
        assert_eq!(mission["plannedHomePosition"].as_array().unwrap().len(), 3);
        let items = mission["items"].as_array().unwrap();
        for (i, it) in items.iter().enumerate() {
            assert_eq!(it["type"], "SimpleItem");
            assert_eq!(it["params"].as_array().unwrap().len(), 7);
            assert_eq!(it["doJumpId"], i + 1);
            assert!(it["autoContinue"].is_boolean());
        }
        assert!(items[0]["params"][3].is_null(), "NaN is written as null");
        assert_eq!(items[0]["AltitudeMode"], 1);
        assert!((items[0]["AMSLAltAboveTerrain"].as_f64().unwrap() - 537.9).abs() < 1e-9);
        assert!(
            items[2].get("AltitudeMode").is_none(),
            "RTL has no altitude"
        );
        let back = read_plan(std::str::from_utf8(&out).unwrap()).unwrap();
        assert_eq!(back.items.len(), 3);
        assert_eq!(back.home, m.home);
    }

    #[test]
    fn short_f32_values_are_written_short() {
        assert_eq!(json_f32(0.1).to_string(), "0.1");
        assert_eq!(json_f32(f32::NAN), Value::Null);
    }

    #[test]
    fn errors_name_the_key() {
        let e = read_plan("{\"fileType\": \"Plan\",\n \"mission\": 3").unwrap_err();
        assert!(matches!(e, QgcPlanError::Json { line: 2, .. }), "{e}");
        let e = read_plan(r#"{"fileType": "Plan"}"#)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "key `mission`: missing");
        let bad = QGC.replace(
            "[0, 0, 0, null, 47.3983, 8.5461, 50]",
            "[0, 0, 0, 47.3983, 8.5461, 50]",
        );
        let e = read_plan(&bad).unwrap_err().to_string();
        assert_eq!(
            e,
            "key `mission.items[1].params`: item 2: expected 7 values, found 6"
        );
        let bad = QGC.replace("\"frame\": 6", "\"frame\": 1");
        let e = read_plan(&bad).unwrap_err().to_string();
        assert!(
            e.contains("mission.items[1].frame") && e.contains("LOCAL_NED"),
            "{e}"
        );
        let bad = QGC.replace("\"firmwareType\": 12", "\"firmwareType\": \"px4\"");
        let e = read_plan(&bad).unwrap_err().to_string();
        assert!(
            e.contains("mission.firmwareType") && e.contains("a string"),
            "{e}"
        );
        let bad = QGC.replace("47.3983", "147.3983");
        let e = read_plan(&bad).unwrap_err().to_string();
        assert!(
            e.contains("items[1].params") && e.contains("latitude 147.3983"),
            "{e}"
        );
    }

    #[test]
    fn complex_items_are_refused_by_key() {
        let bad = QGC.replace(
            r#"{ "autoContinue": true, "command": 20"#,
            r#"{ "type": "ComplexItem", "complexItemType": "survey" }, { "autoContinue": true, "command": 20"#,
        );
        let e = read_plan(&bad).unwrap_err().to_string();
        assert!(
            e.contains("mission.items[2]") && e.contains("survey"),
            "{e}"
        );
    }

    proptest::proptest! {
        /// Whatever a .plan holds, the reader answers Ok or an error naming
        /// a position or key; it never panics.
        #[test]
        fn never_panics_on_mangled_files(cut in 0usize..2200, junk in "[0-9a-z\\[\\]{}:,\" .-]{0,12}") {
            let mut text = QGC.to_string();
            let at = (0..=cut.min(text.len())).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
            text.insert_str(at, &junk);
            if let Err(e) = read_plan(&text) {
                let msg = e.to_string();
                proptest::prop_assert!(msg.starts_with("line ") || msg.starts_with("key "), "{}", msg);
            }
        }
    }

    #[test]
    fn legacy_coordinate_form_reads() {
        let old = QGC.replace(
            r#""params": [0, 0, 0, null, 47.3983, 8.5461, 50]"#,
            r#""coordinate": [47.3983, 8.5461, 50], "params": [0, 0, 0, null]"#,
        );
        let m = read_plan(&old).unwrap();
        assert_eq!(
            (m.items[1].lat, m.items[1].lon, m.items[1].alt),
            (47.3983, 8.5461, 50.0)
        );
    }
}
