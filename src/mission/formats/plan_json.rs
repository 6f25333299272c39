//! The mission part of dhole's `plan.json`: `home`, `firmware` and
//! `waypoints`, the records that let every exported coordinate be
//! traced back to the map point and the lift it came from.
//!
//! `plan.json` as a whole belongs to the planner (`plan::PlanRecord`); this
//! module owns only the keys the mission adds, so that a mission can be read
//! back from a plan.json (for `dhole check`, `dhole export` and upload)
//! without knowing anything else in the file.

use crate::mission::raw::{Firmware, RawHome, RawItem, RawMission};
use crate::mission::{check_lat_lon, frame_name, frame_supported, MAX_ITEMS};
use serde::{Deserialize, Serialize};

/// One mission item as plan.json records it: the raw item plus where it
/// came from in map coordinates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointRecord {
    /// Sequence number as the ground stations show it: 1 for the first
    /// item (home is 0), the same as the .waypoints row and the .plan doJumpId.
    pub index: usize,
    /// MAV_CMD number (read also as a name: "takeoff", "waypoint", "land",
    /// "rtl", "loiter_time", "change_speed", for hand-written files).
    #[serde(deserialize_with = "command_number_or_name")]
    pub command: u16,
    /// MAV_FRAME number of the exported item (0, 2, 3 or 10); 3 (relative
    /// to home) when absent.
    #[serde(default = "relative_frame")]
    pub frame: u8,
    /// param1..param4; `null` is NaN (unset); zeros when absent.
    #[serde(default = "zero_params")]
    pub params: [Option<f32>; 4],
    /// Map point [x east, y north, z up] in metres, if the item has a position.
    pub local: Option<[f64; 3]>,
    /// Latitude, degrees.
    pub lat: Option<f64>,
    /// Longitude, degrees.
    pub lon: Option<f64>,
    /// Altitude above home, metres.
    pub alt_rel: Option<f64>,
    /// Altitude above mean sea level, metres.
    pub alt_amsl: Option<f64>,
    /// Height above the map's terrain below the point, metres.
    #[serde(default)]
    pub alt_terrain: Option<f64>,
    /// How far margin repair raised this waypoint above the spline, metres.
    #[serde(default)]
    pub lift_m: f64,
    /// Continue to the next item automatically.
    #[serde(default = "yes")]
    pub autocontinue: bool,
}

fn yes() -> bool {
    true
}

fn relative_frame() -> u8 {
    3
}

fn zero_params() -> [Option<f32>; 4] {
    [Some(0.0); 4]
}

/// A MAV_CMD given as its number or as one of the names dhole writes.
fn command_number_or_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u16, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Command {
        Number(u16),
        Name(String),
    }
    match Command::deserialize(d)? {
        Command::Number(n) => Ok(n),
        Command::Name(name) => match name.to_ascii_lowercase().as_str() {
            "waypoint" => Ok(16),
            "loiter_time" | "loiter" => Ok(19),
            "rtl" | "return_to_launch" => Ok(20),
            "land" => Ok(21),
            "takeoff" => Ok(22),
            "change_speed" | "do_change_speed" => Ok(178),
            other => Err(serde::de::Error::custom(format!(
                "unknown command {other:?} (use a MAV_CMD number or takeoff, waypoint, land, rtl, loiter_time, change_speed)"
            ))),
        },
    }
}

impl WaypointRecord {
    /// The raw item this record exports as: the altitude is the one that
    /// matches the frame.
    pub fn to_raw(&self) -> Result<RawItem, String> {
        if !frame_supported(self.frame) {
            return Err(format!(
                "frame {} ({}) is not supported",
                self.frame,
                frame_name(self.frame)
            ));
        }
        let alt = match self.frame {
            0 => self.alt_amsl,
            3 => self.alt_rel,
            10 => self.alt_terrain,
            _ => Some(0.0),
        };
        let has_position =
            self.frame != 2 && crate::mission::model::command_has_position(self.command);
        let (lat, lon, alt) = match (self.lat, self.lon, alt) {
            (Some(lat), Some(lon), Some(alt)) => (lat, lon, alt),
            _ if !has_position => (0.0, 0.0, 0.0),
            _ => {
                let need = match self.frame {
                    0 => "alt_amsl",
                    3 => "alt_rel",
                    _ => "alt_terrain",
                };
                return Err(format!("frame {} needs lat, lon and {need}", self.frame));
            }
        };
        check_lat_lon(lat, lon)?;
        if !alt.is_finite() {
            return Err(format!("altitude {alt} is not finite"));
        }
        let p = |v: Option<f32>| v.unwrap_or(f32::NAN);
        Ok(RawItem {
            command: self.command,
            frame: self.frame,
            params: [
                p(self.params[0]),
                p(self.params[1]),
                p(self.params[2]),
                p(self.params[3]),
            ],
            lat,
            lon,
            alt: alt as f32,
            autocontinue: self.autocontinue,
        })
    }
}

/// The mission check as plan.json records it (`mission_check`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CheckSummary {
    /// No rule broken.
    pub passed: bool,
    /// One line per violation, as `dhole check` prints them.
    pub violations: Vec<String>,
    /// Least clearance above terrain / obstacle tops over the legs, metres
    /// (`null` when there is no leg to judge).
    pub min_clearance_m: Option<f64>,
    /// Item whose leg has that clearance.
    pub(crate) min_clearance_item: usize,
    /// Legs judged.
    pub legs: usize,
    /// Largest distance of a leg from the spline, metres.
    pub(crate) max_chord_error_m: f64,
    /// Waypoints cut where the sampled path turned back by more than the
    /// turn limit.
    #[serde(default)]
    pub turnbacks_cut: usize,
    /// Legs flown below cruise speed to keep the climb and descent rates.
    #[serde(default)]
    pub slowed_legs: Vec<SlowedLeg>,
    /// Sum of the repair lifts, metres.
    pub(crate) total_lift_m: f64,
    /// Largest single repair lift, metres.
    pub(crate) max_lift_m: f64,
    /// What repair could not fix.
    pub unresolved: Vec<String>,
    /// Altitude reference of the exported items.
    pub alt_ref: crate::mission::limits::AltitudeReference,
    /// Estimated flight time, takeoff (arming) to landing (disarm),
    /// seconds, at the vehicle's parameters (see `mission::flight_time`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flight_time_s: Option<f64>,
    /// The part of it spent in the final descent and disarm, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub landing_s: Option<f64>,
}

/// A leg flown below cruise speed (`mission_check.slowed_legs`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlowedLeg {
    /// Item number the leg ends at.
    pub item: usize,
    /// Horizontal speed commanded for it, m/s.
    pub speed_mps: f64,
}

/// What is wrong with the mission part of a plan.json.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanJsonError {
    /// Not valid JSON, or a key of the wrong type.
    #[error("line {line}, column {column}: {reason}")]
    Json {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// serde_json's description, naming the key.
        reason: String,
    },
    /// The plan has no mission (written before waypoints existed).
    #[error("key `waypoints`: missing; this plan.json holds no mission (run `dhole plan` again)")]
    NoWaypoints,
    /// A waypoint record is unusable.
    #[error("key `waypoints[{index}]`: {reason}")]
    Waypoint {
        /// 0-based position in the list.
        index: usize,
        /// Why.
        reason: String,
    },
    /// The home position is unusable.
    #[error("key `home`: {reason}")]
    Home {
        /// Why.
        reason: String,
    },
    /// More items than any autopilot accepts.
    #[error("key `waypoints`: {found} items, more than the {limit} a mission can hold")]
    TooManyItems {
        /// Items in the file.
        found: usize,
        /// The limit.
        limit: usize,
    },
}

#[derive(Deserialize)]
struct MissionPart {
    #[serde(default)]
    home: Option<RawHome>,
    #[serde(default)]
    waypoints: Option<Vec<WaypointRecord>>,
    #[serde(default)]
    firmware: Option<Firmware>,
}

/// Read the mission recorded in a plan.json text (`home`, `waypoints`,
/// `firmware`, ArduPilot when absent); other keys are ignored.
pub fn read_plan_json_mission(text: &str) -> Result<RawMission, PlanJsonError> {
    let part: MissionPart = serde_json::from_str(text).map_err(|e| PlanJsonError::Json {
        line: e.line(),
        column: e.column(),
        reason: e.to_string(),
    })?;
    let records = part.waypoints.ok_or(PlanJsonError::NoWaypoints)?;
    if records.len() > MAX_ITEMS {
        return Err(PlanJsonError::TooManyItems {
            found: records.len(),
            limit: MAX_ITEMS,
        });
    }
    if let Some(h) = &part.home {
        check_lat_lon(h.lat, h.lon).map_err(|reason| PlanJsonError::Home { reason })?;
    }
    let items = records
        .iter()
        .enumerate()
        .map(|(index, r)| {
            r.to_raw()
                .map_err(|reason| PlanJsonError::Waypoint { index, reason })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(RawMission {
        firmware: part.firmware.unwrap_or(Firmware::ArduPilot),
        home: part.home,
        items,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const PLAN: &str = r#"{
  "algorithm": "idoa",
  "home": {"lat": -35.363262, "lon": 149.165237, "alt_amsl": 584.0},
  "mission": "paper",
  "firmware": "px4",
  "waypoints": [
    {"index": 1, "command": 22, "frame": 3, "params": [0, 0, 0, null],
     "local": [10, 10, 10], "lat": -35.36317, "lon": 149.16535, "alt_rel": 10, "alt_amsl": 594,
     "alt_terrain": 10, "lift_m": 0},
    {"index": 2, "command": 16, "frame": 0, "params": [0, 0, 0, null],
     "local": [20, 20, 12], "lat": -35.36308, "lon": 149.16546, "alt_rel": 12, "alt_amsl": 596,
     "alt_terrain": 9.5, "lift_m": 0.5},
    {"index": 3, "command": 20, "frame": 2, "params": [0, 0, 0, 0],
     "local": null, "lat": null, "lon": null, "alt_rel": null, "alt_amsl": null}
  ]
}"#;

    #[test]
    fn reads_the_mission_part() {
        let m = read_plan_json_mission(PLAN).unwrap();
        assert_eq!(m.firmware, Firmware::Px4);
        assert_eq!(m.home.unwrap().alt_amsl, 584.0);
        assert_eq!(m.items.len(), 3);
        assert_eq!(m.items[0].alt, 10.0, "frame 3 takes alt_rel");
        assert_eq!(m.items[1].alt, 596.0, "frame 0 takes alt_amsl");
        assert!(m.items[1].params[3].is_nan());
        assert_eq!((m.items[2].lat, m.items[2].alt), (0.0, 0.0));
    }

    #[test]
    fn hand_written_records_with_command_names_read() {
        let text = r#"{"home": {"lat": -35.0, "lon": 149.0, "alt_amsl": 584.0},
            "waypoints": [
              {"index": 0, "command": "takeoff", "local": [0, 0, 10], "lat": -35.0, "lon": 149.0, "alt_rel": 10.0, "alt_amsl": 594.0},
              {"index": 1, "command": "rtl", "local": null}]}"#;
        let m = read_plan_json_mission(text).unwrap();
        assert_eq!(
            (m.items[0].command, m.items[0].frame, m.items[0].alt),
            (22, 3, 10.0)
        );
        assert_eq!(m.items[1].command, 20);
        assert_eq!(m.items[0].params, [0.0; 4], "absent params are zeros");
        let bad = text.replace("\"rtl\"", "\"fly\"");
        let e = read_plan_json_mission(&bad).unwrap_err().to_string();
        assert!(e.contains("unknown command \"fly\""), "{e}");
    }

    #[test]
    fn plan_without_waypoints_says_so() {
        let e = read_plan_json_mission(r#"{"algorithm": "idoa"}"#).unwrap_err();
        assert!(matches!(e, PlanJsonError::NoWaypoints));
        let bad = PLAN.replace(r#""command": 16, "#, "");
        let e = read_plan_json_mission(&bad).unwrap_err();
        assert!(e.to_string().contains("missing field `command`"), "{e}");
        let bad = PLAN.replace(
            r#""frame": 0, "params": [0, 0, 0, null],
     "local": [20, 20, 12], "lat": -35.36308"#,
            r#""frame": 0, "params": [0, 0, 0, null],
     "local": [20, 20, 12], "lat": null"#,
        );
        let e = read_plan_json_mission(&bad).unwrap_err().to_string();
        assert!(e.starts_with("key `waypoints[1]`: frame 0 needs"), "{e}");
    }
}
