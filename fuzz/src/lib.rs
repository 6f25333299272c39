//! Shared pieces of the fuzz targets: mission messages built from fuzzer
//! bytes with `arbitrary`, and the drivers that feed them (or raw MAVLink
//! frames) into the ground-station and vehicle state machines while checking
//! the invariants a user relies on.
//!
//! Raw `MavMessage` values from `arbitrary` would almost never be a mission
//! message addressed to the right system, so the fuzzer would spend its time
//! in the "ignored" branch. [`Msg`] instead picks one of the mission-protocol
//! messages and lets the fuzzer choose, with a bias, whether the addressing
//! and mission type are right, so every branch of the machines is reachable.

use arbitrary::Arbitrary;
use dhole::link::gcs::clear::Clear;
use dhole::link::gcs::download::Download;
use dhole::link::gcs::transaction::{Action, Endpoints, Timing, Transaction};
use dhole::link::gcs::upload::Upload;
use dhole::link::vehicle::mock::{MockConfig, MockVehicle, Personality};
use dhole::link::MavMessage;
// The legacy float MISSION_ITEM and MISSION_REQUEST are deprecated in the
// dialect, but ArduPilot still sends them, so the machines must take them.
#[allow(deprecated)]
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavFrame, MavMissionResult, MavMissionType, HEARTBEAT_DATA, MISSION_ACK_DATA,
    MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA, MISSION_ITEM_DATA, MISSION_ITEM_INT_DATA,
    MISSION_REQUEST_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
};
use num_traits::FromPrimitive;
use std::time::Duration;

/// The vehicle the ground-station machines talk to.
pub const VEHICLE: (u8, u8) = (1, 1);
/// The ground station the vehicle machine talks to.
pub const GCS: (u8, u8) = (255, 190);

/// A system or component id: mostly the right one, sometimes broadcast or
/// a stranger.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub enum Id {
    /// The id the receiver expects.
    Right,
    /// 0, broadcast.
    Broadcast,
    /// Any other value.
    Other(u8),
}

impl Id {
    fn pick(self, right: u8) -> u8 {
        match self {
            Id::Right => right,
            Id::Broadcast => 0,
            Id::Other(v) => v,
        }
    }
}

/// A mission type: mostly MISSION, sometimes fence/rally/all or garbage.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub struct Kind(u8);

impl Kind {
    fn get(self) -> MavMissionType {
        if self.0 % 4 != 0 {
            MavMissionType::MAV_MISSION_TYPE_MISSION
        } else {
            MavMissionType::from_u8(self.0 / 4).unwrap_or(MavMissionType::MAV_MISSION_TYPE_ALL)
        }
    }
}

fn result(v: u8) -> MavMissionResult {
    MavMissionResult::from_u8(v % 16).unwrap_or(MavMissionResult::MAV_MISSION_ACCEPTED)
}

fn frame(v: u8) -> MavFrame {
    MavFrame::from_u8(v % 16).unwrap_or(MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT)
}

fn command(v: u16) -> MavCmd {
    MavCmd::from_u16(v).unwrap_or(MavCmd::MAV_CMD_NAV_WAYPOINT)
}

/// One mission-protocol message with fuzzer-chosen fields.
#[derive(Debug, Clone, Arbitrary)]
pub enum Body {
    /// MISSION_REQUEST_INT.
    RequestInt { seq: u16 },
    /// Legacy MISSION_REQUEST.
    Request { seq: u16 },
    /// MISSION_ACK.
    Ack { result: u8, opaque_id: u32 },
    /// MISSION_COUNT (65535 included).
    Count { count: u16, opaque_id: u32 },
    /// MISSION_ITEM_INT.
    ItemInt {
        seq: u16,
        frame: u8,
        command: u16,
        current: u8,
        autocontinue: u8,
        params: [f32; 4],
        x: i32,
        y: i32,
        z: f32,
    },
    /// Legacy float MISSION_ITEM.
    Item {
        seq: u16,
        frame: u8,
        command: u16,
        params: [f32; 4],
        x: f32,
        y: f32,
        z: f32,
    },
    /// MISSION_CLEAR_ALL.
    ClearAll,
    /// MISSION_REQUEST_LIST.
    RequestList,
    /// HEARTBEAT (not part of the protocol; must be ignored).
    Heartbeat,
}

/// A message with its sender and target.
#[derive(Debug, Clone, Arbitrary)]
pub struct Msg {
    /// Sender system id.
    pub from: Id,
    /// target_system field.
    pub target_system: Id,
    /// target_component field.
    pub target_component: Id,
    /// mission_type field.
    pub kind: Kind,
    /// The message.
    pub body: Body,
}

impl Msg {
    /// The sender's system id and the message, for a receiver that expects
    /// messages from `sender` addressed to `me`.
    pub fn build(&self, sender: (u8, u8), me: (u8, u8)) -> (u8, MavMessage) {
        let ts = self.target_system.pick(me.0);
        let tc = self.target_component.pick(me.1);
        let mt = self.kind.get();
        let msg = match self.body.clone() {
            Body::RequestInt { seq } => MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: ts,
                target_component: tc,
                mission_type: mt,
            }),
            #[allow(deprecated)]
            Body::Request { seq } => MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
                seq,
                target_system: ts,
                target_component: tc,
                mission_type: mt,
            }),
            Body::Ack {
                result: r,
                opaque_id,
            } => MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: ts,
                target_component: tc,
                mavtype: result(r),
                mission_type: mt,
                opaque_id,
            }),
            Body::Count { count, opaque_id } => MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: ts,
                target_component: tc,
                mission_type: mt,
                opaque_id,
            }),
            Body::ItemInt {
                seq,
                frame: f,
                command: c,
                current,
                autocontinue,
                params,
                x,
                y,
                z,
            } => MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                param1: params[0],
                param2: params[1],
                param3: params[2],
                param4: params[3],
                x,
                y,
                z,
                seq,
                command: command(c),
                target_system: ts,
                target_component: tc,
                frame: frame(f),
                current,
                autocontinue,
                mission_type: mt,
            }),
            #[allow(deprecated)]
            Body::Item {
                seq,
                frame: f,
                command: c,
                params,
                x,
                y,
                z,
            } => MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
                param1: params[0],
                param2: params[1],
                param3: params[2],
                param4: params[3],
                x,
                y,
                z,
                seq,
                command: command(c),
                target_system: ts,
                target_component: tc,
                frame: frame(f),
                current: 0,
                autocontinue: 1,
                mission_type: mt,
            }),
            Body::ClearAll => MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: ts,
                target_component: tc,
                mission_type: mt,
            }),
            Body::RequestList => MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                target_system: ts,
                target_component: tc,
                mission_type: mt,
            }),
            Body::Heartbeat => MavMessage::HEARTBEAT(HEARTBEAT_DATA::default()),
        };
        (self.from.pick(sender.0), msg)
    }
}

/// One step of a scripted exchange.
#[derive(Debug, Clone, Arbitrary)]
pub enum Step {
    /// A message arrives.
    Message(Msg),
    /// The armed timer expires (ground station) / this many ms pass (vehicle).
    Timeout(u16),
}

/// Which ground-station transaction to drive.
#[derive(Debug, Clone, Copy, Arbitrary)]
pub enum Which {
    /// Upload of `n` items (0..=40).
    Upload(u8),
    /// Download.
    Download,
    /// Clear.
    Clear,
}

fn endpoints() -> Endpoints {
    Endpoints {
        own_system: GCS.0,
        own_component: GCS.1,
        target_system: VEHICLE.0,
        target_component: VEHICLE.1,
    }
}

fn timing() -> Timing {
    Timing {
        timeout: Duration::from_millis(100),
        retries: 3,
    }
}

/// `n` distinct waypoints as wire items, seq 0..n.
pub fn wire_items(n: u8) -> Vec<MISSION_ITEM_INT_DATA> {
    (0..u16::from(n % 41))
        .map(|seq| MISSION_ITEM_INT_DATA {
            seq,
            x: -353_632_620 + i32::from(seq) * 100,
            y: 1_491_652_370,
            z: 10.0 + f32::from(seq),
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            target_system: VEHICLE.0,
            target_component: VEHICLE.1,
            autocontinue: 1,
            ..Default::default()
        })
        .collect()
}

/// Checks every action list a transaction returns: nothing after `Done`,
/// `Done` at most once, and no more than a handful of actions per input
/// (a hostile peer must not make one message fan out).
struct Checked {
    done: bool,
}

impl Checked {
    fn see<T: std::fmt::Debug>(&mut self, actions: &[Action<T>], check_ok: impl Fn(&T)) {
        assert!(
            actions.len() <= 6,
            "{} actions for one input",
            actions.len()
        );
        for a in actions {
            assert!(!self.done, "action after Done: {a:?}");
            if let Action::Done(r) = a {
                self.done = true;
                if let Ok(v) = r {
                    check_ok(v);
                }
            }
        }
    }
}

fn drive<T: Transaction>(
    t: &mut T,
    inputs: impl Iterator<Item = Option<(u8, MavMessage)>>,
    check_ok: impl Fn(&T::Output),
) where
    T::Output: std::fmt::Debug,
{
    let mut c = Checked { done: false };
    let first = t.start();
    c.see(&first, &check_ok);
    for input in inputs {
        let actions = match input {
            Some((from, msg)) => t.on_message(from, &msg),
            None => t.on_timeout(),
        };
        c.see(&actions, &check_ok);
    }
}

/// Drive one ground-station transaction with `inputs` (a message from a
/// system, or `None` for a timer expiry). A successful upload must report
/// the item count it was given; a successful download must hold items
/// numbered 0..n in order.
pub fn run_gcs(which: Which, inputs: impl Iterator<Item = Option<(u8, MavMessage)>>) {
    match which {
        Which::Upload(n) => {
            let items = wire_items(n);
            let count = items.len() as u16;
            let mut up = Upload::new(endpoints(), items, timing());
            drive(&mut up, inputs, |u| assert_eq!(u.count, count));
        }
        Which::Download => {
            let mut down = Download::new(endpoints(), timing());
            drive(&mut down, inputs, |d| {
                for (i, it) in d.items.iter().enumerate() {
                    assert_eq!(usize::from(it.seq), i, "download out of order");
                }
            });
        }
        Which::Clear => {
            let mut clear = Clear::new(endpoints(), timing());
            drive(&mut clear, inputs, |_| {});
        }
    }
}

/// A mock vehicle of either personality.
pub fn vehicle(px4: bool) -> MockVehicle {
    let personality = if px4 {
        Personality::Px4
    } else {
        Personality::ArduPilot
    };
    let mut cfg = MockConfig::new(personality);
    cfg.system = VEHICLE.0;
    cfg.component = VEHICLE.1;
    MockVehicle::new(cfg)
}

/// Feed one message (from transport peer `peer`) or a pause to the
/// vehicle, and check that a message never fans out and the store never
/// exceeds what MISSION_COUNT can describe or holds misnumbered items.
pub fn vehicle_step(
    v: &mut MockVehicle,
    now: &mut Duration,
    peer: u32,
    from: (u8, u8),
    msg: Option<&MavMessage>,
    pause_ms: u16,
) {
    let out = match msg {
        Some(m) => v.on_message(*now, peer, from, m),
        None => {
            *now += Duration::from_millis(u64::from(pause_ms));
            v.on_tick(*now)
        }
    };
    assert!(out.len() <= 8, "{} messages out for one input", out.len());
    let stored = v.stored_items();
    assert!(stored.len() <= usize::from(u16::MAX));
    for (i, it) in stored.iter().enumerate() {
        assert_eq!(usize::from(it.seq), i, "stored item {i} has seq {}", it.seq);
    }
    // Reading the mission back must work whatever was stored.
    let _ = v.mission();
}

/// Split fuzzer bytes: the first byte selects options, the rest is data.
pub fn split(data: &[u8]) -> (u8, &[u8]) {
    match data.split_first() {
        Some((b, rest)) => (*b, rest),
        None => (0, data),
    }
}
