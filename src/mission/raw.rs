//! The mission as files and links carry it: MAVLink command and frame
//! numbers, degrees and metres, nothing typed beyond that.
//!
//! This is the meeting point of three layers: the typed mission model
//! (`mission::model`) lowers to it for a given firmware, the file formats
//! (`.plan`, `.waypoints`, `plan.json`) read and write it, and the link layer
//! uploads, downloads and compares it. Home is kept apart from the items: it
//! is never an item here, whatever the firmware; the link layer adds
//! ArduPilot's seq-0 home placeholder itself.

use serde::{Deserialize, Serialize};

/// Autopilot family a mission is written for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Firmware {
    /// ArduPilot (MAV_AUTOPILOT_ARDUPILOTMEGA = 3): home at seq 0.
    ArduPilot,
    /// PX4 (MAV_AUTOPILOT_PX4 = 12): no home item, DO/RTL in MAV_FRAME_MISSION.
    Px4,
    /// Any other MAVLink vehicle: no home item, no firmware quirks.
    Generic,
}

impl Firmware {
    /// The MAV_AUTOPILOT number QGroundControl stores as `firmwareType`.
    pub fn mav_autopilot(self) -> u8 {
        match self {
            Firmware::ArduPilot => 3,
            Firmware::Px4 => 12,
            Firmware::Generic => 0,
        }
    }

    /// Inverse of [`Firmware::mav_autopilot`]; unknown numbers are Generic.
    pub(crate) fn from_mav_autopilot(n: u8) -> Firmware {
        match n {
            3 => Firmware::ArduPilot,
            12 => Firmware::Px4,
            _ => Firmware::Generic,
        }
    }
}

/// A geodetic position on the WGS84 ellipsoid: degrees and metres AMSL.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RawHome {
    /// Latitude, degrees, positive north.
    pub lat: f64,
    /// Longitude, degrees, positive east.
    pub lon: f64,
    /// Altitude above mean sea level, metres.
    pub alt_amsl: f64,
}

/// One mission item with raw MAVLink numbers (MISSION_ITEM_INT semantics).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RawItem {
    /// MAV_CMD number (16 NAV_WAYPOINT, 22 NAV_TAKEOFF, ...).
    pub command: u16,
    /// MAV_FRAME number as stored in files (0 global AMSL, 2 mission,
    /// 3 relative to home, 10 above terrain; _INT forms 5/6/11 are
    /// normalised to 0/3/10 by readers).
    pub frame: u8,
    /// param1..param4; NaN means "unset / use default".
    pub params: [f32; 4],
    /// Latitude, degrees (x / 1e7 of MISSION_ITEM_INT); 0 for items without position.
    pub lat: f64,
    /// Longitude, degrees (y / 1e7 of MISSION_ITEM_INT).
    pub lon: f64,
    /// Altitude in metres in `frame`'s reference (param7 / z).
    pub alt: f32,
    /// Continue to the next item automatically.
    pub autocontinue: bool,
}

/// A whole mission: the items in flight order, without any home item.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RawMission {
    /// Firmware the items are written for.
    pub firmware: Firmware,
    /// Planned home (where the vehicle stands), if known.
    pub home: Option<RawHome>,
    /// Items in flight order; seq 0 here is the first real item.
    pub items: Vec<RawItem>,
}

impl RawMission {
    /// The home a writer puts in row 0 (files) or seq 0 (upload): the
    /// planned home, else all zeros, which the .waypoints and .plan readers
    /// here (and QGroundControl) read back as no home.
    pub(crate) fn home_row(&self) -> RawHome {
        self.home.unwrap_or(RawHome {
            lat: 0.0,
            lon: 0.0,
            alt_amsl: 0.0,
        })
    }
}
