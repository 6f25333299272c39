//! The vehicle's side of a download: MISSION_REQUEST_LIST is answered with
//! the list's MISSION_COUNT (with the mission's opaque_id), each
//! MISSION_REQUEST_INT or legacy MISSION_REQUEST with the stored item in the
//! frames and precision the personality hands back. Any request may come at
//! any time; the vehicle keeps no download state.

use super::{listed, Dest, MockVehicle, Outgoing, PeerId, Personality, MISSION};
use crate::link::items::{has_position, normalise_frame};
use crate::link::MavMessage;
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMissionResult, MavMissionType, MISSION_COUNT_DATA,
};

impl MockVehicle {
    /// MISSION_REQUEST_LIST for list `t`: its length in a MISSION_COUNT, or
    /// UNSUPPORTED for a list the vehicle does not keep.
    pub(super) fn on_request_list(
        &mut self,
        out: &mut Vec<Outgoing>,
        peer: PeerId,
        from: (u8, u8),
        t: MavMissionType,
    ) {
        if listed(t) {
            let msg = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count: self.list(t).len() as u16,
                target_system: from.0,
                target_component: from.1,
                mission_type: t,
                opaque_id: if t == MISSION { self.opaque_id } else { 0 },
            });
            self.send(out, Dest::Peer(peer), msg);
        } else {
            self.ack(out, peer, from, MavMissionResult::MAV_MISSION_UNSUPPORTED);
        }
    }

    pub(super) fn on_download_request(
        &mut self,
        out: &mut Vec<Outgoing>,
        peer: PeerId,
        from: (u8, u8),
        seq: u16,
        t: MavMissionType,
    ) {
        if !listed(t) {
            self.ack(out, peer, from, MavMissionResult::MAV_MISSION_UNSUPPORTED);
            return;
        }
        let Some(stored) = self.list(t).get(usize::from(seq)) else {
            self.ack(
                out,
                peer,
                from,
                MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
            );
            return;
        };
        let mut it = stored.clone();
        it.target_system = from.0;
        it.target_component = from.1;
        it.seq = seq;
        it.mission_type = t;
        let plain = normalise_frame(it.frame as u8);
        // Fence and rally items all have a position.
        let positional = t != MISSION || has_position(it.command as u16);
        let frame = match self.cfg.personality {
            Personality::ArduPilot => plain,
            Personality::Px4 if !positional => 2,
            Personality::Px4 => match plain {
                0 => 5,
                3 => 6,
                f => f,
            },
        };
        it.frame = <MavFrame as num_traits::FromPrimitive>::from_u8(frame).unwrap_or(it.frame);
        if self.cfg.personality == Personality::ArduPilot
            && it.command == MavCmd::MAV_CMD_NAV_WAYPOINT
        {
            // ArduPilot does not store a waypoint's pass radius or yaw.
            it.param3 = 0.0;
            it.param4 = 0.0;
        }
        if self.cfg.personality == Personality::Px4 && positional {
            // PX4 keeps degrees as doubles and truncates on the way back,
            // which can cost one unit of 1e-7 degree.
            it.x = (f64::from(it.x) * 1e-7 * 1e7) as i32;
            it.y = (f64::from(it.y) * 1e-7 * 1e7) as i32;
        }
        self.send(out, Dest::Peer(peer), MavMessage::MISSION_ITEM_INT(it));
    }
}
