//! The vehicle side of the mission protocol, as a state machine: the mock
//! autopilot that `dhole mock-autopilot`, the integration tests and the soak
//! simulator run. It answers like the real thing does (as ArduPilot's
//! GCS_MAVLink/MissionItemProtocol and PX4's mavlink_mission.cpp behave),
//! with two personalities:
//!
//! - ArduPilot: requests items with the legacy MISSION_REQUEST, keeps home at
//!   seq 0, truncates the stored mission as soon as MISSION_COUNT arrives
//!   (an aborted upload leaves a partial mission), re-requests after ~1 s of
//!   silence, cancels after 8 s, keeps altitudes in whole centimetres,
//!   answers an out-of-order item with the
//!   non-terminal INVALID_SEQUENCE, answers a second ground station that
//!   starts an upload mid-transfer with DENIED, and hands missions back in
//!   the plain frames 0/3/10.
//! - PX4: requests with MISSION_REQUEST_INT, no home item, re-requests after
//!   250 ms, cancels after 5 s, refuses terrain frames (UNSUPPORTED_FRAME),
//!   replaces the mission only when the upload completes, and hands
//!   positions back in the _INT frames 5/6 and RTL/DO items in
//!   MAV_FRAME_MISSION.
//!
//! Fault injection ([`Faults`]) is seeded: each received message is lost
//! with probability `loss`, each sent one lost with `loss`, duplicated with
//! `duplicate`, and delayed by a uniform 0..=`delay` (which reorders). The
//! same seed and the same input give the same output.
//!
//! This file holds the vehicle's state, its heartbeat and timers, and the
//! dispatch of what it receives; the vehicle's side of an upload is in
//! `upload`, of a download in `download`, what each personality accepts in
//! `checks`, and the fault draws in `faults`.

mod checks;
mod download;
mod faults;
mod params;
#[cfg(test)]
mod tests;
mod upload;

pub use faults::Faults;

use crate::link::items::from_wire;
use crate::link::MavMessage;
use crate::mission::raw::{Firmware, RawMission};
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavCmd, MavFrame, MavMissionResult, MavMissionType, MavModeFlag, MavState,
    MavType, HEARTBEAT_DATA, MISSION_ACK_DATA, MISSION_CURRENT_DATA, MISSION_ITEM_INT_DATA,
};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use std::time::Duration;

/// Which autopilot the mock imitates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Personality {
    /// ArduPilot (ArduCopter).
    ArduPilot,
    /// PX4.
    Px4,
}

impl Personality {
    /// The firmware the personality imitates.
    pub fn firmware(self) -> Firmware {
        match self {
            Personality::ArduPilot => Firmware::ArduPilot,
            Personality::Px4 => Firmware::Px4,
        }
    }
    fn re_request(self) -> Duration {
        match self {
            Personality::ArduPilot => Duration::from_millis(1000),
            Personality::Px4 => Duration::from_millis(250),
        }
    }
    fn cancel_after(self) -> Duration {
        match self {
            Personality::ArduPilot => Duration::from_secs(8),
            Personality::Px4 => Duration::from_secs(5),
        }
    }
}

/// How the mock is set up.
#[derive(Debug, Clone)]
pub struct MockConfig {
    /// Autopilot personality.
    pub personality: Personality,
    /// Our system id.
    pub system: u8,
    /// Our component id (1, MAV_COMP_ID_AUTOPILOT1).
    pub component: u8,
    /// Link faults.
    pub faults: Faults,
    /// Seed for the fault RNG.
    pub seed: u64,
    /// Answer the upload of item `.0` with the terminal result `.1`.
    pub reject: Option<(u16, MavMissionResult)>,
    /// Lose the ACK that ends every accepted upload (a deterministic fault:
    /// ArduPilot then answers the GCS's repeated last item with ERROR, PX4
    /// repeats the ACK).
    pub lose_final_ack: bool,
    /// Store `param[k]` (0-based k, 0..=3) of every NAV_WAYPOINT as this
    /// value instead of what was sent, and accept the upload as if nothing
    /// happened: a vehicle whose stored mission differs from the sent one,
    /// which only a verify can catch.
    pub alter_param: Option<(usize, f32)>,
    /// Refuse every non-empty upload with MAV_MISSION_NO_SPACE until this
    /// long after the vehicle started, as ArduPilot does for a moment
    /// after it boots.
    pub no_space_until: Duration,
    /// Parameter values (name, value in the firmware's units) answered
    /// instead of the firmware's defaults, and names it holds besides.
    pub params: Vec<(String, f32)>,
}

impl MockConfig {
    /// A fault-free vehicle with system id 1, component 1.
    pub fn new(personality: Personality) -> Self {
        MockConfig {
            personality,
            system: 1,
            component: 1,
            faults: Faults::NONE,
            seed: 0,
            reject: None,
            lose_final_ack: false,
            alter_param: None,
            no_space_until: Duration::ZERO,
            params: Vec::new(),
        }
    }
}

/// Which transport peer a message came from / goes to (assigned by the runner).
pub(crate) type PeerId = u32;

/// Where a message goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dest {
    /// One peer.
    Peer(PeerId),
    /// Every peer the runner knows.
    All,
}

/// A message to send after a delay.
#[derive(Debug, Clone, PartialEq)]
pub struct Outgoing {
    /// Destination.
    pub to: Dest,
    /// The message.
    pub msg: MavMessage,
    /// Send this long after now.
    pub delay: Duration,
}

/// An upload in progress (see `upload`).
#[derive(Debug, Clone)]
struct Receiving {
    /// The list being uploaded (mission, fence or rally points).
    mission_type: MavMissionType,
    peer: PeerId,
    gcs: (u8, u8),
    count: u16,
    items: Vec<MISSION_ITEM_INT_DATA>,
    last_heard: Duration,
    last_request: Duration,
}

/// How the last upload ended: PX4 repeats the verdict for a repeated last item.
#[derive(Debug, Clone)]
struct Finished {
    peer: PeerId,
    gcs: (u8, u8),
    last_seq: u16,
    ack: MavMissionResult,
}

/// Counters a test or the soak report can read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MockStats {
    /// Uploads that ended in MISSION_ACK ACCEPTED.
    pub(crate) uploads_accepted: u32,
    /// Uploads that ended otherwise (rejected, cancelled).
    pub(crate) uploads_failed: u32,
    /// Uploads refused with DENIED because another GCS was uploading.
    pub denied: u32,
    /// Messages dropped by fault injection.
    pub dropped: u32,
    /// Messages duplicated by fault injection.
    pub duplicated: u32,
}

/// The mock vehicle.
#[derive(Debug, Clone)]
pub struct MockVehicle {
    cfg: MockConfig,
    rng: Pcg64,
    store: Vec<MISSION_ITEM_INT_DATA>,
    /// The fence list (mission_type 1): no home slot.
    fence: Vec<MISSION_ITEM_INT_DATA>,
    /// The rally list (mission_type 2): no home slot.
    rally: Vec<MISSION_ITEM_INT_DATA>,
    /// The list the message being answered is about: every ACK names it.
    answering: MavMissionType,
    opaque_id: u32,
    receiving: Option<Receiving>,
    finished: Option<Finished>,
    next_heartbeat: Duration,
    stats: MockStats,
    changed: bool,
}

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;
const FENCE: MavMissionType = MavMissionType::MAV_MISSION_TYPE_FENCE;
const RALLY: MavMissionType = MavMissionType::MAV_MISSION_TYPE_RALLY;

/// The lists a vehicle keeps: mission, fence and rally points.
fn listed(t: MavMissionType) -> bool {
    matches!(t, MISSION | FENCE | RALLY)
}

impl MockVehicle {
    /// A vehicle holding no mission (ArduPilot: just its home at seq 0).
    pub fn new(cfg: MockConfig) -> Self {
        let rng = Pcg64::seed_from_u64(cfg.seed);
        let store = match cfg.personality {
            Personality::ArduPilot => vec![MISSION_ITEM_INT_DATA {
                seq: 0,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                frame: MavFrame::MAV_FRAME_GLOBAL,
                autocontinue: 1,
                mission_type: MISSION,
                ..Default::default()
            }],
            Personality::Px4 => Vec::new(),
        };
        MockVehicle {
            cfg,
            rng,
            store,
            fence: Vec::new(),
            rally: Vec::new(),
            answering: MISSION,
            opaque_id: 0,
            receiving: None,
            finished: None,
            next_heartbeat: Duration::ZERO,
            stats: MockStats::default(),
            changed: false,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &MockConfig {
        &self.cfg
    }

    /// Counters so far.
    pub fn stats(&self) -> MockStats {
        self.stats
    }

    /// The mission as stored now (home split off on ArduPilot).
    pub fn mission(&self) -> RawMission {
        from_wire(&self.store, self.cfg.personality.firmware())
    }

    /// The stored fence items (mission_type 1), as raw items.
    #[cfg(test)]
    pub(crate) fn fence_list(&self) -> Vec<crate::mission::raw::RawItem> {
        from_wire(&self.fence, crate::mission::raw::Firmware::Generic).items
    }

    /// The stored rally items (mission_type 2), as raw items.
    #[cfg(test)]
    pub(crate) fn rally_list(&self) -> Vec<crate::mission::raw::RawItem> {
        from_wire(&self.rally, crate::mission::raw::Firmware::Generic).items
    }

    fn list(&self, t: MavMissionType) -> &Vec<MISSION_ITEM_INT_DATA> {
        match t {
            FENCE => &self.fence,
            RALLY => &self.rally,
            _ => &self.store,
        }
    }

    /// The stored wire items, home included on ArduPilot.
    pub fn stored_items(&self) -> &[MISSION_ITEM_INT_DATA] {
        &self.store
    }

    /// Did an upload complete or a clear happen since the last call? (The
    /// runner writes `--store` then.)
    pub(crate) fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    /// Is an upload in progress?
    pub fn is_receiving(&self) -> bool {
        self.receiving.is_some()
    }

    fn ack(
        &mut self,
        out: &mut Vec<Outgoing>,
        peer: PeerId,
        gcs: (u8, u8),
        result: MavMissionResult,
    ) {
        let opaque_id = if result == MavMissionResult::MAV_MISSION_ACCEPTED {
            self.opaque_id
        } else {
            0
        };
        let msg = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: gcs.0,
            target_component: gcs.1,
            mavtype: result,
            mission_type: self.answering,
            opaque_id,
        });
        self.send(out, Dest::Peer(peer), msg);
    }

    fn heartbeat(&self) -> MavMessage {
        MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: match self.cfg.personality {
                Personality::ArduPilot => MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                Personality::Px4 => MavAutopilot::MAV_AUTOPILOT_PX4,
            },
            base_mode: MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        })
    }

    fn mission_current(&self) -> MavMessage {
        let first =
            u16::from(self.cfg.personality == Personality::ArduPilot && self.store.len() > 1);
        MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
            seq: first,
            total: self.store.len() as u16,
            mission_id: self.opaque_id,
            ..Default::default()
        })
    }

    /// A new peer appeared: greet it at once rather than at the next 1 Hz
    /// beat (a real autopilot streams plenty; this keeps tests quick).
    pub(crate) fn on_new_peer(&mut self, peer: PeerId) -> Vec<Outgoing> {
        vec![Outgoing {
            to: Dest::Peer(peer),
            msg: self.heartbeat(),
            delay: Duration::ZERO,
        }]
    }

    /// Time passes: heartbeats and MISSION_CURRENT at 1 Hz, re-requests and
    /// cancels of a stalled upload. Call every few tens of milliseconds.
    pub fn on_tick(&mut self, now: Duration) -> Vec<Outgoing> {
        let mut out = Vec::new();
        if now >= self.next_heartbeat {
            self.next_heartbeat = now + Duration::from_secs(1);
            // Heartbeats are not subject to faults: discovery is not what the
            // fault injection is for.
            out.push(Outgoing {
                to: Dest::All,
                msg: self.heartbeat(),
                delay: Duration::ZERO,
            });
            out.push(Outgoing {
                to: Dest::All,
                msg: self.mission_current(),
                delay: Duration::ZERO,
            });
        }
        let p = self.cfg.personality;
        if let Some(r) = &self.receiving {
            if now.saturating_sub(r.last_heard) >= p.cancel_after() {
                let (peer, gcs) = (r.peer, r.gcs);
                self.answering = r.mission_type;
                self.receiving = None;
                self.stats.uploads_failed += 1;
                self.ack(
                    &mut out,
                    peer,
                    gcs,
                    MavMissionResult::MAV_MISSION_OPERATION_CANCELLED,
                );
            } else if now.saturating_sub(r.last_request) >= p.re_request() {
                self.request(&mut out, now);
            }
        }
        out
    }

    fn addressed_to_me(&self, target_system: u8, target_component: u8) -> bool {
        let comp_ok = target_component == self.cfg.component
            || target_component == 0
            || (self.cfg.personality == Personality::Px4
                && target_component == crate::link::GCS_COMPONENT);
        target_system == self.cfg.system && comp_ok
    }

    /// A message arrived from transport peer `peer`, sent by `from`
    /// (system, component).
    #[allow(deprecated)] // a GCS may download with the legacy MISSION_REQUEST
    pub fn on_message(
        &mut self,
        now: Duration,
        peer: PeerId,
        from: (u8, u8),
        msg: &MavMessage,
    ) -> Vec<Outgoing> {
        let mut out = Vec::new();
        if self.lost() {
            return out;
        }
        self.answering = match msg {
            MavMessage::MISSION_COUNT(m) => m.mission_type,
            MavMessage::MISSION_ITEM_INT(m) => m.mission_type,
            MavMessage::MISSION_REQUEST_LIST(m) => m.mission_type,
            MavMessage::MISSION_REQUEST_INT(m) => m.mission_type,
            MavMessage::MISSION_REQUEST(m) => m.mission_type,
            MavMessage::MISSION_CLEAR_ALL(m) => m.mission_type,
            _ => MISSION,
        };
        match msg {
            MavMessage::MISSION_COUNT(m)
                if self.addressed_to_me(m.target_system, m.target_component) =>
            {
                self.on_count(&mut out, now, peer, from, m)
            }
            MavMessage::MISSION_ITEM_INT(m)
                if self.addressed_to_me(m.target_system, m.target_component) =>
            {
                self.on_item(&mut out, now, peer, from, m)
            }
            MavMessage::MISSION_REQUEST_LIST(m)
                if self.addressed_to_me(m.target_system, m.target_component) =>
            {
                self.on_request_list(&mut out, peer, from, m.mission_type)
            }
            MavMessage::MISSION_REQUEST_INT(m)
                if self.addressed_to_me(m.target_system, m.target_component) =>
            {
                self.on_download_request(&mut out, peer, from, m.seq, m.mission_type)
            }
            MavMessage::MISSION_REQUEST(m)
                if self.addressed_to_me(m.target_system, m.target_component) =>
            {
                self.on_download_request(&mut out, peer, from, m.seq, m.mission_type)
            }
            MavMessage::PARAM_REQUEST_READ(m)
                if self.addressed_to_me(m.target_system, m.target_component) =>
            {
                self.on_param_request(&mut out, peer, m)
            }
            MavMessage::MISSION_CLEAR_ALL(m)
                if self.addressed_to_me(m.target_system, m.target_component) =>
            {
                if listed(m.mission_type) || m.mission_type == MavMissionType::MAV_MISSION_TYPE_ALL
                {
                    if self
                        .receiving
                        .as_ref()
                        .is_some_and(|r| r.peer != peer || r.gcs != from)
                    {
                        self.ack(&mut out, peer, from, MavMissionResult::MAV_MISSION_DENIED);
                    } else {
                        self.receiving = None;
                        match m.mission_type {
                            FENCE => self.fence.clear(),
                            RALLY => self.rally.clear(),
                            MISSION => self.clear_store(),
                            _ => {
                                self.fence.clear();
                                self.rally.clear();
                                self.clear_store();
                            }
                        }
                        self.changed = true;
                        self.ack(&mut out, peer, from, MavMissionResult::MAV_MISSION_ACCEPTED);
                    }
                } else {
                    self.ack(
                        &mut out,
                        peer,
                        from,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    );
                }
            }
            _ => {}
        }
        out
    }

    fn clear_store(&mut self) {
        match self.cfg.personality {
            Personality::ArduPilot => self.store.truncate(1),
            Personality::Px4 => self.store.clear(),
        }
        self.opaque_id = 0;
        self.changed = true;
    }
}
