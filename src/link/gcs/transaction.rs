//! The ground-station side of the MAVLink mission protocol as state
//! machines, and what its three transactions share: who talks to whom
//! ([`Endpoints`]), how long to wait and how often to ask again
//! ([`Timing`], [`ALIVE_RETRY_FACTOR`]), what a step returns ([`Action`],
//! [`Event`]) and the [`Transaction`] contract itself. The transactions are
//! [`super::upload`], [`super::download`] and [`super::clear`]; why one
//! fails is [`crate::link::error`].
//!
//! A transaction takes a message (or a timer expiry) and returns what to
//! do: messages to send, (re)arm the one timer, report an event, or finish.
//! No sockets, no clocks: the tokio driver ([`super::driver`]) and the
//! virtual-time simulator ([`crate::link::sim`]) run them the same way, and the
//! unit tests script every retry. Every transaction takes only messages from
//! its vehicle that are addressed to us (or broadcast) and about its own list
//! (mission, fence or rally points), and gives up after a bounded number of
//! re-sends without progress. The protocol is the MAVLink Mission Protocol
//! with the autopilots' habits from ArduPilot's and PX4's sources.

use crate::link::error::ProtocolError;
use crate::link::MavMessage;
use mavlink::dialects::ardupilotmega::MavMissionType;
use std::time::Duration;

/// Who we are and who we talk to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Endpoints {
    /// Our system id (255 by default).
    pub own_system: u8,
    /// Our component id (190, MAV_COMP_ID_MISSIONPLANNER).
    pub own_component: u8,
    /// The vehicle's system id, from its HEARTBEAT.
    pub target_system: u8,
    /// The vehicle's component id, from its HEARTBEAT.
    pub target_component: u8,
}

/// How long to wait for an answer and how often to ask again.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Timing {
    /// Wait this long for each answer (MAVLink's default: 1500 ms).
    pub timeout: Duration,
    /// Re-send at most this many times without progress (MAVLink: 5) on a
    /// silent link; [`ALIVE_RETRY_FACTOR`] times as many while the
    /// vehicle's messages (its HEARTBEAT) still arrive between timeouts.
    pub retries: u8,
}

impl Default for Timing {
    fn default() -> Self {
        Timing {
            timeout: Duration::from_millis(1500),
            retries: 5,
        }
    }
}

/// Something worth telling the user while a transaction runs.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// Items transferred so far (upload: sent at least once; download: received).
    Progress {
        /// Items done.
        done: u16,
        /// Items in the transfer.
        total: u16,
    },
    /// A timeout fired and the last message was sent again.
    Retry {
        /// What we were waiting for.
        waiting_for: String,
        /// Which retry this is (1-based).
        attempt: u8,
        /// The most we will make.
        of: u8,
    },
    /// The vehicle answered an item with the non-terminal INVALID_SEQUENCE.
    InvalidSequence,
    /// A message that does not fit the transfer was ignored.
    Ignored(String),
    /// The vehicle answered DENIED (busy, e.g. still in an earlier
    /// upload); the upload starts again after `wait`.
    Busy {
        /// Which retry this is (1-based).
        attempt: u8,
        /// The most we will make.
        of: u8,
        /// The back-off before it.
        wait: Duration,
    },
    /// The vehicle answered NO_SPACE, as ArduPilot does for a moment after
    /// it boots; the upload starts again after `wait`.
    NoSpace {
        /// How long we have waited for room so far.
        waited: Duration,
        /// The back-off before the next try.
        wait: Duration,
    },
}

/// What the runner must do next.
// Actions live for one step; boxing the message would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum Action<T> {
    /// Send this message to the vehicle.
    Send(MavMessage),
    /// (Re)arm the single timer: call `on_timeout` after this long unless a
    /// later `StartTimer` replaces it.
    StartTimer(Duration),
    /// Tell the user.
    Event(Event),
    /// The transaction is over; ignore further input.
    Done(Result<T, ProtocolError>),
}

/// A ground-station transaction: start, then feed messages and timer expiries.
pub trait Transaction {
    /// What a successful run yields.
    type Output;
    /// The first actions (send the opening message, arm the timer).
    fn start(&mut self) -> Vec<Action<Self::Output>>;
    /// A message from system `from_system` (any component).
    fn on_message(&mut self, from_system: u8, msg: &MavMessage) -> Vec<Action<Self::Output>>;
    /// The timer armed last expired.
    fn on_timeout(&mut self) -> Vec<Action<Self::Output>>;
    /// How long the whole transaction may run from its start, if that is
    /// bounded beyond the per-answer retries, and the error it ends with
    /// when it runs out. Asked again after every step.
    fn deadline(&self) -> Option<(std::time::Duration, crate::link::error::ProtocolError)> {
        None
    }
}

/// Is a vehicle message addressed to us (or broadcast) and from our vehicle?
pub(super) fn for_us(
    ep: &Endpoints,
    from_system: u8,
    target_system: u8,
    target_component: u8,
) -> bool {
    from_system == ep.target_system
        && (target_system == ep.own_system || target_system == 0)
        && (target_component == ep.own_component || target_component == 0)
}

/// The mission list: what a transaction is about unless `of_type` says otherwise.
pub(super) const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

/// On a live link (the vehicle was heard since the last timeout, e.g. its
/// HEARTBEAT) a transaction makes this many times `Timing::retries`
/// re-sends before giving up: a lossy link that still carries the
/// vehicle's messages is worth asking longer, a silent one is not.
pub(crate) const ALIVE_RETRY_FACTOR: u8 = 4;

/// Retry bookkeeping shared by the three machines.
#[derive(Debug, Clone)]
pub(super) struct Retries {
    pub(super) timing: Timing,
    attempt: u8,
    /// The vehicle sent something since the last timeout.
    heard: bool,
}

impl Retries {
    pub(super) fn new(timing: Timing) -> Self {
        Retries {
            timing,
            attempt: 0,
            heard: false,
        }
    }
    pub(super) fn progress(&mut self) {
        self.attempt = 0;
    }
    /// Note a message from `from` (anything: a HEARTBEAT will do).
    pub(super) fn hear(&mut self, from: u8, ep: &Endpoints) {
        if from == ep.target_system {
            self.heard = true;
        }
    }
    /// `Some(attempt)` when one more re-send after a timeout is allowed:
    /// up to `retries` on a silent link, up to `retries *
    /// ALIVE_RETRY_FACTOR` while the vehicle is heard between timeouts.
    pub(super) fn next_after_timeout(&mut self) -> Option<u8> {
        let heard = std::mem::take(&mut self.heard);
        if self.attempt < self.timing.retries || (heard && self.attempt < self.alive_limit()) {
            self.attempt += 1;
            Some(self.attempt)
        } else {
            None
        }
    }
    fn alive_limit(&self) -> u8 {
        self.timing.retries.saturating_mul(ALIVE_RETRY_FACTOR)
    }
    /// The bound shown with a retry: the silent-link one until it is passed.
    pub(super) fn shown_limit(&self) -> u8 {
        if self.attempt > self.timing.retries {
            self.alive_limit()
        } else {
            self.timing.retries
        }
    }
    /// `Some(attempt)` when one more re-send is allowed.
    pub(super) fn next(&mut self) -> Option<u8> {
        if self.attempt >= self.timing.retries {
            None
        } else {
            self.attempt += 1;
            Some(self.attempt)
        }
    }
    /// Sends made so far: the first try plus the retries.
    pub(super) fn attempts(&self) -> u8 {
        self.attempt.saturating_add(1)
    }
    pub(super) fn timeout<T>(&self, waiting_for: String) -> Action<T> {
        Action::Done(Err(ProtocolError::Timeout {
            waiting_for,
            attempts: self.attempts(),
            timeout_ms: self.timing.timeout.as_millis() as u64,
        }))
    }
}

#[cfg(test)]
pub(crate) mod tests {
    //! Scripting helpers for the transactions' unit tests, and the retry
    //! policy's own tests.
    use super::*;
    use mavlink::dialects::ardupilotmega::{
        MavCmd, MavMissionResult, MISSION_ACK_DATA, MISSION_ITEM_INT_DATA,
    };

    pub(crate) const EP: Endpoints = Endpoints {
        own_system: 255,
        own_component: 190,
        target_system: 1,
        target_component: 1,
    };
    pub(crate) const T: Timing = Timing {
        timeout: Duration::from_millis(100),
        retries: 3,
    };

    pub(crate) fn items(n: u16) -> Vec<MISSION_ITEM_INT_DATA> {
        (0..n)
            .map(|seq| MISSION_ITEM_INT_DATA {
                seq,
                command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                x: 470_000_000 + i32::from(seq),
                y: 80_000_000,
                z: 10.0 + f32::from(seq),
                ..Default::default()
            })
            .collect()
    }

    pub(crate) fn vehicle_ack(result: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 190,
            mavtype: result,
            mission_type: MISSION,
            opaque_id: 77,
        })
    }

    pub(crate) fn sent<T>(actions: &[Action<T>]) -> Vec<MavMessage> {
        actions
            .iter()
            .filter_map(|a| match a {
                Action::Send(m) => Some(m.clone()),
                _ => None,
            })
            .collect()
    }

    pub(crate) fn done<T: Clone>(actions: &[Action<T>]) -> Option<Result<T, ProtocolError>> {
        actions.iter().find_map(|a| match a {
            Action::Done(r) => Some(r.clone()),
            _ => None,
        })
    }
}
