//! The vehicle's side of an upload: MISSION_COUNT opens it (or is refused:
//! a list the vehicle does not keep, no room, another ground station
//! mid-transfer), each item is checked ([`super::checks`]) and stored as the
//! personality stores it, the next one requested until the last, then the
//! ACK. ArduPilot overwrites its mission as items arrive; PX4 and both
//! personalities' fence and rally lists are replaced only when the upload
//! completes.

use super::{listed, Dest, Finished, MockVehicle, Outgoing, PeerId, Personality, Receiving};
use super::{FENCE, MISSION, RALLY};
use crate::link::items::{has_position, normalise_frame, raw_item};
use crate::link::storage::{stored_item, List};
use crate::link::MavMessage;
use crate::mission::raw::Firmware;
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMissionResult, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
    MISSION_REQUEST_INT_DATA,
};
use num_traits::FromPrimitive;
// MISSION_REQUEST is deprecated in common.xml, but ArduPilot still sends it.
#[allow(deprecated)]
use mavlink::dialects::ardupilotmega::MISSION_REQUEST_DATA;
use std::time::Duration;

fn opaque_id_of(items: &[MISSION_ITEM_INT_DATA]) -> u32 {
    if items.is_empty() {
        return 0;
    }
    // FNV-1a over the fields a vehicle stores: a cheap stand-in for the
    // checksum ArduPilot and PX4 report.
    let mut h: u32 = 0x811c_9dc5;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= u32::from(*b);
            h = h.wrapping_mul(0x0100_0193);
        }
    };
    for it in items {
        eat(&(it.command as u16).to_le_bytes());
        eat(&[it.frame as u8, it.autocontinue]);
        for p in [it.param1, it.param2, it.param3, it.param4, it.z] {
            eat(&p.to_bits().to_le_bytes());
        }
        eat(&it.x.to_le_bytes());
        eat(&it.y.to_le_bytes());
    }
    h.max(1)
}

impl MockVehicle {
    #[allow(deprecated)] // ArduPilot's legacy MISSION_REQUEST
    pub(super) fn request(&mut self, out: &mut Vec<Outgoing>, now: Duration) {
        let Some(r) = self.receiving.as_mut() else {
            return;
        };
        r.last_request = now;
        let (peer, gcs, seq, t) = (r.peer, r.gcs, r.items.len() as u16, r.mission_type);
        let msg = match self.cfg.personality {
            Personality::ArduPilot => MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: gcs.0,
                target_component: gcs.1,
                mission_type: t,
            }),
            Personality::Px4 => MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: gcs.0,
                target_component: gcs.1,
                mission_type: t,
            }),
        };
        self.send(out, Dest::Peer(peer), msg);
    }

    pub(super) fn on_count(
        &mut self,
        out: &mut Vec<Outgoing>,
        now: Duration,
        peer: PeerId,
        from: (u8, u8),
        m: &MISSION_COUNT_DATA,
    ) {
        if !listed(m.mission_type) {
            self.ack(out, peer, from, MavMissionResult::MAV_MISSION_UNSUPPORTED);
            return;
        }
        // PX4's dataman holds at most 64 fence items and 32 rally points.
        let room = match (self.cfg.personality, m.mission_type) {
            (Personality::Px4, FENCE) => 64,
            (Personality::Px4, RALLY) => 32,
            _ => u16::MAX,
        };
        if m.count > room || (m.count > 0 && now < self.cfg.no_space_until) {
            self.ack(out, peer, from, MavMissionResult::MAV_MISSION_NO_SPACE);
            return;
        }
        if let Some(r) = &self.receiving {
            if r.peer != peer || r.gcs != from {
                // Another ground station is mid-upload.
                self.stats.denied += 1;
                let result = match self.cfg.personality {
                    Personality::ArduPilot => MavMissionResult::MAV_MISSION_DENIED,
                    Personality::Px4 => MavMissionResult::MAV_MISSION_ERROR,
                };
                self.ack(out, peer, from, result);
                return;
            }
        }
        self.finished = None;
        if m.count == 0 {
            self.receiving = None;
            match m.mission_type {
                FENCE => self.fence.clear(),
                RALLY => self.rally.clear(),
                _ => self.clear_store(),
            }
            self.changed = true;
            self.ack(out, peer, from, MavMissionResult::MAV_MISSION_ACCEPTED);
            return;
        }
        if self.cfg.personality == Personality::ArduPilot && m.mission_type == MISSION {
            // ArduPilot truncates at once: the upload is not atomic. (Its
            // fence and rally lists are replaced when complete.)
            self.store.truncate(usize::from(m.count));
            self.changed = true;
        }
        self.receiving = Some(Receiving {
            mission_type: m.mission_type,
            peer,
            gcs: from,
            count: m.count,
            items: Vec::new(),
            last_heard: now,
            last_request: now,
        });
        self.request(out, now);
    }

    pub(super) fn on_item(
        &mut self,
        out: &mut Vec<Outgoing>,
        now: Duration,
        peer: PeerId,
        from: (u8, u8),
        m: &MISSION_ITEM_INT_DATA,
    ) {
        if !listed(m.mission_type) {
            return;
        }
        if self
            .receiving
            .as_ref()
            .is_some_and(|r| r.mission_type != m.mission_type)
        {
            // An item of another list mid-transfer: not this upload's.
            return;
        }
        let ours = self
            .receiving
            .as_ref()
            .map(|r| r.peer == peer && r.gcs == from);
        match (ours, self.cfg.personality) {
            (Some(true), _) => {}
            // Another ground station's item mid-transfer.
            (Some(false), Personality::ArduPilot) => {
                self.ack(out, peer, from, MavMissionResult::MAV_MISSION_DENIED);
                return;
            }
            // ArduPilot answers any item outside a transfer with ERROR, the
            // repeated last item of a completed upload too (its ACK was lost).
            (None, Personality::ArduPilot) => {
                self.ack(out, peer, from, MavMissionResult::MAV_MISSION_ERROR);
                return;
            }
            (Some(false), Personality::Px4) => return,
            // PX4 repeats the verdict for a repeated last item.
            (None, Personality::Px4) => {
                if let Some(f) = self.finished.clone() {
                    if f.peer == peer && f.gcs == from && f.last_seq == m.seq {
                        self.ack(out, peer, from, f.ack);
                    }
                }
                return;
            }
        }
        let Some(r) = self.receiving.as_mut() else {
            return;
        };
        r.last_heard = now;
        let expected = r.items.len() as u16;
        if m.seq != expected {
            if self.cfg.personality == Personality::ArduPilot {
                self.ack(
                    out,
                    peer,
                    from,
                    MavMissionResult::MAV_MISSION_INVALID_SEQUENCE,
                );
            }
            // PX4 ignores the stray item and re-requests on its timer.
            return;
        }
        let verdict = match self.cfg.reject {
            Some((seq, result)) if seq == m.seq => result,
            _ if m.mission_type == MISSION => self.check_item(m),
            _ => self.check_list_item(m.mission_type, m),
        };
        if verdict != MavMissionResult::MAV_MISSION_ACCEPTED {
            self.receiving = None;
            self.stats.uploads_failed += 1;
            self.ack(out, peer, from, verdict);
            return;
        }
        let mut item = m.clone();
        item.current = 0;
        let t = m.mission_type;
        if self.cfg.personality == Personality::ArduPilot && !(t == MISSION && item.seq == 0) {
            // ArduPilot keeps what its storage holds (seq 0 is its home).
            let list = match t {
                FENCE => List::Fence,
                RALLY => List::Rally,
                _ => List::Mission,
            };
            let kept = stored_item(Firmware::ArduPilot, list, &raw_item(&item));
            [item.param1, item.param2, item.param3, item.param4] = kept.params;
            item.z = kept.alt;
            item.autocontinue = u8::from(kept.autocontinue);
            if !has_position(item.command as u16) && kept.lat == 0.0 && kept.lon == 0.0 {
                (item.x, item.y) = (0, 0);
            }
            if kept.frame != normalise_frame(item.frame as u8) {
                if let Some(f) = MavFrame::from_u8(kept.frame) {
                    item.frame = f;
                }
            }
        }
        if let Some((k, v)) = self.cfg.alter_param {
            if item.command == MavCmd::MAV_CMD_NAV_WAYPOINT {
                match k {
                    0 => item.param1 = v,
                    1 => item.param2 = v,
                    2 => item.param3 = v,
                    _ => item.param4 = v,
                }
            }
        }
        let Some(r) = self.receiving.as_mut() else {
            return;
        };
        r.items.push(item.clone());
        if self.cfg.personality == Personality::ArduPilot && t == MISSION {
            // Each item overwrites the store in place as it arrives.
            let i = usize::from(item.seq);
            if i < self.store.len() {
                self.store[i] = item;
            } else {
                self.store.push(item);
            }
            self.changed = true;
        }
        let complete = self
            .receiving
            .as_ref()
            .is_some_and(|r| r.items.len() == usize::from(r.count));
        if !complete {
            self.request(out, now);
        } else if let Some(r) = self.receiving.take() {
            match t {
                FENCE => self.fence = r.items.clone(),
                RALLY => self.rally = r.items.clone(),
                _ => {
                    if self.cfg.personality == Personality::Px4 {
                        self.store = r.items.clone();
                    }
                    self.opaque_id = opaque_id_of(&self.store);
                }
            }
            self.changed = true;
            self.stats.uploads_accepted += 1;
            self.finished = Some(Finished {
                peer,
                gcs: from,
                last_seq: r.count - 1,
                ack: MavMissionResult::MAV_MISSION_ACCEPTED,
            });
            if self.cfg.lose_final_ack {
                self.stats.dropped += 1;
            } else {
                self.ack(out, peer, from, MavMissionResult::MAV_MISSION_ACCEPTED);
            }
        }
    }
}
