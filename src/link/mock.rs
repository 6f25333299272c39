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
//! Fault injection is seeded: each received message is lost with
//! probability `loss`, each sent one lost with `loss`, duplicated with
//! `duplicate`, and delayed by a uniform 0..=`delay` (which reorders). The
//! same seed and the same input give the same output.

use super::items::{from_wire, has_position, normalise_frame};
use super::MavMessage;
use crate::mission::raw::{Firmware, RawMission};
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavCmd, MavFrame, MavMissionResult, MavMissionType, MavModeFlag, MavState,
    MavType, HEARTBEAT_DATA, MISSION_ACK_DATA, MISSION_COUNT_DATA, MISSION_CURRENT_DATA,
    MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA,
};
// MISSION_REQUEST is deprecated in common.xml, but ArduPilot still sends it.
#[allow(deprecated)]
use mavlink::dialects::ardupilotmega::MISSION_REQUEST_DATA;
use rand::{Rng, SeedableRng};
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

/// Seeded link faults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Faults {
    /// Probability that any one message (in either direction) is lost.
    pub loss: f64,
    /// Probability that a sent message is sent twice.
    pub duplicate: f64,
    /// Each sent message is delayed by a uniform 0..=delay.
    pub delay: Duration,
}

impl Faults {
    /// No faults at all.
    pub const NONE: Faults = Faults {
        loss: 0.0,
        duplicate: 0.0,
        delay: Duration::ZERO,
    };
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
        }
    }
}

/// Which transport peer a message came from / goes to (assigned by the runner).
pub type PeerId = u32;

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
    pub uploads_accepted: u32,
    /// Uploads that ended otherwise (rejected, cancelled).
    pub uploads_failed: u32,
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
    pub fn fence_list(&self) -> Vec<crate::mission::raw::RawItem> {
        from_wire(&self.fence, crate::mission::raw::Firmware::Generic).items
    }

    /// The stored rally items (mission_type 2), as raw items.
    pub fn rally_list(&self) -> Vec<crate::mission::raw::RawItem> {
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
    pub fn take_changed(&mut self) -> bool {
        std::mem::take(&mut self.changed)
    }

    /// Is an upload in progress?
    pub fn is_receiving(&self) -> bool {
        self.receiving.is_some()
    }

    fn send(&mut self, out: &mut Vec<Outgoing>, to: Dest, msg: MavMessage) {
        let f = self.cfg.faults;
        let copies = if f.duplicate > 0.0 && self.rng.random_bool(f.duplicate.clamp(0.0, 1.0)) {
            self.stats.duplicated += 1;
            2
        } else {
            1
        };
        for _ in 0..copies {
            if f.loss > 0.0 && self.rng.random_bool(f.loss.clamp(0.0, 1.0)) {
                self.stats.dropped += 1;
                continue;
            }
            let delay = if f.delay.is_zero() {
                Duration::ZERO
            } else {
                let ms = f.delay.as_millis() as u64;
                Duration::from_millis(self.rng.random_range(0..=ms))
            };
            out.push(Outgoing {
                to,
                msg: msg.clone(),
                delay,
            });
        }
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

    #[allow(deprecated)] // ArduPilot's legacy MISSION_REQUEST
    fn request(&mut self, out: &mut Vec<Outgoing>, now: Duration) {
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
    pub fn on_new_peer(&mut self, peer: PeerId) -> Vec<Outgoing> {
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
                && target_component == super::GCS_COMPONENT);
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
        let f = self.cfg.faults;
        if f.loss > 0.0 && self.rng.random_bool(f.loss.clamp(0.0, 1.0)) {
            self.stats.dropped += 1;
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
                if listed(m.mission_type) {
                    let msg = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                        count: self.list(m.mission_type).len() as u16,
                        target_system: from.0,
                        target_component: from.1,
                        mission_type: m.mission_type,
                        opaque_id: if m.mission_type == MISSION {
                            self.opaque_id
                        } else {
                            0
                        },
                    });
                    self.send(&mut out, Dest::Peer(peer), msg);
                } else {
                    self.ack(
                        &mut out,
                        peer,
                        from,
                        MavMissionResult::MAV_MISSION_UNSUPPORTED,
                    );
                }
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

    fn on_count(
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
        if m.count > room {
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

    /// Fence and rally items, as ArduPilot's MissionItemProtocol_Fence /
    /// _Rally and PX4's mission manager take them: fence commands
    /// 5000-5004 and rally 5100 only, in a global frame; ArduPilot
    /// refuses a polygon of more than 255 vertices and a rally altitude
    /// beyond int16 metres.
    fn check_list_item(&self, t: MavMissionType, it: &MISSION_ITEM_INT_DATA) -> MavMissionResult {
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

    fn check_item(&self, it: &MISSION_ITEM_INT_DATA) -> MavMissionResult {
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

    fn on_item(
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
        if self.cfg.personality == Personality::ArduPilot
            && t == MISSION
            && has_position(item.command as u16)
        {
            // ArduPilot keeps altitudes as whole centimetres.
            item.z = (f64::from(item.z) * 100.0).round() as f32 / 100.0;
        }
        if self.cfg.personality == Personality::ArduPilot && t != MISSION {
            // ArduPilot keeps rally altitudes as int16 metres and circle
            // radii as whole metres.
            if t == RALLY {
                item.z = item.z.trunc();
            }
            if matches!(item.command as u16, 5003 | 5004) {
                item.param1 = item.param1.trunc();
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

    fn on_download_request(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::clear::Clear;
    use crate::link::download::Download;
    use crate::link::error::ProtocolError;
    use crate::link::items::tests::sample;
    use crate::link::items::to_wire;
    use crate::link::sim::{Sim, SimError};
    use crate::link::transaction::{Action, Endpoints, Timing, Transaction};
    use crate::link::upload::Upload;
    use crate::link::verify::compare;
    use mavlink::dialects::ardupilotmega::MISSION_REQUEST_LIST_DATA;

    const GCS: (u8, u8) = (255, 190);
    const EP: Endpoints = Endpoints {
        own_system: 255,
        own_component: 190,
        target_system: 1,
        target_component: 1,
    };
    const T: Timing = Timing {
        timeout: Duration::from_millis(1500),
        retries: 5,
    };
    const BUDGET: Duration = Duration::from_secs(600);

    fn count(n: u16) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
            opaque_id: 0,
        })
    }

    fn wire(p: Personality, n: usize) -> (RawMission, Vec<MISSION_ITEM_INT_DATA>) {
        let m = sample(p.firmware(), n);
        let w = to_wire(&m, p.firmware(), (1, 1)).unwrap();
        (m, w)
    }

    fn upload(
        sim: &mut Sim,
        peer: PeerId,
        items: Vec<MISSION_ITEM_INT_DATA>,
    ) -> Result<u32, SimError> {
        let mut up = Upload::new(EP, items, T);
        sim.run(peer, EP, &mut up, BUDGET)
            .result
            .map(|u| u.opaque_id)
    }

    fn download(sim: &mut Sim, p: Personality) -> RawMission {
        let mut d = Download::new(EP, T);
        let got = sim.run(0, EP, &mut d, BUDGET).result.expect("download");
        from_wire(&got.items, p.firmware())
    }

    #[allow(deprecated)]
    fn is_legacy_request(m: &MavMessage) -> bool {
        matches!(m, MavMessage::MISSION_REQUEST(_))
    }

    #[test]
    fn ardupilot_asks_with_legacy_request_px4_with_request_int() {
        let mut ap = MockVehicle::new(MockConfig::new(Personality::ArduPilot));
        let out = ap.on_message(Duration::ZERO, 0, GCS, &count(3));
        assert!(is_legacy_request(&out[0].msg));
        let mut px4 = MockVehicle::new(MockConfig::new(Personality::Px4));
        let out = px4.on_message(Duration::ZERO, 0, GCS, &count(3));
        assert!(matches!(out[0].msg, MavMessage::MISSION_REQUEST_INT(_)));
    }

    #[test]
    fn both_personalities_store_and_return_what_was_uploaded() {
        for p in [Personality::ArduPilot, Personality::Px4] {
            let (m, w) = wire(p, 6);
            let mut sim = Sim::new(MockVehicle::new(MockConfig::new(p)));
            let opaque = upload(&mut sim, 0, w).expect("upload");
            assert_ne!(opaque, 0);
            assert!(compare(&m, &sim.vehicle.mission()).is_empty());
            let back = download(&mut sim, p);
            assert!(
                compare(&m, &back).is_empty(),
                "{p:?}: {:?}",
                compare(&m, &back)
            );
        }
    }

    #[test]
    fn downloads_use_each_autopilots_frames() {
        let (_, w) = wire(Personality::Px4, 2);
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::Px4)));
        upload(&mut sim, 0, w).unwrap();
        let mut d = Download::new(EP, T);
        let got = sim.run(0, EP, &mut d, BUDGET).result.unwrap();
        let frames: Vec<u8> = got.items.iter().map(|i| i.frame as u8).collect();
        // takeoff (3 -> 6), waypoints 3 -> 6 and 0 -> 5, speed and RTL in MISSION.
        assert_eq!(frames, vec![6, 6, 5, 2, 2]);
        let (_, w) = wire(Personality::ArduPilot, 2);
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::ArduPilot)));
        let mut w = w;
        w[2].frame = <MavFrame as num_traits::FromPrimitive>::from_u8(6).unwrap(); // GLOBAL_RELATIVE_ALT_INT
        upload(&mut sim, 0, w).unwrap();
        let mut d = Download::new(EP, T);
        let got = sim.run(0, EP, &mut d, BUDGET).result.unwrap();
        assert_eq!(got.items[2].frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT);
    }

    #[test]
    fn ardupilot_truncates_at_count_px4_keeps_the_old_mission() {
        for p in [Personality::ArduPilot, Personality::Px4] {
            let (old, w) = wire(p, 6);
            let mut cfg = MockConfig::new(p);
            cfg.reject = Some((3, MavMissionResult::MAV_MISSION_NO_SPACE));
            let mut sim = Sim::new(MockVehicle::new(MockConfig::new(p)));
            upload(&mut sim, 0, w).unwrap();
            // Same store, now with a vehicle that refuses item 3.
            let store = sim.vehicle.stored_items().to_vec();
            let mut v = MockVehicle::new(cfg);
            v.store = store;
            let mut sim = Sim::new(v);
            let (_, w2) = wire(p, 2);
            let e = upload(&mut sim, 0, w2).unwrap_err();
            assert_eq!(
                e,
                SimError::Protocol(ProtocolError::Rejected {
                    operation: "upload",
                    result: MavMissionResult::MAV_MISSION_NO_SPACE
                })
            );
            let now = sim.vehicle.mission();
            match p {
                Personality::ArduPilot => {
                    assert!(!compare(&old, &now).is_empty(), "partial mission expected")
                }
                Personality::Px4 => {
                    assert!(compare(&old, &now).is_empty(), "PX4 keeps the old mission")
                }
            }
        }
    }

    #[test]
    fn a_second_gcs_mid_upload_gets_denied_and_the_first_completes() {
        let (m, w) = wire(Personality::ArduPilot, 4);
        let mut v = MockVehicle::new(MockConfig::new(Personality::ArduPilot));
        let out = v.on_message(Duration::ZERO, 0, GCS, &count(w.len() as u16));
        assert!(is_legacy_request(&out[0].msg));
        // GCS B (another system on another peer) starts its own upload.
        let out = v.on_message(Duration::from_millis(10), 1, (254, 190), &count(2));
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].to, Dest::Peer(1));
        assert!(
            matches!(&out[0].msg, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_DENIED && a.target_system == 254)
        );
        assert_eq!(v.stats().denied, 1);
        // What GCS B's uploader makes of that ACK:
        let ep_b = Endpoints {
            own_system: 254,
            ..EP
        };
        let mut up_b = Upload::new(ep_b, w[..2].to_vec(), T);
        Transaction::start(&mut up_b);
        let acts = Transaction::on_message(&mut up_b, 1, &out[0].msg);
        let msg = acts
            .iter()
            .find_map(|a| match a {
                Action::Done(Err(e)) => Some(e.to_string()),
                _ => None,
            })
            .expect("B fails");
        assert!(
            msg.contains("MAV_MISSION_DENIED") && msg.contains("another ground station"),
            "{msg}"
        );
        // GCS A carries on.
        for (i, item) in w.iter().enumerate() {
            v.on_message(
                Duration::from_millis(20 + i as u64),
                0,
                GCS,
                &MavMessage::MISSION_ITEM_INT(item.clone()),
            );
        }
        assert_eq!(v.stats().uploads_accepted, 1);
        assert!(compare(&m, &v.mission()).is_empty());
    }

    #[test]
    fn out_of_order_item_gets_non_terminal_invalid_sequence_from_ardupilot() {
        let (_, w) = wire(Personality::ArduPilot, 3);
        let mut v = MockVehicle::new(MockConfig::new(Personality::ArduPilot));
        v.on_message(Duration::ZERO, 0, GCS, &count(w.len() as u16));
        let out = v.on_message(
            Duration::ZERO,
            0,
            GCS,
            &MavMessage::MISSION_ITEM_INT(w[2].clone()),
        );
        assert!(
            matches!(&out[0].msg, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
        );
        assert!(v.is_receiving());
        let out = v.on_message(
            Duration::ZERO,
            0,
            GCS,
            &MavMessage::MISSION_ITEM_INT(w[0].clone()),
        );
        assert!(is_legacy_request(&out[0].msg));
    }

    #[test]
    fn re_requests_on_silence_and_cancels_after_the_personalitys_timeout() {
        for (p, again, cancel) in [
            (Personality::ArduPilot, 1000, 8000),
            (Personality::Px4, 250, 5000),
        ] {
            let mut v = MockVehicle::new(MockConfig::new(p));
            v.on_tick(Duration::ZERO);
            v.on_message(Duration::ZERO, 0, GCS, &count(3));
            let quiet = v.on_tick(Duration::from_millis(again - 10));
            assert!(quiet.is_empty(), "{p:?}");
            let asked = v.on_tick(Duration::from_millis(again));
            assert!(
                asked.iter().any(|o| !matches!(
                    o.msg,
                    MavMessage::HEARTBEAT(_) | MavMessage::MISSION_CURRENT(_)
                )),
                "{p:?}"
            );
            let out = v.on_tick(Duration::from_millis(cancel));
            assert!(out.iter().any(|o| matches!(&o.msg, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)), "{p:?}");
            assert!(!v.is_receiving());
        }
    }

    #[test]
    fn px4_refuses_terrain_frames_ardupilot_checks_coordinates() {
        let (_, mut w) = wire(Personality::Px4, 2);
        w[1].frame = MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT;
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::Px4)));
        let e = upload(&mut sim, 0, w).unwrap_err();
        assert!(matches!(
            e,
            SimError::Protocol(ProtocolError::Rejected {
                result: MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
                ..
            })
        ));
        let (_, mut w) = wire(Personality::ArduPilot, 2);
        w[2].x = 950_000_000;
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::ArduPilot)));
        let e = upload(&mut sim, 0, w).unwrap_err();
        assert!(matches!(
            e,
            SimError::Protocol(ProtocolError::Rejected {
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
                ..
            })
        ));
    }

    #[test]
    fn clear_and_count_zero_empty_the_mission() {
        for p in [Personality::ArduPilot, Personality::Px4] {
            let (_, w) = wire(p, 3);
            let mut sim = Sim::new(MockVehicle::new(MockConfig::new(p)));
            upload(&mut sim, 0, w.clone()).unwrap();
            let mut c = Clear::new(EP, T);
            sim.run(0, EP, &mut c, BUDGET).result.unwrap();
            assert!(sim.vehicle.mission().items.is_empty());
            upload(&mut sim, 0, w).unwrap();
            upload(&mut sim, 0, Vec::new()).unwrap();
            assert!(sim.vehicle.mission().items.is_empty());
        }
    }

    #[test]
    fn faults_are_reproducible_from_the_seed() {
        let run = |seed| {
            let mut cfg = MockConfig::new(Personality::Px4);
            cfg.faults = Faults {
                loss: 0.2,
                duplicate: 0.1,
                delay: Duration::from_millis(100),
            };
            cfg.seed = seed;
            let mut v = MockVehicle::new(cfg);
            let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                target_system: 1,
                target_component: 1,
                mission_type: MISSION,
            });
            (0..50)
                .flat_map(|i| v.on_message(Duration::from_millis(i), 0, GCS, &list))
                .map(|o| o.delay)
                .collect::<Vec<_>>()
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
        assert!(run(7).len() < 55 && run(7).len() > 30);
    }

    #[test]
    fn completes_through_loss_duplicates_and_reordering() {
        for p in [Personality::ArduPilot, Personality::Px4] {
            let (m, w) = wire(p, 10);
            let mut cfg = MockConfig::new(p);
            cfg.faults = Faults {
                loss: 0.2,
                duplicate: 0.1,
                delay: Duration::from_millis(300),
            };
            cfg.seed = 42;
            let mut sim = Sim::new(MockVehicle::new(cfg));
            match upload(&mut sim, 0, w) {
                Ok(_) => {}
                // The final ACK was lost: a download settles it.
                Err(SimError::Protocol(ProtocolError::Unconfirmed { .. })) => {
                    assert!(compare(&m, &download(&mut sim, p)).is_empty());
                }
                Err(e) => panic!("{p:?}: {e:?}"),
            }
            assert!(compare(&m, &sim.vehicle.mission()).is_empty());
            assert!(sim.vehicle.stats().dropped > 0 && sim.vehicle.stats().duplicated > 0);
        }
    }

    /// Wire items of a fence or rally list (no home slot), typed.
    fn list_wire(
        items: &[crate::mission::raw::RawItem],
        t: MavMissionType,
    ) -> Vec<MISSION_ITEM_INT_DATA> {
        let list = RawMission {
            firmware: crate::mission::raw::Firmware::Generic,
            home: None,
            items: items.to_vec(),
        };
        let mut w = to_wire(&list, crate::mission::raw::Firmware::Generic, (1, 1)).unwrap();
        for i in &mut w {
            i.mission_type = t;
        }
        w
    }

    #[test]
    fn three_lists_are_kept_apart_through_a_lossy_link() {
        use crate::link::fence_items::{fence_items, rally_items};
        use crate::mission::geofence::{RawCircle, RawFence, RawPolygon, RawRally};
        let fence = RawFence {
            polygons: vec![RawPolygon {
                inclusion: true,
                vertices: vec![
                    [-35.0, 149.0],
                    [-35.0, 149.01],
                    [-34.99, 149.01],
                    [-34.99, 149.0],
                ],
            }],
            circles: vec![RawCircle {
                inclusion: false,
                center: [-34.995, 149.005],
                radius_m: 30.0,
            }],
            breach_return: None,
        };
        let rally = [RawRally {
            lat: -34.996,
            lon: 149.002,
            alt_rel: 40.0,
        }];
        for p in [Personality::ArduPilot, Personality::Px4] {
            let fw = p.firmware();
            let f_items = fence_items(&fence, fw).unwrap();
            let r_items = rally_items(&rally, fw).unwrap();
            let (m, w) = wire(p, 6);
            let mut cfg = MockConfig::new(p);
            cfg.faults = Faults {
                loss: 0.2,
                duplicate: 0.2,
                delay: Duration::ZERO,
            };
            cfg.seed = 9;
            let mut sim = Sim::new(MockVehicle::new(cfg));
            for (t, wire) in [
                (MISSION, w),
                (FENCE, list_wire(&f_items, FENCE)),
                (RALLY, list_wire(&r_items, RALLY)),
            ] {
                let mut up = Upload::new(EP, wire, T).of_type(t);
                match sim.run(0, EP, &mut up, BUDGET).result {
                    Ok(_) | Err(SimError::Protocol(ProtocolError::Unconfirmed { .. })) => {}
                    Err(e) => panic!("{p:?} {t:?}: {e:?}"),
                }
            }
            assert!(compare(&m, &sim.vehicle.mission()).is_empty(), "{p:?}");
            assert_eq!(sim.vehicle.fence_list(), f_items, "{p:?}");
            assert_eq!(sim.vehicle.rally_list(), r_items, "{p:?}");
            for (t, want) in [(FENCE, &f_items), (RALLY, &r_items)] {
                let mut d = Download::new(EP, T).of_type(t);
                let got = sim.run(0, EP, &mut d, BUDGET).result.expect("download");
                assert!(got.items.iter().all(|i| i.mission_type == t));
                let as_list = |items: Vec<crate::mission::raw::RawItem>| RawMission {
                    firmware: crate::mission::raw::Firmware::Generic,
                    home: None,
                    items,
                };
                let back = from_wire(&got.items, crate::mission::raw::Firmware::Generic).items;
                // Through verify's tolerances (PX4 may give back 1e-7 degree less).
                let diffs = compare(&as_list(want.clone()), &as_list(back));
                assert!(diffs.is_empty(), "{p:?} {t:?}: {diffs:?}");
            }
            // Clearing the fence leaves the other two.
            let mut c = Clear::new(EP, T).of_type(FENCE);
            sim.run(0, EP, &mut c, BUDGET).result.expect("clear");
            assert!(sim.vehicle.fence_list().is_empty());
            assert_eq!(sim.vehicle.rally_list(), r_items);
            assert!(compare(&m, &sim.vehicle.mission()).is_empty());
        }
    }

    #[test]
    fn fence_limits_of_each_personality() {
        let vertex = |n: f32| crate::mission::raw::RawItem {
            command: 5001,
            frame: 0,
            params: [n, 0.0, 0.0, 0.0],
            lat: -35.0,
            lon: 149.0,
            alt: 0.0,
            autocontinue: true,
        };
        // ArduPilot: a vertex count above 255 is INVALID_PARAM1.
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::ArduPilot)));
        let mut up = Upload::new(EP, list_wire(&[vertex(256.0); 3], FENCE), T).of_type(FENCE);
        let r = sim.run(0, EP, &mut up, BUDGET).result;
        assert!(
            matches!(
                r,
                Err(SimError::Protocol(ProtocolError::Rejected {
                    result: MavMissionResult::MAV_MISSION_INVALID_PARAM1,
                    ..
                }))
            ),
            "{r:?}"
        );
        // PX4: more than 64 fence items is NO_SPACE.
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::Px4)));
        let mut up = Upload::new(EP, list_wire(&[vertex(65.0); 65], FENCE), T).of_type(FENCE);
        let r = sim.run(0, EP, &mut up, BUDGET).result;
        assert!(
            matches!(
                r,
                Err(SimError::Protocol(ProtocolError::Rejected {
                    result: MavMissionResult::MAV_MISSION_NO_SPACE,
                    ..
                }))
            ),
            "{r:?}"
        );
    }
}
