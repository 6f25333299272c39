//! What a firmware keeps of an item it accepts: the item a download of it
//! gives back. Verify compares the vehicle's items with the sent ones put
//! through these rules, so a difference that remains is a real one; the
//! mock autopilot stores by the same rules, so it is no easier than the
//! vehicle it imitates.
//!
//! ArduPilot (AP_Mission's `mavlink_int_to_mission_cmd` and
//! `mission_cmd_to_mavlink_int`, Copter build; checked against ArduCopter
//! 4.7 SITL) keeps each command in a small packed struct and answers
//! every param it does not keep as 0:
//! - positions as the integers of MISSION_ITEM_INT; the altitude as whole
//!   centimetres, truncated towards zero (`z * 100` converted to int32),
//!   sent back as `cm * 0.01` in f32;
//!   frames GLOBAL (MISSION counts as GLOBAL), RELATIVE_ALT or TERRAIN_ALT;
//! - autocontinue is not stored: every item comes back with it set;
//! - NAV_WAYPOINT (16): param1 (hold, whole seconds, uint16) only;
//!   the acceptance radius, pass radius and yaw come back 0;
//! - NAV_TAKEOFF (22): param1 (uint16) only: a NaN yaw comes back 0;
//! - NAV_LAND (21): param1 (uint16), and param4 as a direction, -1 if
//!   it was negative, else 1 (a NaN yaw comes back 1);
//! - NAV_LOITER_TIME (19): param1 (uint16), param3 as -1/1 by its sign,
//!   param4 as 1 if positive, else 0;
//! - NAV_RETURN_TO_LAUNCH (20): no params; its (zero) location as for
//!   any located command, so MAV_FRAME_MISSION comes back GLOBAL;
//! - DO_CHANGE_SPEED (178): param1 as uint8, param2 and param3 as floats;
//!   like every DO/CONDITION command below, no location: x, y, z and the
//!   frame come back 0 (MAV_FRAME_GLOBAL) whatever was sent;
//! - CONDITION_DELAY (112), CONDITION_DISTANCE (114): param1 as a float;
//! - CONDITION_YAW (115): param1 and param2 as floats, param3 as int8,
//!   param4 as uint8;
//! - DO_JUMP (177): param1 and param2 as int16.
//!
//! A command without a rule here is expected back exactly as sent, so an
//! unknown storage quirk shows as a difference, never as a pass.
//!
//! Fence items on ArduPilot (AC_PolyFence_loader, MissionItemProtocol_Fence):
//! vertices, circle centres and the return point as the MISSION_ITEM_INT
//! integers; a vertex keeps its vertex count (param1, uint8), a circle its
//! radius (param1, a float); everything else comes back 0: z (the return
//! point's altitude too), the frame (MAV_FRAME_GLOBAL), the other params
//! and autocontinue.
//!
//! Rally points on ArduPilot (AP_Rally's RallyLocation): the position as
//! the MISSION_ITEM_INT integers, the altitude as int16 metres above home
//! (truncated; `fence_items` sends it rounded already), MAV_FRAME_GLOBAL_RELATIVE_ALT,
//! params and autocontinue 0.
//!
//! PX4 and generic vehicles: kept as sent.

use super::items::{deg_to_e7, e7_to_deg};
use crate::mission::raw::{Firmware, RawItem, RawMission};

/// Which of a vehicle's lists an item belongs to (MAVLink mission_type).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum List {
    /// The mission (mission_type 0).
    Mission,
    /// The geofence (mission_type 1).
    Fence,
    /// The rally points (mission_type 2).
    Rally,
}

/// A float param converted as C converts it to an integer field of
/// `bits` bits: truncated towards zero, wrapped, NaN as 0.
fn int_field(x: f32, bits: u32, signed: bool) -> f32 {
    if x.is_nan() {
        return 0.0;
    }
    let t = x.trunc().clamp(i32::MIN as f32, i32::MAX as f32) as i64;
    let m = 1i64 << bits;
    let mut v = t.rem_euclid(m);
    if signed && v >= m / 2 {
        v -= m;
    }
    v as f32
}

fn u16_field(x: f32) -> f32 {
    int_field(x, 16, false)
}

/// Whole centimetres, truncated towards zero, as ArduPilot's Location keeps
/// them, and back to metres as it sends them (`cm * 0.01f`, which is not
/// always the f32 nearest to `cm / 100`).
fn centimetres(z: f32) -> f32 {
    if !z.is_finite() {
        return z;
    }
    ((z * 100.0) as i32) as f32 * 0.01
}

fn integer_position(item: &mut RawItem) {
    item.lat = e7_to_deg(deg_to_e7(item.lat));
    item.lon = e7_to_deg(deg_to_e7(item.lon));
}

fn ardupilot_mission_item(item: &RawItem) -> RawItem {
    let mut out = *item;
    let p = item.params;
    let params = match item.command {
        16 => Some([u16_field(p[0]), 0.0, 0.0, 0.0]),
        19 => Some([
            u16_field(p[0]),
            0.0,
            if p[2] < 0.0 { -1.0 } else { 1.0 },
            if p[3] > 0.0 { 1.0 } else { 0.0 },
        ]),
        20 => Some([0.0; 4]),
        21 => Some([
            u16_field(p[0]),
            0.0,
            0.0,
            if p[3] <= -f32::EPSILON { -1.0 } else { 1.0 },
        ]),
        22 => Some([u16_field(p[0]), 0.0, 0.0, 0.0]),
        112 | 114 => Some([p[0], 0.0, 0.0, 0.0]),
        115 => Some([
            p[0],
            p[1],
            int_field(p[2], 8, true),
            int_field(p[3], 8, false),
        ]),
        177 => Some([
            int_field(p[0], 16, true),
            int_field(p[1], 16, true),
            0.0,
            0.0,
        ]),
        178 => Some([int_field(p[0], 8, false), p[1], p[2], 0.0]),
        _ => None,
    };
    let Some(params) = params else {
        return out;
    };
    out.params = params;
    out.autocontinue = true;
    // RTL keeps a (zero) location too.
    if super::items::has_position(item.command) || item.command == 20 {
        integer_position(&mut out);
        out.alt = centimetres(item.alt);
        if out.frame == 2 {
            out.frame = 0;
        }
    } else if matches!(item.command, 112..=115 | 177 | 178) {
        // A DO/CONDITION command keeps no location: x, y, z and the frame
        // come back 0 (MAV_FRAME_GLOBAL).
        out.frame = 0;
        out.lat = 0.0;
        out.lon = 0.0;
        out.alt = 0.0;
    }
    out
}

fn ardupilot_fence_item(item: &RawItem) -> RawItem {
    let mut out = *item;
    integer_position(&mut out);
    // The loader's download leaves autocontinue, like z and frame, 0.
    out.autocontinue = false;
    out.params = match item.command {
        5001 | 5002 => [int_field(item.params[0], 8, false), 0.0, 0.0, 0.0],
        5003 | 5004 => [item.params[0], 0.0, 0.0, 0.0],
        5000 => [0.0; 4],
        _ => return *item,
    };
    out.alt = 0.0;
    out.frame = 0;
    out
}

fn ardupilot_rally_item(item: &RawItem) -> RawItem {
    if item.command != 5100 {
        return *item;
    }
    let mut out = *item;
    integer_position(&mut out);
    out.params = [0.0; 4];
    out.alt = item.alt.trunc();
    out.frame = 3;
    out.autocontinue = false;
    out
}

/// The item `firmware` gives back after storing `item` in `list`.
pub(crate) fn stored_item(firmware: Firmware, list: List, item: &RawItem) -> RawItem {
    match (firmware, list) {
        (Firmware::ArduPilot, List::Mission) => ardupilot_mission_item(item),
        (Firmware::ArduPilot, List::Fence) => ardupilot_fence_item(item),
        (Firmware::ArduPilot, List::Rally) => ardupilot_rally_item(item),
        _ => *item,
    }
}

/// The mission its own firmware gives back after storing it (home as sent:
/// ArduPilot replaces it, and verify does not compare it).
pub fn stored_mission(mission: &RawMission) -> RawMission {
    RawMission {
        firmware: mission.firmware,
        home: mission.home,
        items: mission
            .items
            .iter()
            .map(|it| stored_item(mission.firmware, List::Mission, it))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item(command: u16, params: [f32; 4], alt: f32) -> RawItem {
        RawItem {
            command,
            frame: 3,
            params,
            lat: -35.363_262_04,
            lon: 149.165_237_06,
            alt,
            autocontinue: true,
        }
    }

    #[test]
    fn ardupilot_keeps_what_its_structs_hold() {
        let ap = |it: &RawItem| stored_item(Firmware::ArduPilot, List::Mission, it);
        let t = ap(&item(22, [0.0, 0.0, 0.0, f32::NAN], 25.0));
        assert_eq!(t.params, [0.0; 4]);
        let w = ap(&item(16, [2.7, 1.0, 3.0, f32::NAN], 54.989));
        assert_eq!(w.params, [2.0, 0.0, 0.0, 0.0]);
        assert!((w.alt - 54.98).abs() < 1e-5, "{}", w.alt);
        assert_eq!(w.lat, -35.363_262);
        let l = ap(&item(21, [0.0, 0.0, 0.0, f32::NAN], 0.0));
        assert_eq!(l.params[3], 1.0);
        let l = ap(&item(21, [0.0, 0.0, 0.0, -90.0], 0.0));
        assert_eq!(l.params[3], -1.0);
        let s = ap(&item(178, [1.0, 9.1, -1.0, 7.0], 0.0));
        assert_eq!(s.params, [1.0, 9.1, -1.0, 0.0]);
        // An unknown command is expected back as sent.
        let u = item(31, [1.0, 2.0, 3.0, 4.0], 10.0);
        assert_eq!(ap(&u), u);
        // PX4 keeps everything.
        let w = item(16, [2.7, 1.0, 3.0, f32::NAN], 54.989);
        let px4 = stored_item(Firmware::Px4, List::Mission, &w);
        assert_eq!(px4.params[1], 1.0);
        assert!(px4.params[3].is_nan());
    }

    #[test]
    fn integer_fields_truncate_and_wrap_as_c_does() {
        assert_eq!(u16_field(2.9), 2.0);
        assert_eq!(u16_field(f32::NAN), 0.0);
        assert_eq!(u16_field(-1.0), 65535.0);
        assert_eq!(int_field(-1.0, 8, true), -1.0);
        assert_eq!(int_field(300.0, 8, false), 44.0);
        assert_eq!(centimetres(-3.019), -301.0 * 0.01);
    }
}
