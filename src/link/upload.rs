//! The ground-station side of the MAVLink mission protocol as state machines:
//! upload, download and clear. Each takes a message (or a timer expiry) and
//! returns what to do: messages to send, (re)arm the one timer, report an
//! event, or finish. No sockets, no clocks: the tokio driver
//! ([`super::driver`]) and the virtual-time simulator ([`super::sim`]) run
//! them the same way, and the unit tests below script every retry.
//!
//! Protocol (MAVLink Mission Protocol, with the autopilots' habits from
//! ArduPilot's and PX4's sources):
//! - upload: MISSION_COUNT, then answer each MISSION_REQUEST_INT or legacy
//!   MISSION_REQUEST (ArduPilot still sends those) with MISSION_ITEM_INT, a
//!   repeated request again (our reply was lost), until MISSION_ACK. A
//!   timeout re-sends COUNT (no request yet) or the last item. ArduPilot's
//!   INVALID_SEQUENCE ACK is not terminal. Any other non-ACCEPTED ACK ends
//!   the upload with its MAV_MISSION_RESULT name.
//! - download: MISSION_REQUEST_LIST, MISSION_COUNT, MISSION_REQUEST_INT per
//!   item in order, final MISSION_ACK from us.
//! - clear: MISSION_CLEAR_ALL, MISSION_ACK.

use super::MavMessage;
use mavlink::dialects::ardupilotmega::{
    MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA,
    MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
};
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

/// Why a transaction failed.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum ProtocolError {
    /// The vehicle ended the transfer with an error MISSION_ACK.
    #[error("the vehicle rejected the {operation}: {} ({})", result_name(*.result), result_meaning(*.result))]
    Rejected {
        /// upload, download or clear.
        operation: &'static str,
        /// The MAV_MISSION_RESULT it sent.
        result: MavMissionResult,
    },
    /// Every item went out but the vehicle's verdict never came (the final
    /// ACK was lost, and ArduPilot answers the repeated last item with
    /// MAV_MISSION_ERROR because its upload is over): only a download can
    /// tell what the vehicle holds.
    #[error("the vehicle took every item but did not confirm the upload: {detail}")]
    Unconfirmed {
        /// What happened instead of the ACK.
        detail: String,
    },
    /// The vehicle kept requesting items far beyond what the mission needs.
    #[error("the vehicle requested items {requests} times for a {count}-item upload without accepting it; giving up")]
    Runaway {
        /// Requests answered.
        requests: u32,
        /// Items in the upload.
        count: u16,
    },
    /// No answer after every retry.
    #[error("no {waiting_for} from the vehicle after {attempts} attempts of {timeout_ms} ms each")]
    Timeout {
        /// The message we were waiting for.
        waiting_for: String,
        /// Sends made (first try plus retries).
        attempts: u8,
        /// The per-attempt timeout.
        timeout_ms: u64,
    },
}

/// A MAV_MISSION_RESULT as its name in common.xml, e.g. `MAV_MISSION_DENIED`.
pub fn result_name(r: MavMissionResult) -> String {
    format!("{r:?}")
}

/// Every MAV_MISSION_RESULT, in number order.
pub fn all_results() -> impl Iterator<Item = MavMissionResult> {
    (0u32..=15).filter_map(<MavMissionResult as num_traits::FromPrimitive>::from_u32)
}

/// Parse `MAV_MISSION_DENIED`, `DENIED` (any case) or `14`.
pub fn parse_result(s: &str) -> Option<MavMissionResult> {
    if let Ok(n) = s.parse::<u32>() {
        return <MavMissionResult as num_traits::FromPrimitive>::from_u32(n);
    }
    let want = s.to_ascii_uppercase();
    all_results().find(|r| {
        let name = result_name(*r);
        name == want || name.strip_prefix("MAV_MISSION_") == Some(want.as_str())
    })
}

/// What a MAV_MISSION_RESULT means, in a few words for the user.
pub fn result_meaning(r: MavMissionResult) -> &'static str {
    use MavMissionResult::*;
    match r {
        MAV_MISSION_ACCEPTED => "accepted",
        MAV_MISSION_ERROR => "generic error",
        MAV_MISSION_UNSUPPORTED_FRAME => "a coordinate frame is not supported",
        MAV_MISSION_UNSUPPORTED => "a command is not supported",
        MAV_MISSION_NO_SPACE => "the mission does not fit in the vehicle's storage",
        MAV_MISSION_INVALID => "a parameter is invalid",
        MAV_MISSION_INVALID_PARAM1 => "param1 is invalid",
        MAV_MISSION_INVALID_PARAM2 => "param2 is invalid",
        MAV_MISSION_INVALID_PARAM3 => "param3 is invalid",
        MAV_MISSION_INVALID_PARAM4 => "param4 is invalid",
        MAV_MISSION_INVALID_PARAM5_X => "x / latitude is invalid",
        MAV_MISSION_INVALID_PARAM6_Y => "y / longitude is invalid",
        MAV_MISSION_INVALID_PARAM7 => "z / altitude is invalid",
        MAV_MISSION_INVALID_SEQUENCE => "an item arrived out of sequence",
        MAV_MISSION_DENIED => "the vehicle is busy, e.g. another ground station is uploading",
        MAV_MISSION_OPERATION_CANCELLED => "the vehicle cancelled the transfer",
    }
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
}

/// Is a vehicle message addressed to us (or broadcast) and from our vehicle?
fn for_us(ep: &Endpoints, from_system: u8, target_system: u8, target_component: u8) -> bool {
    from_system == ep.target_system
        && (target_system == ep.own_system || target_system == 0)
        && (target_component == ep.own_component || target_component == 0)
}

const MISSION: MavMissionType = MavMissionType::MAV_MISSION_TYPE_MISSION;

fn ack(ep: &Endpoints, result: MavMissionResult, mission_type: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: ep.target_system,
        target_component: ep.target_component,
        mavtype: result,
        mission_type,
        opaque_id: 0,
    })
}

/// On a live link (the vehicle was heard since the last timeout, e.g. its
/// HEARTBEAT) a transaction makes this many times `Timing::retries`
/// re-sends before giving up: a lossy link that still carries the
/// vehicle's messages is worth asking longer, a silent one is not.
pub const ALIVE_RETRY_FACTOR: u8 = 4;

/// Retry bookkeeping shared by the three machines.
#[derive(Debug, Clone)]
struct Retries {
    timing: Timing,
    attempt: u8,
    /// The vehicle sent something since the last timeout.
    heard: bool,
}

impl Retries {
    fn new(timing: Timing) -> Self {
        Retries {
            timing,
            attempt: 0,
            heard: false,
        }
    }
    fn progress(&mut self) {
        self.attempt = 0;
    }
    /// Note a message from `from` (anything: a HEARTBEAT will do).
    fn hear(&mut self, from: u8, ep: &Endpoints) {
        if from == ep.target_system {
            self.heard = true;
        }
    }
    /// `Some(attempt)` when one more re-send after a timeout is allowed:
    /// up to `retries` on a silent link, up to `retries *
    /// ALIVE_RETRY_FACTOR` while the vehicle is heard between timeouts.
    fn next_after_timeout(&mut self) -> Option<u8> {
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
    fn shown_limit(&self) -> u8 {
        if self.attempt > self.timing.retries {
            self.alive_limit()
        } else {
            self.timing.retries
        }
    }
    /// `Some(attempt)` when one more re-send is allowed.
    fn next(&mut self) -> Option<u8> {
        if self.attempt >= self.timing.retries {
            None
        } else {
            self.attempt += 1;
            Some(self.attempt)
        }
    }
    fn timeout<T>(&self, waiting_for: String) -> Action<T> {
        Action::Done(Err(ProtocolError::Timeout {
            waiting_for,
            attempts: self.attempt.saturating_add(1),
            timeout_ms: self.timing.timeout.as_millis() as u64,
        }))
    }
}

fn attempt_count(r: &Retries) -> u8 {
    r.attempt.saturating_add(1)
}

/// What a successful upload reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Uploaded {
    /// Items sent, including ArduPilot's home.
    pub count: u16,
    /// The vehicle's opaque_id for the stored plan (0 = not reported).
    pub opaque_id: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum UpPhase {
    Counting,
    Sending,
    Finished,
}

/// Upload of a list of wire items (already numbered 0..n, home included).
#[derive(Debug, Clone)]
pub struct Upload {
    ep: Endpoints,
    /// Which list: mission, fence or rally points.
    mission_type: MavMissionType,
    items: Vec<MISSION_ITEM_INT_DATA>,
    retries: Retries,
    phase: UpPhase,
    last_sent: Option<u16>,
    /// Which items went out at least once, and how many.
    sent: Vec<bool>,
    sent_count: u16,
    alive_resets: u16,
    answered: u32,
}

impl Upload {
    /// The same transaction on the list of `mission_type` (fence or
    /// rally points; the mission by default).
    pub fn of_type(mut self, mission_type: MavMissionType) -> Self {
        self.mission_type = mission_type;
        self
    }

    /// An upload of `items` (seq must be 0..n; use [`super::items::to_wire`]).
    pub fn new(ep: Endpoints, items: Vec<MISSION_ITEM_INT_DATA>, timing: Timing) -> Self {
        Upload {
            ep,
            mission_type: MISSION,
            sent: vec![false; items.len()],
            items,
            retries: Retries::new(timing),
            phase: UpPhase::Counting,
            last_sent: None,
            sent_count: 0,
            alive_resets: 0,
            answered: 0,
        }
    }

    fn count(&self) -> u16 {
        self.items.len() as u16
    }

    fn count_msg(&self) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.count(),
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            mission_type: self.mission_type,
            opaque_id: 0,
        })
    }

    fn item_msg(&self, seq: u16) -> Option<MavMessage> {
        self.items.get(usize::from(seq)).map(|it| {
            MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                seq,
                target_system: self.ep.target_system,
                target_component: self.ep.target_component,
                mission_type: self.mission_type,
                // As QGroundControl does: seq 0 is flagged current.
                current: u8::from(seq == 0),
                ..it.clone()
            })
        })
    }

    fn on_request(&mut self, seq: u16) -> Vec<Action<Uploaded>> {
        let Some(msg) = self.item_msg(seq) else {
            return vec![Action::Event(Event::Ignored(format!(
                "request for item {seq} of a {}-item mission",
                self.count()
            )))];
        };
        // Requests reset the retry count, so a vehicle that asks forever
        // would keep us forever: cap the items answered per upload.
        self.answered += 1;
        let cap =
            (u32::from(self.count()) + 1) * (u32::from(self.retries.timing.retries) + 1) * 4 + 64;
        if self.answered > cap {
            self.phase = UpPhase::Finished;
            return vec![Action::Done(Err(ProtocolError::Runaway {
                requests: self.answered - 1,
                count: self.count(),
            }))];
        }
        self.phase = UpPhase::Sending;
        self.last_sent = Some(seq);
        self.retries.progress();
        let mut out = vec![
            Action::Send(msg),
            Action::StartTimer(self.retries.timing.timeout),
        ];
        if let Some(flag) = self.sent.get_mut(usize::from(seq)).filter(|f| !**f) {
            *flag = true;
            self.sent_count += 1;
            out.push(Action::Event(Event::Progress {
                done: self.sent_count,
                total: self.count(),
            }));
        }
        out
    }
}

impl Transaction for Upload {
    type Output = Uploaded;

    fn start(&mut self) -> Vec<Action<Uploaded>> {
        vec![
            Action::Send(self.count_msg()),
            Action::StartTimer(self.retries.timing.timeout),
            Action::Event(Event::Progress {
                done: 0,
                total: self.count(),
            }),
        ]
    }

    #[allow(deprecated)] // ArduPilot still requests with MISSION_REQUEST
    fn on_message(&mut self, from: u8, msg: &MavMessage) -> Vec<Action<Uploaded>> {
        self.retries.hear(from, &self.ep);
        if self.phase == UpPhase::Finished {
            return Vec::new();
        }
        match msg {
            MavMessage::MISSION_REQUEST_INT(m)
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                self.on_request(m.seq)
            }
            MavMessage::MISSION_REQUEST(m)
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                self.on_request(m.seq)
            }
            MavMessage::MISSION_ACK(m)
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                use MavMissionResult::*;
                match m.mavtype {
                    MAV_MISSION_ACCEPTED => {
                        // An ACCEPTED before the last item went out belongs to
                        // some earlier transfer; only the vehicle's verdict on
                        // ours ends the upload.
                        if self.count() == 0 || self.sent_count == self.count() {
                            self.phase = UpPhase::Finished;
                            vec![Action::Done(Ok(Uploaded {
                                count: self.count(),
                                opaque_id: m.opaque_id,
                            }))]
                        } else {
                            vec![Action::Event(Event::Ignored(format!(
                                "MISSION_ACK ACCEPTED after only {} of {} items",
                                self.sent_count,
                                self.count()
                            )))]
                        }
                    }
                    MAV_MISSION_INVALID_SEQUENCE => {
                        // ArduPilot's answer to an item it already has: it
                        // is alive and will re-request (after ~1 s) what it
                        // wants. Do not give up on it while it answers, up
                        // to a bound, so a short --timeout-ms cannot outrun
                        // its re-request timer.
                        if self.alive_resets < u16::from(self.retries.timing.retries) * 4 {
                            self.alive_resets += 1;
                            self.retries.progress();
                        }
                        vec![Action::Event(Event::InvalidSequence)]
                    }
                    // After the last item went out, ERROR is what ArduPilot
                    // says to an item once its upload is over (a repeated
                    // or duplicated last item): the verdict is ambiguous.
                    MAV_MISSION_ERROR if self.sent_count == self.count() => {
                        self.phase = UpPhase::Finished;
                        vec![Action::Done(Err(ProtocolError::Unconfirmed {
                            detail: "after the last item it answered MAV_MISSION_ERROR, which is \
                                     ArduPilot's reply to an item once its upload is over \
                                     (probably complete, its ACK lost)"
                                .to_string(),
                        }))]
                    }
                    result => {
                        self.phase = UpPhase::Finished;
                        vec![Action::Done(Err(ProtocolError::Rejected {
                            operation: "upload",
                            result,
                        }))]
                    }
                }
            }
            _ => Vec::new(),
        }
    }

    fn on_timeout(&mut self) -> Vec<Action<Uploaded>> {
        if self.phase == UpPhase::Finished {
            return Vec::new();
        }
        // Once every item has gone out, only the ACK is missing: re-send the
        // final item (vehicles re-ACK a repeated last item), not whichever
        // item a late duplicate request asked for last.
        let last_sent = if self.sent_count == self.count() && self.count() > 0 {
            Some(self.count() - 1)
        } else {
            self.last_sent
        };
        let waiting_for = match (self.phase, last_sent) {
            (UpPhase::Sending, Some(s)) if s + 1 == self.count() => {
                format!("MISSION_ACK after item {s}")
            }
            (UpPhase::Sending, Some(s)) => format!("MISSION_REQUEST for item {}", s + 1),
            _ => "MISSION_REQUEST after MISSION_COUNT".to_string(),
        };
        let all_sent = self.sent_count == self.count() && self.count() > 0;
        let Some(attempt) = self.retries.next_after_timeout() else {
            self.phase = UpPhase::Finished;
            if all_sent {
                return vec![Action::Done(Err(ProtocolError::Unconfirmed {
                    detail: format!(
                        "no MISSION_ACK after the last item in {} attempts of {} ms",
                        attempt_count(&self.retries),
                        self.retries.timing.timeout.as_millis()
                    ),
                }))];
            }
            return vec![self.retries.timeout(waiting_for)];
        };
        let resend = match (self.phase, last_sent) {
            (UpPhase::Sending, Some(s)) => self.item_msg(s),
            _ => Some(self.count_msg()),
        };
        let mut out: Vec<Action<Uploaded>> = resend.into_iter().map(Action::Send).collect();
        out.push(Action::StartTimer(self.retries.timing.timeout));
        out.push(Action::Event(Event::Retry {
            waiting_for,
            attempt,
            of: self.retries.shown_limit(),
        }));
        out
    }
}

/// What a download yields.
#[derive(Debug, Clone, PartialEq)]
pub struct Downloaded {
    /// The items in seq order (home included on ArduPilot).
    pub items: Vec<MISSION_ITEM_INT_DATA>,
    /// The vehicle's opaque_id from MISSION_COUNT (0 = not reported).
    pub opaque_id: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DownPhase {
    Listing,
    Receiving { count: u16 },
    Finished,
}

/// Download of the vehicle's mission.
#[derive(Debug, Clone)]
pub struct Download {
    ep: Endpoints,
    /// Which list: mission, fence or rally points.
    mission_type: MavMissionType,
    retries: Retries,
    phase: DownPhase,
    items: Vec<MISSION_ITEM_INT_DATA>,
    opaque_id: u32,
}

impl Download {
    /// The same transaction on the list of `mission_type` (fence or
    /// rally points; the mission by default).
    pub fn of_type(mut self, mission_type: MavMissionType) -> Self {
        self.mission_type = mission_type;
        self
    }

    /// Items received so far (the next one asked for has this seq).
    pub fn received(&self) -> usize {
        self.items.len()
    }

    /// A download from the vehicle in `ep`.
    pub fn new(ep: Endpoints, timing: Timing) -> Self {
        Download {
            ep,
            mission_type: MISSION,
            retries: Retries::new(timing),
            phase: DownPhase::Listing,
            items: Vec::new(),
            opaque_id: 0,
        }
    }

    fn list_msg(&self) -> MavMessage {
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            mission_type: self.mission_type,
        })
    }

    fn request_msg(&self, seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            mission_type: self.mission_type,
        })
    }

    fn on_item(&mut self, count: u16, m: MISSION_ITEM_INT_DATA) -> Vec<Action<Downloaded>> {
        let next = self.items.len() as u16;
        if m.seq != next {
            // A duplicate of an item we have, or one overtaking the one we
            // asked for: the timer asks again if need be.
            return vec![Action::Event(Event::Ignored(format!(
                "MISSION_ITEM_INT {} while waiting for {next}",
                m.seq
            )))];
        }
        self.items.push(m);
        self.retries.progress();
        let done = next + 1;
        let mut out = vec![Action::Event(Event::Progress { done, total: count })];
        if done == count {
            out.extend(self.finish());
        } else {
            out.push(Action::Send(self.request_msg(done)));
            out.push(Action::StartTimer(self.retries.timing.timeout));
        }
        out
    }

    fn finish(&mut self) -> Vec<Action<Downloaded>> {
        self.phase = DownPhase::Finished;
        vec![
            Action::Send(ack(
                &self.ep,
                MavMissionResult::MAV_MISSION_ACCEPTED,
                self.mission_type,
            )),
            Action::Done(Ok(Downloaded {
                items: std::mem::take(&mut self.items),
                opaque_id: self.opaque_id,
            })),
        ]
    }
}

impl Transaction for Download {
    type Output = Downloaded;

    fn start(&mut self) -> Vec<Action<Downloaded>> {
        vec![
            Action::Send(self.list_msg()),
            Action::StartTimer(self.retries.timing.timeout),
        ]
    }

    #[allow(deprecated)] // older vehicles still send MISSION_ITEM
    fn on_message(&mut self, from: u8, msg: &MavMessage) -> Vec<Action<Downloaded>> {
        self.retries.hear(from, &self.ep);
        match (self.phase, msg) {
            (DownPhase::Listing, MavMessage::MISSION_COUNT(m))
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                self.opaque_id = m.opaque_id;
                self.retries.progress();
                if m.count == 0 {
                    return self.finish();
                }
                self.phase = DownPhase::Receiving { count: m.count };
                vec![
                    Action::Send(self.request_msg(0)),
                    Action::StartTimer(self.retries.timing.timeout),
                    Action::Event(Event::Progress {
                        done: 0,
                        total: m.count,
                    }),
                ]
            }
            (DownPhase::Receiving { count }, MavMessage::MISSION_ITEM_INT(m))
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                self.on_item(count, m.clone())
            }
            // Older vehicles answer MISSION_REQUEST_INT with the float
            // MISSION_ITEM; take it, in MISSION_ITEM_INT form.
            (DownPhase::Receiving { count }, MavMessage::MISSION_ITEM(m))
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                let global = matches!(m.frame as u8, 0 | 3 | 5 | 6 | 10 | 11);
                let scale = |v: f32| {
                    if global {
                        super::items::deg_to_e7(f64::from(v))
                    } else {
                        v as i32
                    }
                };
                let item = MISSION_ITEM_INT_DATA {
                    param1: m.param1,
                    param2: m.param2,
                    param3: m.param3,
                    param4: m.param4,
                    x: scale(m.x),
                    y: scale(m.y),
                    z: m.z,
                    seq: m.seq,
                    command: m.command,
                    target_system: m.target_system,
                    target_component: m.target_component,
                    frame: m.frame,
                    current: m.current,
                    autocontinue: m.autocontinue,
                    mission_type: m.mission_type,
                };
                self.on_item(count, item)
            }
            (DownPhase::Listing | DownPhase::Receiving { .. }, MavMessage::MISSION_ACK(m))
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type
                    && m.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                    && m.mavtype != MavMissionResult::MAV_MISSION_INVALID_SEQUENCE =>
            {
                // An error ACK may be a stale answer to an earlier transfer
                // (ArduPilot's ERROR for a late duplicate item): ask again,
                // and believe it when it keeps coming.
                let Some(attempt) = self.retries.next() else {
                    self.phase = DownPhase::Finished;
                    return vec![Action::Done(Err(ProtocolError::Rejected {
                        operation: "download",
                        result: m.mavtype,
                    }))];
                };
                let resend = match self.phase {
                    DownPhase::Receiving { .. } => self.request_msg(self.items.len() as u16),
                    _ => self.list_msg(),
                };
                vec![
                    Action::Send(resend),
                    Action::StartTimer(self.retries.timing.timeout),
                    Action::Event(Event::Retry {
                        waiting_for: format!("answer other than {}", result_name(m.mavtype)),
                        attempt,
                        of: self.retries.timing.retries,
                    }),
                ]
            }
            _ => Vec::new(),
        }
    }

    fn on_timeout(&mut self) -> Vec<Action<Downloaded>> {
        let (waiting_for, resend) = match self.phase {
            DownPhase::Finished => return Vec::new(),
            DownPhase::Listing => (
                "MISSION_COUNT after MISSION_REQUEST_LIST".to_string(),
                self.list_msg(),
            ),
            DownPhase::Receiving { .. } => {
                let next = self.items.len() as u16;
                (format!("MISSION_ITEM_INT {next}"), self.request_msg(next))
            }
        };
        let Some(attempt) = self.retries.next_after_timeout() else {
            self.phase = DownPhase::Finished;
            return vec![self.retries.timeout(waiting_for)];
        };
        vec![
            Action::Send(resend),
            Action::StartTimer(self.retries.timing.timeout),
            Action::Event(Event::Retry {
                waiting_for,
                attempt,
                of: self.retries.shown_limit(),
            }),
        ]
    }
}

/// MISSION_CLEAR_ALL until the vehicle ACKs.
#[derive(Debug, Clone)]
pub struct Clear {
    ep: Endpoints,
    /// Which list: mission, fence or rally points.
    mission_type: MavMissionType,
    retries: Retries,
    finished: bool,
}

impl Clear {
    /// The same transaction on the list of `mission_type` (fence or
    /// rally points; the mission by default).
    pub fn of_type(mut self, mission_type: MavMissionType) -> Self {
        self.mission_type = mission_type;
        self
    }

    /// A clear of the vehicle's mission.
    pub fn new(ep: Endpoints, timing: Timing) -> Self {
        Clear {
            ep,
            mission_type: MISSION,
            retries: Retries::new(timing),
            finished: false,
        }
    }

    fn msg(&self) -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            mission_type: self.mission_type,
        })
    }
}

impl Transaction for Clear {
    type Output = ();

    fn start(&mut self) -> Vec<Action<()>> {
        vec![
            Action::Send(self.msg()),
            Action::StartTimer(self.retries.timing.timeout),
        ]
    }

    fn on_message(&mut self, from: u8, msg: &MavMessage) -> Vec<Action<()>> {
        self.retries.hear(from, &self.ep);
        match msg {
            MavMessage::MISSION_ACK(m)
                if !self.finished
                    && for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                match m.mavtype {
                    MavMissionResult::MAV_MISSION_ACCEPTED => {
                        self.finished = true;
                        vec![Action::Done(Ok(()))]
                    }
                    MavMissionResult::MAV_MISSION_INVALID_SEQUENCE => Vec::new(),
                    // Possibly stale (see Download): believe it when it repeats.
                    result => match self.retries.next() {
                        None => {
                            self.finished = true;
                            vec![Action::Done(Err(ProtocolError::Rejected {
                                operation: "clear",
                                result,
                            }))]
                        }
                        Some(attempt) => vec![
                            Action::Send(self.msg()),
                            Action::StartTimer(self.retries.timing.timeout),
                            Action::Event(Event::Retry {
                                waiting_for: format!(
                                    "an answer other than {}",
                                    result_name(result)
                                ),
                                attempt,
                                of: self.retries.timing.retries,
                            }),
                        ],
                    },
                }
            }
            _ => Vec::new(),
        }
    }

    fn on_timeout(&mut self) -> Vec<Action<()>> {
        if self.finished {
            return Vec::new();
        }
        let waiting_for = "MISSION_ACK after MISSION_CLEAR_ALL".to_string();
        let Some(attempt) = self.retries.next_after_timeout() else {
            self.finished = true;
            return vec![self.retries.timeout(waiting_for)];
        };
        vec![
            Action::Send(self.msg()),
            Action::StartTimer(self.retries.timing.timeout),
            Action::Event(Event::Retry {
                waiting_for,
                attempt,
                of: self.retries.shown_limit(),
            }),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::MavCmd;
    #[allow(deprecated)]
    use mavlink::dialects::ardupilotmega::MISSION_REQUEST_DATA;

    const EP: Endpoints = Endpoints {
        own_system: 255,
        own_component: 190,
        target_system: 1,
        target_component: 1,
    };
    const T: Timing = Timing {
        timeout: Duration::from_millis(100),
        retries: 3,
    };

    fn items(n: u16) -> Vec<MISSION_ITEM_INT_DATA> {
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

    fn req_int(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 255,
            target_component: 190,
            mission_type: MISSION,
        })
    }

    #[allow(deprecated)]
    fn req_legacy(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq,
            target_system: 255,
            target_component: 190,
            mission_type: MISSION,
        })
    }

    fn vehicle_ack(result: MavMissionResult) -> MavMessage {
        MavMessage::MISSION_ACK(MISSION_ACK_DATA {
            target_system: 255,
            target_component: 190,
            mavtype: result,
            mission_type: MISSION,
            opaque_id: 77,
        })
    }

    fn sent<T>(actions: &[Action<T>]) -> Vec<MavMessage> {
        actions
            .iter()
            .filter_map(|a| match a {
                Action::Send(m) => Some(m.clone()),
                _ => None,
            })
            .collect()
    }

    fn sent_item_seq<T>(actions: &[Action<T>]) -> Option<u16> {
        sent(actions).iter().find_map(|m| match m {
            MavMessage::MISSION_ITEM_INT(i) => Some(i.seq),
            _ => None,
        })
    }

    fn done<T: Clone>(actions: &[Action<T>]) -> Option<Result<T, ProtocolError>> {
        actions.iter().find_map(|a| match a {
            Action::Done(r) => Some(r.clone()),
            _ => None,
        })
    }

    #[test]
    fn uploads_answering_request_int_and_legacy_request_with_item_int() {
        let mut up = Upload::new(EP, items(3), T);
        let a = up.start();
        assert!(
            matches!(&sent(&a)[0], MavMessage::MISSION_COUNT(c) if c.count == 3 && c.target_system == 1)
        );
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(0))), Some(0));
        assert_eq!(sent_item_seq(&up.on_message(1, &req_legacy(1))), Some(1));
        let a = up.on_message(1, &req_int(2));
        assert!(
            matches!(&sent(&a)[0], MavMessage::MISSION_ITEM_INT(i) if i.seq == 2 && i.z == 12.0 && i.target_system == 1)
        );
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert_eq!(
            done(&a),
            Some(Ok(Uploaded {
                count: 3,
                opaque_id: 77
            }))
        );
        // Anything after the end is ignored.
        assert!(up.on_message(1, &req_int(0)).is_empty());
        assert!(up.on_timeout().is_empty());
    }

    #[test]
    fn resends_count_until_the_retries_run_out() {
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        for attempt in 1..=3 {
            let a = up.on_timeout();
            assert!(
                matches!(&sent(&a)[0], MavMessage::MISSION_COUNT(_)),
                "attempt {attempt}"
            );
            assert!(a.iter().any(|x| matches!(x, Action::Event(Event::Retry { attempt: n, of: 3, .. }) if *n == attempt)));
        }
        let a = up.on_timeout();
        match done(&a) {
            Some(Err(e @ ProtocolError::Timeout { attempts: 4, .. })) => {
                assert!(
                    e.to_string()
                        .contains("MISSION_REQUEST after MISSION_COUNT"),
                    "{e}"
                )
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn answers_a_repeated_request_again_and_resends_the_last_item_on_timeout() {
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(0))), Some(0));
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(0))), Some(0));
        assert_eq!(sent_item_seq(&up.on_timeout()), Some(0));
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(1))), Some(1));
        // The ACK is lost: the last item goes again, then the late ACK ends it.
        assert_eq!(sent_item_seq(&up.on_timeout()), Some(1));
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(matches!(done(&a), Some(Ok(_))));
    }

    #[test]
    fn a_late_duplicate_request_does_not_hide_the_missing_ack() {
        let mut up = Upload::new(EP, items(3), T);
        up.start();
        for seq in [0, 1, 2, 1] {
            up.on_message(1, &req_int(seq));
        }
        // The ACK was lost; the re-send must be the last item, which the
        // vehicle answers with its ACK again.
        let a = up.on_timeout();
        assert_eq!(sent_item_seq(&a), Some(2));
        assert!(a.iter().any(|x| matches!(x, Action::Event(Event::Retry { waiting_for, .. }) if waiting_for.contains("MISSION_ACK"))));
    }

    #[test]
    fn a_lost_final_ack_is_unconfirmed_not_rejected() {
        // ArduPilot: the repeated last item gets MAV_MISSION_ERROR.
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        up.on_message(1, &req_int(0));
        up.on_message(1, &req_int(1));
        assert_eq!(sent_item_seq(&up.on_timeout()), Some(1));
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ERROR));
        assert!(
            matches!(done(&a), Some(Err(ProtocolError::Unconfirmed { .. }))),
            "{a:?}"
        );
        // ERROR before the last item went out is a real rejection.
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        up.on_message(1, &req_int(0));
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ERROR));
        assert!(
            matches!(done(&a), Some(Err(ProtocolError::Rejected { .. }))),
            "{a:?}"
        );
        // Silence after the last item: unconfirmed too.
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        up.on_message(1, &req_int(0));
        up.on_message(1, &req_int(1));
        let mut end = None;
        for _ in 0..10 {
            if let Some(r) = done(&up.on_timeout()) {
                end = Some(r);
                break;
            }
        }
        assert!(
            matches!(end, Some(Err(ProtocolError::Unconfirmed { .. }))),
            "{end:?}"
        );
    }

    #[test]
    fn a_vehicle_that_never_stops_asking_is_given_up_on() {
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        let mut end = None;
        for i in 0..10_000 {
            if let Some(r) = done(&up.on_message(1, &req_int(i % 2))) {
                end = Some(r);
                break;
            }
        }
        let e = end.expect("gave up").unwrap_err();
        assert!(matches!(e, ProtocolError::Runaway { count: 2, .. }), "{e}");
    }

    #[test]
    fn survives_invalid_sequence_and_reordered_requests() {
        let mut up = Upload::new(EP, items(3), T);
        up.start();
        up.on_message(1, &req_int(0));
        let a = up.on_message(
            1,
            &vehicle_ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
        );
        assert_eq!(a, vec![Action::Event(Event::InvalidSequence)]);
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(2))), Some(2));
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(1))), Some(1));
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(matches!(done(&a), Some(Ok(_))));
    }

    #[test]
    fn invalid_sequence_keeps_a_slow_re_requesting_vehicle_alive_within_a_bound() {
        let mut up = Upload::new(EP, items(3), T);
        up.start();
        up.on_message(1, &req_int(0));
        let inv = vehicle_ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
        // Each timeout re-sends item 0, the vehicle answers INVALID_SEQUENCE:
        // far more timeouts than `retries` without failing...
        for _ in 0..3 * 4 {
            assert!(done(&up.on_timeout()).is_none());
            up.on_message(1, &inv);
        }
        // ...until the bound is used up; then the retries run out as on
        // any link the vehicle is heard on.
        for _ in 0..3 * usize::from(ALIVE_RETRY_FACTOR) {
            assert!(done(&up.on_timeout()).is_none());
            up.on_message(1, &inv);
        }
        assert!(matches!(
            done(&up.on_timeout()),
            Some(Err(ProtocolError::Timeout { .. }))
        ));
    }

    #[test]
    fn a_silent_link_gives_up_after_retries_a_heard_one_after_four_times_as_many() {
        let heartbeat = MavMessage::HEARTBEAT(Default::default());
        for heard in [false, true] {
            let mut d = Download::new(EP, T);
            d.start();
            let mut timeouts = 0;
            loop {
                if heard {
                    d.on_message(1, &heartbeat);
                }
                timeouts += 1;
                if done(&d.on_timeout()).is_some() {
                    break;
                }
            }
            let want = if heard {
                3 * usize::from(ALIVE_RETRY_FACTOR) + 1
            } else {
                3 + 1
            };
            assert_eq!(timeouts, want, "heard {heard}");
        }
        // Messages from another system do not count.
        let mut d = Download::new(EP, T);
        d.start();
        let mut timeouts = 0;
        loop {
            d.on_message(7, &heartbeat);
            timeouts += 1;
            if done(&d.on_timeout()).is_some() {
                break;
            }
        }
        assert_eq!(timeouts, 4);
    }

    #[test]
    fn an_error_ack_ends_the_upload_with_its_name() {
        let mut up = Upload::new(EP, items(3), T);
        up.start();
        up.on_message(1, &req_int(0));
        let a = up.on_message(
            1,
            &vehicle_ack(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X),
        );
        let e = done(&a).unwrap().unwrap_err();
        assert!(
            e.to_string().contains("MAV_MISSION_INVALID_PARAM5_X"),
            "{e}"
        );
        assert!(e.to_string().contains("latitude"), "{e}");
    }

    #[test]
    fn an_early_accepted_ack_and_strangers_are_ignored() {
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(done(&a).is_none());
        // Another system, and a request addressed to another GCS.
        assert!(up.on_message(2, &req_int(0)).is_empty());
        let other = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 0,
            target_system: 254,
            target_component: 190,
            mission_type: MISSION,
        });
        assert!(up.on_message(1, &other).is_empty());
        // A request for a fence item is not ours either.
        let fence = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 0,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        });
        assert!(up.on_message(1, &fence).is_empty());
        let a = up.on_message(1, &req_int(7));
        assert!(matches!(a[0], Action::Event(Event::Ignored(_))));
    }

    #[test]
    fn empty_upload_is_done_by_the_first_accept() {
        let mut up = Upload::new(EP, Vec::new(), T);
        up.start();
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(matches!(done(&a), Some(Ok(Uploaded { count: 0, .. }))));
    }

    fn count_msg(n: u16) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 255,
            target_component: 190,
            mission_type: MISSION,
            opaque_id: 9,
        })
    }

    fn item_msg(seq: u16) -> MavMessage {
        let mut it = items(seq + 1).pop().unwrap();
        it.target_system = 255;
        it.target_component = 190;
        MavMessage::MISSION_ITEM_INT(it)
    }

    fn requested(a: &[Action<Downloaded>]) -> Option<u16> {
        sent(a).iter().find_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
            _ => None,
        })
    }

    #[test]
    fn downloads_in_order_through_duplicates_and_loss() {
        let mut d = Download::new(EP, T);
        let a = d.start();
        assert!(matches!(sent(&a)[0], MavMessage::MISSION_REQUEST_LIST(_)));
        // The COUNT is lost: REQUEST_LIST goes again.
        assert!(matches!(
            sent(&d.on_timeout())[0],
            MavMessage::MISSION_REQUEST_LIST(_)
        ));
        assert_eq!(requested(&d.on_message(1, &count_msg(3))), Some(0));
        assert!(d
            .on_message(1, &count_msg(3))
            .iter()
            .all(|a| !matches!(a, Action::Send(_))));
        assert_eq!(requested(&d.on_message(1, &item_msg(0))), Some(1));
        // A duplicate of 0 and an overtaking 2 are ignored; the timer asks for 1 again.
        assert_eq!(requested(&d.on_message(1, &item_msg(0))), None);
        assert_eq!(requested(&d.on_message(1, &item_msg(2))), None);
        assert_eq!(requested(&d.on_timeout()), Some(1));
        assert_eq!(requested(&d.on_message(1, &item_msg(1))), Some(2));
        let a = d.on_message(1, &item_msg(2));
        assert!(
            matches!(&sent(&a)[0], MavMessage::MISSION_ACK(m) if m.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        let got = done(&a).unwrap().unwrap();
        assert_eq!(got.opaque_id, 9);
        assert_eq!(
            got.items.iter().map(|i| i.seq).collect::<Vec<_>>(),
            vec![0, 1, 2]
        );
    }

    #[test]
    #[allow(deprecated)]
    fn download_takes_a_legacy_mission_item_too() {
        use mavlink::dialects::ardupilotmega::{MavFrame, MISSION_ITEM_DATA};
        let mut d = Download::new(EP, T);
        d.start();
        d.on_message(1, &count_msg(1));
        let legacy = MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
            seq: 0,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            x: 47.5,
            y: -8.25,
            z: 30.0,
            target_system: 255,
            target_component: 190,
            ..Default::default()
        });
        let got = done(&d.on_message(1, &legacy)).unwrap().unwrap();
        assert_eq!(
            (got.items[0].x, got.items[0].y, got.items[0].z),
            (475_000_000, -82_500_000, 30.0)
        );
    }

    #[test]
    fn download_of_an_empty_mission_and_timeout() {
        let mut d = Download::new(EP, T);
        d.start();
        let a = d.on_message(1, &count_msg(0));
        assert_eq!(done(&a).unwrap().unwrap().items.len(), 0);
        let mut d = Download::new(EP, T);
        d.start();
        d.on_message(1, &count_msg(2));
        for _ in 0..3 {
            assert_eq!(requested(&d.on_timeout()), Some(0));
        }
        let e = done(&d.on_timeout()).unwrap().unwrap_err();
        assert!(e.to_string().contains("MISSION_ITEM_INT 0"), "{e}");
    }

    #[test]
    fn clear_retries_then_reports_the_ack() {
        let mut c = Clear::new(EP, T);
        assert!(matches!(
            sent(&c.start())[0],
            MavMessage::MISSION_CLEAR_ALL(_)
        ));
        assert!(matches!(
            sent(&c.on_timeout())[0],
            MavMessage::MISSION_CLEAR_ALL(_)
        ));
        assert_eq!(
            done(&c.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED))),
            Some(Ok(()))
        );
        let mut c = Clear::new(EP, T);
        c.start();
        let denied = vehicle_ack(MavMissionResult::MAV_MISSION_DENIED);
        // Asked again while the refusal might be stale, believed when it repeats.
        for _ in 0..3 {
            let a = c.on_message(1, &denied);
            assert!(matches!(&sent(&a)[0], MavMessage::MISSION_CLEAR_ALL(_)));
        }
        let e = done(&c.on_message(1, &denied)).unwrap().unwrap_err();
        assert!(e.to_string().contains("MAV_MISSION_DENIED"));
    }

    #[test]
    fn a_stale_error_ack_does_not_end_a_download_a_repeated_one_does() {
        let mut d = Download::new(EP, T);
        d.start();
        let err = vehicle_ack(MavMissionResult::MAV_MISSION_ERROR);
        assert!(matches!(
            sent(&d.on_message(1, &err))[0],
            MavMessage::MISSION_REQUEST_LIST(_)
        ));
        assert_eq!(requested(&d.on_message(1, &count_msg(1))), Some(0));
        let got = done(&d.on_message(1, &item_msg(0))).unwrap().unwrap();
        assert_eq!(got.items.len(), 1);
        let mut d = Download::new(EP, T);
        d.start();
        let mut end = None;
        for _ in 0..5 {
            if let Some(r) = done(&d.on_message(1, &err)) {
                end = Some(r);
                break;
            }
        }
        assert!(matches!(
            end,
            Some(Err(ProtocolError::Rejected {
                operation: "download",
                ..
            }))
        ));
    }

    #[test]
    fn result_names_parse_both_ways() {
        assert_eq!(
            parse_result("MAV_MISSION_DENIED"),
            Some(MavMissionResult::MAV_MISSION_DENIED)
        );
        assert_eq!(
            parse_result("invalid_param5_x"),
            Some(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X)
        );
        assert_eq!(
            parse_result("13"),
            Some(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
        );
        assert_eq!(parse_result("NOPE"), None);
        assert_eq!(all_results().count(), 16);
    }
}
