//! Between the raw mission and the MISSION_ITEM_INT messages on the wire.
//!
//! Two autopilot quirks live here and nowhere else: ArduPilot keeps home at
//! seq 0 (we upload a placeholder built from the planned home and take seq 0
//! back as home on download), PX4 and generic vehicles start the mission at
//! seq 0. Positions go out as degrees * 1e7 rounded to the nearest integer.
//! Frames are sent as the file gives them (0/2/3/10): since the 2024 revision
//! of common.xml the _INT frames 5/6/11 are deprecated synonyms in
//! MISSION_ITEM_INT, and both ArduPilot and PX4 accept the plain ones, as
//! QGroundControl sends them. Frames coming back are normalised to 0/2/3/10.

use crate::mission::raw::{Firmware, RawHome, RawItem, RawMission};
use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame, MavMissionType, MISSION_ITEM_INT_DATA};
use num_traits::FromPrimitive;

/// Why a raw mission cannot be put on the wire.
#[derive(Debug, thiserror::Error, PartialEq)]
#[non_exhaustive]
pub enum ItemError {
    /// The command number is not in the ardupilotmega dialect.
    #[error("item {index}: command {command} is not a MAV_CMD known to the ardupilotmega dialect")]
    UnknownCommand {
        /// Index in the mission's items (0 = first real item).
        index: usize,
        /// The offending MAV_CMD number.
        command: u16,
    },
    /// The frame number is not a MAV_FRAME.
    #[error("item {index}: frame {frame} is not a MAV_FRAME")]
    UnknownFrame {
        /// Index in the mission's items.
        index: usize,
        /// The offending MAV_FRAME number.
        frame: u8,
    },
    /// Latitude or longitude is not finite or out of range.
    #[error("item {index}: {field} {value} is outside [-{limit}, {limit}] degrees")]
    Position {
        /// Index in the mission's items (`usize::MAX` for home).
        index: usize,
        /// `lat` or `lon`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// 90 or 180.
        limit: f64,
    },
    /// A MAV_FRAME_MISSION item's param5/param6 does not fit MISSION_ITEM_INT's integer x/y.
    #[error("item {index}: {field} {value} does not fit MISSION_ITEM_INT's 32-bit integer")]
    Param {
        /// Index in the mission's items.
        index: usize,
        /// `param5` or `param6`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The mission has more items than a MISSION_COUNT can announce.
    #[error("mission has {0} items; MAVLink allows at most 65535 including home")]
    TooMany(usize),
}

/// Degrees to MISSION_ITEM_INT's degrees * 1e7, rounded.
pub fn deg_to_e7(deg: f64) -> i32 {
    (deg * 1e7).round() as i32
}

/// MISSION_ITEM_INT's degrees * 1e7 back to degrees.
pub(crate) fn e7_to_deg(e7: i32) -> f64 {
    f64::from(e7) / 1e7
}

/// The _INT frames 5/6/11 as their plain synonyms 0/3/10; others unchanged.
pub(crate) fn normalise_frame(frame: u8) -> u8 {
    match frame {
        5 => 0,
        6 => 3,
        11 => 10,
        f => f,
    }
}

pub(crate) use crate::mission::validate::has_position;

fn check_position(index: usize, lat: f64, lon: f64) -> Result<(), ItemError> {
    for (field, value, limit) in [("lat", lat, 90.0), ("lon", lon, 180.0)] {
        if !value.is_finite() || value.abs() > limit {
            return Err(ItemError::Position {
                index,
                field,
                value,
                limit,
            });
        }
    }
    Ok(())
}

/// The wire items for `mission` on a vehicle running `firmware`, addressed to
/// `target` (system, component). ArduPilot gets a home placeholder at seq 0
/// (the planned home, or 0/0/0 when the mission has none: ArduPilot replaces
/// it with its own home anyway).
pub fn to_wire(
    mission: &RawMission,
    firmware: Firmware,
    target: (u8, u8),
) -> Result<Vec<MISSION_ITEM_INT_DATA>, ItemError> {
    let with_home = firmware == Firmware::ArduPilot;
    let total = mission.items.len() + usize::from(with_home);
    if total > usize::from(u16::MAX) {
        return Err(ItemError::TooMany(total));
    }
    let mut out = Vec::with_capacity(total);
    let base = MISSION_ITEM_INT_DATA {
        target_system: target.0,
        target_component: target.1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        ..Default::default()
    };
    if with_home {
        let home = mission.home_row();
        check_position(usize::MAX, home.lat, home.lon)?;
        out.push(MISSION_ITEM_INT_DATA {
            seq: 0,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL,
            x: deg_to_e7(home.lat),
            y: deg_to_e7(home.lon),
            z: home.alt_amsl as f32,
            autocontinue: 1,
            ..base.clone()
        });
    }
    for (index, item) in mission.items.iter().enumerate() {
        let command = MavCmd::from_u16(item.command).ok_or(ItemError::UnknownCommand {
            index,
            command: item.command,
        })?;
        let frame = MavFrame::from_u8(item.frame).ok_or(ItemError::UnknownFrame {
            index,
            frame: item.frame,
        })?;
        // In MAV_FRAME_MISSION x and y are plain param5/param6, not
        // degrees (QGroundControl sends them unscaled too).
        let (x, y) = if item.frame == MISSION_FRAME {
            (
                plain_param(index, "param5", item.lat)?,
                plain_param(index, "param6", item.lon)?,
            )
        } else {
            check_position(index, item.lat, item.lon)?;
            (deg_to_e7(item.lat), deg_to_e7(item.lon))
        };
        out.push(MISSION_ITEM_INT_DATA {
            seq: out.len() as u16,
            command,
            frame,
            param1: item.params[0],
            param2: item.params[1],
            param3: item.params[2],
            param4: item.params[3],
            x,
            y,
            z: item.alt,
            autocontinue: u8::from(item.autocontinue),
            ..base.clone()
        });
    }
    Ok(out)
}

/// MAV_FRAME_MISSION: items without a place (RTL, DO_*).
const MISSION_FRAME: u8 = 2;

fn plain_param(index: usize, field: &'static str, v: f64) -> Result<i32, ItemError> {
    if v.is_finite() && v.abs() <= f64::from(i32::MAX) {
        Ok(v.round() as i32)
    } else {
        Err(ItemError::Param {
            index,
            field,
            value: v,
        })
    }
}

/// One wire item as a raw item (frame normalised to the plain form).
pub(crate) fn raw_item(w: &MISSION_ITEM_INT_DATA) -> RawItem {
    let (lat, lon) = if w.frame as u8 == MISSION_FRAME {
        (f64::from(w.x), f64::from(w.y))
    } else {
        (e7_to_deg(w.x), e7_to_deg(w.y))
    };
    RawItem {
        command: w.command as u16,
        frame: normalise_frame(w.frame as u8),
        params: [w.param1, w.param2, w.param3, w.param4],
        lat,
        lon,
        alt: w.z,
        autocontinue: w.autocontinue != 0,
    }
}

/// The raw mission a vehicle running `firmware` holds as `items` (seq order).
pub fn from_wire(items: &[MISSION_ITEM_INT_DATA], firmware: Firmware) -> RawMission {
    let (home, rest) = match (firmware, items.split_first()) {
        (Firmware::ArduPilot, Some((h, rest))) => (
            Some(RawHome {
                lat: e7_to_deg(h.x),
                lon: e7_to_deg(h.y),
                alt_amsl: f64::from(h.z),
            }),
            rest,
        ),
        _ => (None, items),
    };
    RawMission {
        firmware,
        home,
        items: rest.iter().map(raw_item).collect(),
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small mission: takeoff, three waypoints with NaN yaw, a speed
    /// change in MAV_FRAME_MISSION, RTL.
    pub fn sample(firmware: Firmware, n_waypoints: usize) -> RawMission {
        let mut items = vec![RawItem {
            command: 22,
            frame: 3,
            params: [0.0, 0.0, 0.0, f32::NAN],
            lat: 47.397_742_1,
            lon: 8.545_594_3,
            alt: 30.0,
            autocontinue: true,
        }];
        for i in 0..n_waypoints {
            items.push(RawItem {
                command: 16,
                frame: if i % 2 == 0 { 3 } else { 0 },
                params: [0.0, 2.0, 0.0, f32::NAN],
                lat: 47.397_742_1 + 0.000_123_456_7 * i as f64,
                lon: 8.545_594_3 - 0.000_098_765_4 * i as f64,
                alt: 30.0 + i as f32 * 1.25,
                autocontinue: true,
            });
        }
        items.push(RawItem {
            command: 178,
            frame: 2,
            params: [1.0, 7.5, -1.0, 0.0],
            lat: 0.0,
            lon: 0.0,
            alt: 0.0,
            autocontinue: true,
        });
        items.push(RawItem {
            command: 20,
            frame: 2,
            params: [0.0; 4],
            lat: 0.0,
            lon: 0.0,
            alt: 0.0,
            autocontinue: true,
        });
        RawMission {
            firmware,
            home: Some(RawHome {
                lat: 47.397_742,
                lon: 8.545_594,
                alt_amsl: 488.0,
            }),
            items,
        }
    }

    #[test]
    fn ardupilot_gets_home_at_seq_0_and_px4_does_not() {
        let m = sample(Firmware::ArduPilot, 3);
        let ap = to_wire(&m, Firmware::ArduPilot, (1, 1)).unwrap();
        assert_eq!(ap.len(), m.items.len() + 1);
        assert_eq!(ap[0].x, 473_977_420);
        assert_eq!(ap[0].z, 488.0);
        assert_eq!(ap[1].command, MavCmd::MAV_CMD_NAV_TAKEOFF);
        assert!(ap.iter().enumerate().all(|(i, w)| usize::from(w.seq) == i));
        let px4 = to_wire(&m, Firmware::Px4, (1, 1)).unwrap();
        assert_eq!(px4.len(), m.items.len());
        assert_eq!(px4[0].command, MavCmd::MAV_CMD_NAV_TAKEOFF);
    }

    #[test]
    fn round_trip_keeps_positions_to_1e7_degrees() {
        for fw in [Firmware::ArduPilot, Firmware::Px4, Firmware::Generic] {
            let m = sample(fw, 5);
            let back = from_wire(&to_wire(&m, fw, (1, 1)).unwrap(), fw);
            assert_eq!(back.items.len(), m.items.len());
            for (a, b) in m.items.iter().zip(&back.items) {
                assert_eq!(a.command, b.command);
                assert_eq!(a.frame, b.frame);
                assert!((a.lat - b.lat).abs() <= 0.5e-7 + 1e-12);
                assert!((a.lon - b.lon).abs() <= 0.5e-7 + 1e-12);
                assert_eq!(a.alt, b.alt);
            }
        }
    }

    #[test]
    fn rounds_rather_than_truncates() {
        assert_eq!(deg_to_e7(47.123_456_78), 471_234_568);
        assert_eq!(deg_to_e7(-47.123_456_78), -471_234_568);
    }

    #[test]
    fn refuses_what_the_dialect_cannot_carry() {
        let mut m = sample(Firmware::Px4, 1);
        m.items[1].command = 60_000;
        assert!(matches!(
            to_wire(&m, Firmware::Px4, (1, 1)),
            Err(ItemError::UnknownCommand {
                index: 1,
                command: 60_000
            })
        ));
        let mut m = sample(Firmware::Px4, 1);
        m.items[0].lat = 91.0;
        assert!(matches!(
            to_wire(&m, Firmware::Px4, (1, 1)),
            Err(ItemError::Position { .. })
        ));
        let mut m = sample(Firmware::Px4, 1);
        m.items[0].frame = 200;
        assert!(matches!(
            to_wire(&m, Firmware::Px4, (1, 1)),
            Err(ItemError::UnknownFrame { .. })
        ));
    }

    #[test]
    fn mission_frame_params_5_and_6_are_sent_unscaled() {
        let mut m = sample(Firmware::Px4, 1);
        let i = m.items.iter().position(|it| it.frame == 2).unwrap();
        m.items[i].lat = 3.0;
        m.items[i].lon = -12.0;
        let w = to_wire(&m, Firmware::Px4, (1, 1)).unwrap();
        assert_eq!((w[i].x, w[i].y), (3, -12));
        let back = from_wire(&w, Firmware::Px4);
        assert_eq!((back.items[i].lat, back.items[i].lon), (3.0, -12.0));
    }

    #[test]
    fn int_frames_come_back_plain() {
        assert_eq!(normalise_frame(5), 0);
        assert_eq!(normalise_frame(6), 3);
        assert_eq!(normalise_frame(11), 10);
        assert_eq!(normalise_frame(2), 2);
    }
}
