//! What each personality accepts in an uploaded item: the frames, the
//! coordinate ranges and the parameters ArduPilot and PX4 check, answered
//! with the MAV_MISSION_RESULT they would send.

use super::{MockVehicle, Personality, FENCE};
use crate::link::items::has_position;
use mavlink::dialects::ardupilotmega::{MavMissionResult, MavMissionType, MISSION_ITEM_INT_DATA};

impl MockVehicle {
    /// Fence and rally items, as ArduPilot's MissionItemProtocol_Fence /
    /// _Rally and PX4's mission manager take them: fence commands
    /// 5000-5004 and rally 5100 only, in a global frame; ArduPilot
    /// refuses a polygon of more than 255 vertices and a rally altitude
    /// beyond int16 metres.
    pub(super) fn check_list_item(
        &self,
        t: MavMissionType,
        it: &MISSION_ITEM_INT_DATA,
    ) -> MavMissionResult {
        use MavMissionResult::*;
        let cmd = it.command as u16;
        let wanted = if t == FENCE {
            (5000..=5004).contains(&cmd)
        } else {
            cmd == 5100
        };
        if !wanted {
            return MAV_MISSION_UNSUPPORTED;
        }
        if !matches!(it.frame as u8, 0 | 3 | 5 | 6 | 10 | 11) {
            return MAV_MISSION_UNSUPPORTED_FRAME;
        }
        if it.x.unsigned_abs() > 900_000_000 {
            return MAV_MISSION_INVALID_PARAM5_X;
        }
        if it.y.unsigned_abs() > 1_800_000_000 {
            return MAV_MISSION_INVALID_PARAM6_Y;
        }
        if !it.z.is_finite() {
            return MAV_MISSION_INVALID_PARAM7;
        }
        if self.cfg.personality == Personality::ArduPilot {
            if matches!(cmd, 5001 | 5002) && !(3.0..=255.0).contains(&it.param1) {
                return MAV_MISSION_INVALID_PARAM1;
            }
            if cmd == 5100 && it.z.abs() > f32::from(i16::MAX) {
                return MAV_MISSION_INVALID_PARAM7;
            }
        }
        if matches!(cmd, 5003 | 5004) && (it.param1.is_nan() || it.param1 <= 0.0) {
            return MAV_MISSION_INVALID_PARAM1;
        }
        MAV_MISSION_ACCEPTED
    }

    /// Mission items, as each autopilot checks them: the frames it takes,
    /// coordinates in range and a finite altitude for positional commands,
    /// and on ArduPilot no NaN parameter (param4, the yaw, of a waypoint,
    /// takeoff or landing excepted).
    pub(super) fn check_item(&self, it: &MISSION_ITEM_INT_DATA) -> MavMissionResult {
        use MavMissionResult::*;
        let frame = it.frame as u8;
        let cmd = it.command as u16;
        let positional = has_position(cmd);
        match self.cfg.personality {
            Personality::ArduPilot => {
                if !matches!(frame, 0 | 2 | 3 | 5 | 6 | 10 | 11) {
                    return MAV_MISSION_UNSUPPORTED_FRAME;
                }
            }
            Personality::Px4 => {
                if matches!(frame, 10 | 11) {
                    return MAV_MISSION_UNSUPPORTED_FRAME;
                }
                if positional && !matches!(frame, 0 | 3 | 5 | 6) {
                    return MAV_MISSION_UNSUPPORTED_FRAME;
                }
                if !positional && !matches!(frame, 0 | 2 | 3 | 5 | 6) {
                    return MAV_MISSION_UNSUPPORTED_FRAME;
                }
            }
        }
        if positional {
            if it.x.unsigned_abs() > 900_000_000 {
                return MAV_MISSION_INVALID_PARAM5_X;
            }
            if it.y.unsigned_abs() > 1_800_000_000 {
                return MAV_MISSION_INVALID_PARAM6_Y;
            }
            if !it.z.is_finite() {
                return MAV_MISSION_INVALID_PARAM7;
            }
        }
        let nan_p4_ok = matches!(cmd, 16 | 21 | 22);
        let params = [it.param1, it.param2, it.param3, it.param4];
        for (i, p) in params.iter().enumerate() {
            if p.is_nan()
                && !(i == 3 && nan_p4_ok)
                && self.cfg.personality == Personality::ArduPilot
            {
                return [
                    MAV_MISSION_INVALID_PARAM1,
                    MAV_MISSION_INVALID_PARAM2,
                    MAV_MISSION_INVALID_PARAM3,
                    MAV_MISSION_INVALID_PARAM4,
                ][i];
            }
        }
        MAV_MISSION_ACCEPTED
    }
}
