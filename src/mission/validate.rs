//! The one gate every mission passes before it can reach a vehicle or a
//! verdict: finite numbers, a range per field, the frames and commands
//! dhole supports, and a home that makes sense.
//!
//! It runs on the raw form ([`RawMission`]) because every entry point meets
//! there: the `.plan`, `.waypoints` and plan.json readers, the planner's
//! lowered output, and the items downloaded from a vehicle. A reader that
//! met a NaN (`nan`, `null`) in a position keeps it, so this gate can refuse
//! it by item and field instead of a 0 taking its place: a latitude of 0 is
//! the equator, an altitude of 0 the ground.
//!
//! Items are numbered as ground stations and `dhole check` number them:
//! 1 is the first item, home is 0. Fields are named as in MISSION_ITEM_INT:
//! `command`, `frame`, `param1`..`param4`, `latitude` (x, param5),
//! `longitude` (y, param6), `altitude` (z, param7).

use super::raw::{RawHome, RawItem, RawMission};
use super::MAX_ITEMS;
use std::ops::RangeInclusive;

/// Altitudes an item may give, metres in its own frame (AMSL, above home or
/// above terrain). From below the Dead Sea shore to above any multirotor's
/// ceiling; anything outside is a units or typing error.
pub(crate) const ITEM_ALT_M: RangeInclusive<f64> = -1000.0..=20_000.0;

/// Home altitudes, metres AMSL: the lowest dry land (about -430 m) to above
/// the highest summit (8 849 m).
pub(crate) const HOME_ALT_M: RangeInclusive<f64> = -500.0..=9000.0;

/// Largest magnitude of any param1..param4 (and of param5/param6 of an item
/// without a position). Fits a MAVLink float and a 32-bit integer alike.
pub(crate) const PARAM_LIMIT: f64 = 1.0e7;

/// Home may sit at most this far (metres) below or above the terrain under
/// the start point when the terrain is known: a home that far off is in
/// another datum, or a typing error.
pub(crate) const HOME_TERRAIN_TOLERANCE_M: f64 = 20.0;

/// Why a mission was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ValidationError {
    /// A home field is missing, not finite or out of range.
    #[error("home: {field} {reason}")]
    Home {
        /// `latitude`, `longitude` or `altitude`.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// An item field is not finite, out of range or not supported.
    #[error("item {item} ({}): {field} {reason}", command_name(*.command))]
    Item {
        /// 1-based item number (home is 0).
        item: usize,
        /// The item's MAV_CMD.
        command: u16,
        /// The field, as MISSION_ITEM_INT names it.
        field: &'static str,
        /// Why.
        reason: String,
    },
    /// More items than MISSION_COUNT can carry.
    #[error("{count} items; at most {limit}")]
    TooManyItems {
        /// Items in the mission.
        count: usize,
        /// The limit.
        limit: usize,
    },
}

/// Does this command carry a position in x/y/z? (NAV commands that fly to or
/// act at a place, and DO_SET_HOME.) RTL, DO_CHANGE_SPEED and friends do not.
pub(crate) fn has_position(command: u16) -> bool {
    matches!(command, 16..=19 | 21 | 22 | 31 | 82 | 84 | 85 | 179)
}

/// The MAV_CMDs dhole reads, writes, checks and uploads: the navigation
/// commands a multirotor mission is made of, and the DO/CONDITION commands
/// ground stations put between them. Anything else is refused, because
/// `dhole check` could not say what the vehicle does with it.
pub(crate) const SUPPORTED_COMMANDS: [(u16, &str); 24] = [
    (16, "NAV_WAYPOINT"),
    (17, "NAV_LOITER_UNLIM"),
    (18, "NAV_LOITER_TURNS"),
    (19, "NAV_LOITER_TIME"),
    (20, "NAV_RETURN_TO_LAUNCH"),
    (21, "NAV_LAND"),
    (22, "NAV_TAKEOFF"),
    (31, "NAV_LOITER_TO_ALT"),
    (82, "NAV_SPLINE_WAYPOINT"),
    (84, "NAV_VTOL_TAKEOFF"),
    (85, "NAV_VTOL_LAND"),
    (93, "NAV_DELAY"),
    (112, "CONDITION_DELAY"),
    (113, "CONDITION_CHANGE_ALT"),
    (114, "CONDITION_DISTANCE"),
    (115, "CONDITION_YAW"),
    (177, "DO_JUMP"),
    (178, "DO_CHANGE_SPEED"),
    (179, "DO_SET_HOME"),
    (183, "DO_SET_SERVO"),
    (189, "DO_LAND_START"),
    (201, "DO_SET_ROI"),
    (206, "DO_SET_CAM_TRIGG_DIST"),
    (2000, "IMAGE_START_CAPTURE"),
];

/// The command's short name (`NAV_WAYPOINT`), or `MAV_CMD n`.
pub(crate) fn command_name(command: u16) -> String {
    SUPPORTED_COMMANDS
        .iter()
        .find(|(n, _)| *n == command)
        .map_or_else(|| format!("MAV_CMD {command}"), |(_, s)| s.to_string())
}

/// The frames an item may use (after the _INT forms 5/6/11 are read as
/// 0/3/10): 0 global AMSL, 2 mission (no position), 3 relative to home,
/// 10 above terrain.
fn frame_ok(command: u16, frame: u8) -> Result<(), String> {
    if !matches!(frame, 0 | 2 | 3 | 10) {
        return Err(format!(
            "{frame} ({}) is not supported (use 0, 3 or 10, or 2 for items without a position)",
            super::frame_name(frame)
        ));
    }
    if has_position(command) && frame == 2 {
        return Err(
            "2 (MAV_FRAME_MISSION) gives no place to fly to; a positioned item needs 0, 3 or 10"
                .into(),
        );
    }
    Ok(())
}

/// The range one param of one command must fall in, with what it means;
/// `None` when only the general [`PARAM_LIMIT`] applies. NaN ("unset") is
/// accepted wherever MAVLink allows a default; the firmware rules of
/// `dhole check` say where a firmware does not.
fn param_range(command: u16, k: usize) -> Option<(RangeInclusive<f64>, &'static str)> {
    match (command, k) {
        (16 | 82, 0) => Some((0.0..=3600.0, "hold time, s")),
        (16, 1) => Some((0.0..=1000.0, "acceptance radius, m")),
        (16, 2) => Some((-1000.0..=1000.0, "pass radius, m")),
        (16..=19 | 21 | 22 | 82, 3) => Some((-360.0..=360.0, "yaw, deg")),
        (17..=19 | 31, 2) => Some((-10_000.0..=10_000.0, "loiter radius, m")),
        (18, 0) => Some((0.0..=1000.0, "turns")),
        (19, 0) => Some((0.0..=86_400.0, "loiter time, s")),
        (22, 0) => Some((-90.0..=90.0, "pitch, deg")),
        (93 | 112, 0) => Some((-1.0..=86_400.0, "delay, s")),
        (178, 0) => Some((0.0..=3.0, "speed type")),
        (178, 1) => Some((-2.0..=100.0, "speed, m/s (-1: no change, -2: default)")),
        (178, 2) => Some((-2.0..=100.0, "throttle, %")),
        (177, 0) => Some((0.0..=65_535.0, "item to jump to")),
        (177, 1) => Some((-1.0..=65_535.0, "repeat count")),
        _ => None,
    }
}

/// Check the home position: finite, on the globe, at a plausible altitude.
pub fn validate_home(h: &RawHome) -> Result<(), ValidationError> {
    let bad = |field, reason: String| ValidationError::Home { field, reason };
    check_degrees(h.lat, 90.0).map_err(|r| bad("latitude", r))?;
    check_degrees(h.lon, 180.0).map_err(|r| bad("longitude", r))?;
    in_range(h.alt_amsl, &HOME_ALT_M, "m AMSL").map_err(|r| bad("altitude", r))?;
    Ok(())
}

/// Check home against the terrain height (metres AMSL) under it, when the
/// terrain is known: it must lie within [`HOME_TERRAIN_TOLERANCE_M`].
pub fn validate_home_on_terrain(h: &RawHome, ground_amsl: f64) -> Result<(), ValidationError> {
    validate_home(h)?;
    let off = h.alt_amsl - ground_amsl;
    if !ground_amsl.is_finite() || off.abs() > HOME_TERRAIN_TOLERANCE_M {
        return Err(ValidationError::Home {
            field: "altitude",
            reason: format!(
                "{} m AMSL is {} m from the terrain under it ({} m AMSL); at most {HOME_TERRAIN_TOLERANCE_M} m apart",
                show(h.alt_amsl),
                show(off),
                show(ground_amsl)
            ),
        });
    }
    Ok(())
}

/// Check one item; `index` is its 0-based place in `RawMission::items`.
pub(crate) fn validate_item(index: usize, it: &RawItem) -> Result<(), ValidationError> {
    let bad = |field, reason: String| ValidationError::Item {
        item: index + 1,
        command: it.command,
        field,
        reason,
    };
    if !SUPPORTED_COMMANDS.iter().any(|(n, _)| *n == it.command) {
        return Err(bad(
            "command",
            format!(
                "{} is not a command dhole supports (supported: {})",
                it.command,
                SUPPORTED_COMMANDS
                    .iter()
                    .map(|(n, s)| format!("{n} {s}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    frame_ok(it.command, it.frame).map_err(|r| bad("frame", r))?;
    const PARAMS: [&str; 4] = ["param1", "param2", "param3", "param4"];
    for (k, &p) in it.params.iter().enumerate() {
        let p = f64::from(p);
        if p.is_nan() {
            continue;
        }
        if !p.is_finite() || p.abs() > PARAM_LIMIT {
            return Err(bad(
                PARAMS[k],
                format!("{} is not finite or beyond ±{PARAM_LIMIT:e}", show(p)),
            ));
        }
        if let Some((range, what)) = param_range(it.command, k) {
            if !range.contains(&p) {
                return Err(bad(
                    PARAMS[k],
                    format!(
                        "({what}) {} is outside {}..={}",
                        show(p),
                        range.start(),
                        range.end()
                    ),
                ));
            }
        }
    }
    let alt = f64::from(it.alt);
    if has_position(it.command) {
        check_degrees(it.lat, 90.0).map_err(|r| bad("latitude", r))?;
        check_degrees(it.lon, 180.0).map_err(|r| bad("longitude", r))?;
        in_range(alt, &ITEM_ALT_M, "m").map_err(|r| bad("altitude", r))?;
    } else {
        // x/y/z are plain param5..param7 here; they need only be numbers
        // that fit the message.
        for (field, v) in [
            ("latitude", it.lat),
            ("longitude", it.lon),
            ("altitude", alt),
        ] {
            if !v.is_finite() || v.abs() > PARAM_LIMIT {
                return Err(bad(
                    field,
                    format!("{} is not finite or beyond ±{PARAM_LIMIT:e}", show(v)),
                ));
            }
        }
    }
    Ok(())
}

/// Whether home and every positioned item have numbers (no NaN) in
/// latitude, longitude and altitude: what every reader guarantees of what
/// it accepts (the fuzz targets assert it).
pub fn nan_free_positions(m: &RawMission) -> bool {
    let home = m
        .home
        .is_none_or(|h| !(h.lat.is_nan() || h.lon.is_nan() || h.alt_amsl.is_nan()));
    home && m
        .items
        .iter()
        .filter(|it| has_position(it.command))
        .all(|it| !(it.lat.is_nan() || it.lon.is_nan() || it.alt.is_nan()))
}

/// Check a whole mission: the item count, home (when it has one), every item.
pub fn validate_mission(m: &RawMission) -> Result<(), ValidationError> {
    if m.items.len() > MAX_ITEMS {
        return Err(ValidationError::TooManyItems {
            count: m.items.len(),
            limit: MAX_ITEMS,
        });
    }
    if let Some(h) = &m.home {
        validate_home(h)?;
    }
    m.items
        .iter()
        .enumerate()
        .try_for_each(|(i, it)| validate_item(i, it))
}

/// A number for a message: plain when ordinary, `1e308` style when huge
/// or tiny (Rust's plain form of 1e308 has 309 digits).
pub(crate) fn show(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-3..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn check_degrees(v: f64, limit: f64) -> Result<(), String> {
    if v.is_nan() {
        return Err("is NaN (null or nan in the file); a position needs a number".into());
    }
    if !v.is_finite() || v.abs() > limit {
        return Err(format!("{} is outside -{limit}..={limit} degrees", show(v)));
    }
    Ok(())
}

fn in_range(v: f64, range: &RangeInclusive<f64>, unit: &str) -> Result<(), String> {
    if v.is_nan() {
        return Err("is NaN (null or nan in the file); a position needs a number".into());
    }
    if !range.contains(&v) {
        return Err(format!(
            "{} {unit} is outside {}..={} {unit}",
            show(v),
            range.start(),
            range.end()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::raw::Firmware;

    fn wp(lat: f64, lon: f64, alt: f32) -> RawItem {
        RawItem {
            command: 16,
            frame: 3,
            params: [0.0, 2.0, 0.0, f32::NAN],
            lat,
            lon,
            alt,
            autocontinue: true,
        }
    }

    fn mission(items: Vec<RawItem>) -> RawMission {
        RawMission {
            firmware: Firmware::ArduPilot,
            home: Some(RawHome {
                lat: 47.0,
                lon: 8.0,
                alt_amsl: 488.0,
            }),
            items,
        }
    }

    #[test]
    fn a_plain_mission_passes() {
        let rtl = RawItem {
            command: 20,
            frame: 2,
            params: [0.0; 4],
            lat: 0.0,
            lon: 0.0,
            alt: 0.0,
            autocontinue: true,
        };
        let m = mission(vec![
            RawItem {
                command: 22,
                ..wp(47.0, 8.0, 10.0)
            },
            wp(47.001, 8.0, 20.0),
            rtl,
        ]);
        assert_eq!(validate_mission(&m), Ok(()));
    }

    #[test]
    fn nan_positions_are_named_by_item_and_field() {
        for (it, field) in [
            (wp(f64::NAN, 8.0, 10.0), "latitude"),
            (wp(47.0, f64::NAN, 10.0), "longitude"),
            (wp(47.0, 8.0, f32::NAN), "altitude"),
        ] {
            let m = mission(vec![wp(47.0, 8.0, 10.0), it]);
            let e = validate_mission(&m).unwrap_err();
            assert!(
                matches!(&e, ValidationError::Item { item: 2, field: f, .. } if *f == field),
                "{e}"
            );
            let msg = e.to_string();
            assert!(
                msg.contains("item 2 (NAV_WAYPOINT)") && msg.contains("NaN"),
                "{msg}"
            );
        }
    }

    #[test]
    fn absurd_values_are_refused() {
        let mut far = wp(47.0, 8.0, 10.0);
        far.params[1] = 1e30;
        let mut hold = wp(47.0, 8.0, 10.0);
        hold.params[0] = 1e5;
        let mut inf = wp(47.0, 8.0, 10.0);
        inf.params[2] = f32::INFINITY;
        for (it, field) in [
            (far, "param2"),
            (hold, "param1"),
            (inf, "param3"),
            (wp(47.0, 8.0, 1e30), "altitude"),
            (wp(91.0, 8.0, 10.0), "latitude"),
            (
                RawItem {
                    command: 60_000,
                    ..wp(47.0, 8.0, 10.0)
                },
                "command",
            ),
            (
                RawItem {
                    frame: 2,
                    ..wp(47.0, 8.0, 10.0)
                },
                "frame",
            ),
        ] {
            let e = validate_item(0, &it).unwrap_err();
            assert!(
                matches!(&e, ValidationError::Item { field: f, .. } if *f == field),
                "{field}: {e}"
            );
        }
    }

    #[test]
    fn home_must_be_finite_and_near_the_terrain() {
        for (h, field) in [
            ((f64::NAN, 8.0, 488.0), "latitude"),
            ((47.0, 8.0, f64::NAN), "altitude"),
            ((47.0, 8.0, 1e308), "altitude"),
        ] {
            let home = RawHome {
                lat: h.0,
                lon: h.1,
                alt_amsl: h.2,
            };
            let e = validate_home(&home).unwrap_err();
            assert!(
                matches!(&e, ValidationError::Home { field: f, .. } if *f == field),
                "{e}"
            );
        }
        let home = RawHome {
            lat: 47.0,
            lon: 8.0,
            alt_amsl: 0.0,
        };
        assert!(validate_home(&home).is_ok());
        assert!(validate_home_on_terrain(&home, 488.0).is_err());
        assert!(validate_home_on_terrain(&home, 20.0).is_ok());
    }
}
