//! The thin tokio driver for the ground-station side: opens a rust-mavlink
//! connection, sends our HEARTBEAT (MAV_TYPE_GCS) at 1 Hz for as long as it
//! is open (a vehicle on udpin learns our address from it), finds the vehicle
//! from its HEARTBEAT, and runs [`super::transaction`]s against it,
//! turning their timer requests into real timeouts. All protocol decisions
//! stay in the state machines.

use super::clear::Clear;
use super::download::{Download, Downloaded};
use super::transaction::{Action, Endpoints, Event, Timing, Transaction};
use super::upload::{Upload, Uploaded};
use crate::link::address::Address;
use crate::link::error::ProtocolError;
use crate::link::items::{from_wire, to_wire, ItemError};
use crate::link::signing::{Signer, SignerState, SigningKey};
use crate::link::MavMessage;
use crate::mission::raw::{Firmware, RawItem, RawMission};
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMissionResult, MavMissionType, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
    MISSION_ITEM_INT_DATA,
};
use mavlink::{AsyncMavConnection, MavHeader};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::mpsc;
use tokio::task::JoinHandle;
use tokio::time::Instant;

/// Everything needed to talk to one vehicle.
#[derive(Debug, Clone)]
pub struct GcsConfig {
    /// Where the vehicle is.
    pub address: Address,
    /// Our system id (255).
    pub own_system: u8,
    /// Our component id (190).
    pub own_component: u8,
    /// Talk only to this system id (others are ignored).
    pub target_system: Option<u8>,
    /// Use this firmware's conventions instead of the HEARTBEAT's autopilot.
    pub firmware: Option<Firmware>,
    /// How long to wait for the vehicle's first HEARTBEAT.
    pub wait: Duration,
    /// Per-message timeout and retries.
    pub timing: Timing,
    /// MAVLink 2 signing key: sign everything, accept only signed frames.
    pub signing: Option<SigningKey>,
    /// Uploads re-started after a DENIED (busy vehicle) before giving up
    /// ([`DENIED_RETRIES`] by default).
    pub busy_retries: u8,
}

impl GcsConfig {
    /// Defaults for `address`: 255/190, wait 5 s, MAVLink's 1500 ms x 5.
    pub fn new(address: Address) -> Self {
        GcsConfig {
            address,
            own_system: crate::link::GCS_SYSTEM,
            own_component: crate::link::GCS_COMPONENT,
            target_system: None,
            firmware: None,
            wait: Duration::from_secs(5),
            timing: Timing::default(),
            signing: None,
            busy_retries: DENIED_RETRIES,
        }
    }
}

/// The vehicle as its HEARTBEAT describes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VehicleInfo {
    /// System id.
    pub system: u8,
    /// Component id of the autopilot.
    pub component: u8,
    /// HEARTBEAT.autopilot (MAV_AUTOPILOT number).
    pub autopilot: u8,
    /// The firmware conventions used (from `autopilot` unless overridden).
    pub firmware: Firmware,
}

/// Why talking to the vehicle failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DriverError {
    /// The connection could not be opened.
    #[error("cannot open {address}: {source}")]
    Connect {
        /// The address.
        address: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// No vehicle HEARTBEAT arrived in time.
    #[error("no vehicle on {address}: no HEARTBEAT from {who} within {waited_ms} ms")]
    NoVehicle {
        /// The address.
        address: String,
        /// "a vehicle" or "system N".
        who: String,
        /// How long we waited.
        waited_ms: u64,
    },
    /// The connection closed under us.
    #[error("the link on {address} closed")]
    Closed {
        /// The address.
        address: String,
    },
    /// A message could not be sent.
    #[error("cannot send {message} on {address}: {reason}")]
    Send {
        /// The address.
        address: String,
        /// The message name.
        message: &'static str,
        /// The transport's reason.
        reason: String,
    },
    /// A signing key was given but the vehicle speaks MAVLink 1, which has no signing.
    #[error("system {system} on {address} speaks MAVLink 1, which cannot be signed; drop --signing-key or switch the vehicle to MAVLink 2")]
    Mavlink1Signing {
        /// The address.
        address: String,
        /// The vehicle's system id.
        system: u8,
    },
    /// The vehicle sent an item our dialect cannot read (a MAV_CMD or
    /// MAV_FRAME it does not know): the download cannot hold it.
    #[error("the vehicle's item {item} (seq {seq}) has MAV_CMD {command} in frame {frame}, which the MAVLink dialect does not know; it cannot be downloaded")]
    UnreadableItem {
        /// Item number as `dhole check` gives it (1 = first item).
        item: usize,
        /// Its seq on the wire.
        seq: u16,
        /// Its MAV_CMD number.
        command: u16,
        /// Its MAV_FRAME number.
        frame: u8,
    },
    /// The mission cannot be put into MISSION_ITEM_INT.
    #[error(transparent)]
    Items(#[from] ItemError),
    /// The vehicle refused, or stopped answering mid-transfer.
    #[error(transparent)]
    Protocol(#[from] ProtocolError),
}

type Conn = mavlink::AsyncConnection<MavMessage>;

/// MISSION_ITEM_INT's id, and the offsets of seq, command and frame in its
/// payload (fields ordered by size on the wire).
const MISSION_ITEM_INT_ID: u32 = 73;
const SEQ_AT: usize = 28;
const COMMAND_AT: usize = 30;
const FRAME_AT: usize = 34;

/// (seq, command, frame) of a MISSION_ITEM_INT frame that did not parse.
/// MAVLink 2 drops trailing zero bytes of a payload: missing bytes are 0.
fn unparsed_item(raw: &mavlink::MAVLinkMessageRaw) -> Option<(u16, u16, u8)> {
    if raw.message_id() != MISSION_ITEM_INT_ID {
        return None;
    }
    let p = raw.payload();
    let byte = |i: usize| p.get(i).copied().unwrap_or(0);
    let word = |i: usize| u16::from_le_bytes([byte(i), byte(i + 1)]);
    Some((word(SEQ_AT), word(COMMAND_AT), byte(FRAME_AT)))
}

/// Sends as MAVLink 2 (signed when configured) until the vehicle turns out
/// to speak only MAVLink 1: then as MAVLink 1, as QGroundControl does.
struct Sender {
    v1: AtomicBool,
    sequence: AtomicU8,
    signer: Option<Arc<Signer>>,
}

impl Sender {
    async fn send(
        &self,
        conn: &Conn,
        header: MavHeader,
        msg: &MavMessage,
    ) -> Result<usize, String> {
        if self.v1.load(Ordering::Relaxed) {
            let mut raw = mavlink::MAVLinkV1MessageRaw::new();
            let header = MavHeader {
                sequence: self.sequence.fetch_add(1, Ordering::Relaxed),
                ..header
            };
            raw.serialize_message(header, msg);
            conn.send_raw(&mavlink::MAVLinkMessageRaw::V1(raw))
                .await
                .map_err(|e| e.to_string())
        } else if let Some(signer) = &self.signer {
            let raw = mavlink::MAVLinkMessageRaw::V2(signer.sign(header, msg));
            conn.send_raw(&raw).await.map_err(|e| e.to_string())
        } else {
            conn.send(&header, msg).await.map_err(|e| e.to_string())
        }
    }
}

/// Uploads re-started after a DENIED before giving up, by default.
pub const DENIED_RETRIES: u8 = 5;

/// Wait before the first re-start after a DENIED; doubled each time up to
/// [`DENIED_BACKOFF_MAX`]: 0.5 + 1 + 2 + 4 + 4 s, past ArduPilot's 8 s
/// cancel of a stalled upload.
pub(crate) const DENIED_BACKOFF: Duration = Duration::from_millis(500);

/// Longest wait between re-starts after a DENIED.
pub(crate) const DENIED_BACKOFF_MAX: Duration = Duration::from_secs(4);

/// How long uploads refused with MAV_MISSION_NO_SPACE are tried again:
/// ArduPilot refuses uploads so for a few seconds after it boots, and
/// accepts the same upload a moment later. A vehicle that still has no
/// room after this long has none, and the upload fails.
pub const NO_SPACE_WINDOW: Duration = Duration::from_secs(12);

/// An open link with a discovered vehicle.
pub struct Session {
    conn: Arc<Conn>,
    out: Arc<Sender>,
    rx: mpsc::UnboundedReceiver<(mavlink::MavlinkVersion, MavHeader, MavMessage)>,
    /// (seq, command, frame) of MISSION_ITEM_INTs that did not parse.
    unreadable: Arc<std::sync::Mutex<Vec<(u16, u16, u8)>>>,
    cfg: GcsConfig,
    vehicle: VehicleInfo,
    tasks: Vec<JoinHandle<()>>,
}

impl Drop for Session {
    fn drop(&mut self) {
        for t in &self.tasks {
            t.abort();
        }
    }
}

fn gcs_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

impl Session {
    /// Connect, start the heartbeat, and wait for the vehicle's HEARTBEAT.
    pub async fn open(cfg: &GcsConfig) -> Result<Session, DriverError> {
        let address = cfg.address.to_string();
        let deadline = Instant::now() + cfg.wait;
        let no_vehicle = || DriverError::NoVehicle {
            address: address.clone(),
            who: cfg
                .target_system
                .map_or("a vehicle".to_string(), |s| format!("system {s}")),
            waited_ms: cfg.wait.as_millis() as u64,
        };
        // tcpin waits for the vehicle to connect: that wait is discovery too.
        let mut conn =
            match tokio::time::timeout_at(deadline, mavlink::connect_async::<MavMessage>(&address))
                .await
            {
                Err(_) => return Err(no_vehicle()),
                Ok(Err(source)) => return Err(DriverError::Connect { address, source }),
                Ok(Ok(c)) => c,
            };
        conn.set_allow_recv_any_version(true);
        // Our own signer, not rust-mavlink's: it refuses frames stamped
        // far in the future instead of adopting their timestamp.
        let signer = cfg
            .signing
            .as_ref()
            .map(|key| Arc::new(Signer::new(key, 0, false, SignerState::default())));
        let conn = Arc::new(conn);
        let out = Arc::new(Sender {
            v1: AtomicBool::new(false),
            sequence: AtomicU8::new(0),
            signer: signer.clone(),
        });
        let header = MavHeader {
            system_id: u32::from(cfg.own_system),
            component_id: cfg.own_component,
            sequence: 0,
        };
        let hb_conn = conn.clone();
        let hb_out = out.clone();
        let heartbeat = tokio::spawn(async move {
            let mut tick = tokio::time::interval(Duration::from_secs(1));
            loop {
                tick.tick().await;
                // A udpin link cannot send before it has heard a peer; the
                // next beat will do.
                let _ = hb_out.send(&hb_conn, header, &gcs_heartbeat()).await;
            }
        });
        let (tx, mut rx) = mpsc::unbounded_channel();
        let unreadable = Arc::new(std::sync::Mutex::new(Vec::new()));
        let rx_unreadable = unreadable.clone();
        let rx_conn = conn.clone();
        let receiver = tokio::spawn(async move {
            loop {
                match rx_conn.recv_raw().await {
                    Ok(raw) => {
                        if let Some(signer) = &signer {
                            if signer.check(&raw).is_err() {
                                continue;
                            }
                        }
                        let Ok(msg) = <MavMessage as mavlink::Message>::parse(
                            raw.version(),
                            raw.message_id(),
                            raw.payload(),
                        ) else {
                            // Unknown messages and MAV_CMD values: keep
                            // reading, but remember an item that did not
                            // parse, to name it if the download stalls on it.
                            if let Some(note) = unparsed_item(&raw) {
                                if let Ok(mut v) = rx_unreadable.lock() {
                                    if v.len() < 64 {
                                        v.push(note);
                                    }
                                }
                            }
                            continue;
                        };
                        let header = MavHeader {
                            system_id: raw.system_id(),
                            component_id: raw.component_id(),
                            sequence: raw.sequence(),
                        };
                        if tx.send((raw.version(), header, msg)).is_err() {
                            break;
                        }
                    }
                    // Unknown messages and MAV_CMD values: keep reading.
                    Err(mavlink::error::MessageReadError::Parse(_)) => continue,
                    Err(mavlink::error::MessageReadError::Io(e))
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::Interrupted
                                | std::io::ErrorKind::WouldBlock
                                | std::io::ErrorKind::TimedOut
                        ) =>
                    {
                        continue
                    }
                    Err(_) => break,
                }
            }
        });
        let tasks = vec![heartbeat, receiver];
        let vehicle = loop {
            let got = match tokio::time::timeout_at(deadline, rx.recv()).await {
                Err(_) => {
                    tasks.iter().for_each(|t| t.abort());
                    return Err(no_vehicle());
                }
                Ok(None) => {
                    tasks.iter().for_each(|t| t.abort());
                    return Err(DriverError::Closed { address });
                }
                Ok(Some(m)) => m,
            };
            let (version, h, MavMessage::HEARTBEAT(hb)) = got else {
                continue;
            };
            let Ok(system) = u8::try_from(h.system_id) else {
                continue;
            };
            // Other ground stations (and us, echoed) are not vehicles.
            if hb.mavtype == MavType::MAV_TYPE_GCS
                || hb.autopilot == MavAutopilot::MAV_AUTOPILOT_INVALID
            {
                continue;
            }
            if system == cfg.own_system || cfg.target_system.is_some_and(|t| t != system) {
                continue;
            }
            if version == mavlink::MavlinkVersion::V1 {
                if cfg.signing.is_some() {
                    tasks.iter().for_each(|t| t.abort());
                    return Err(DriverError::Mavlink1Signing { address, system });
                }
                out.v1.store(true, Ordering::Relaxed);
            }
            let autopilot = hb.autopilot as u8;
            break VehicleInfo {
                system,
                component: h.component_id,
                autopilot,
                firmware: cfg
                    .firmware
                    .unwrap_or(Firmware::from_mav_autopilot(autopilot)),
            };
        };
        Ok(Session {
            conn,
            out,
            rx,
            unreadable,
            cfg: cfg.clone(),
            vehicle,
            tasks,
        })
    }

    /// Whether the vehicle speaks MAVLink 1 only. MAVLink 1 frames carry
    /// no mission_type (a MAVLink 2 extension field), so the fence and
    /// rally lists cannot be addressed on such a link.
    pub fn mavlink1(&self) -> bool {
        self.out.v1.load(Ordering::Relaxed)
    }

    /// The vehicle found.
    pub fn vehicle(&self) -> VehicleInfo {
        self.vehicle
    }

    /// Us and the vehicle.
    pub fn endpoints(&self) -> Endpoints {
        Endpoints {
            own_system: self.cfg.own_system,
            own_component: self.cfg.own_component,
            target_system: self.vehicle.system,
            target_component: self.vehicle.component,
        }
    }

    /// Send one message as us.
    pub async fn send(&self, msg: &MavMessage) -> Result<(), DriverError> {
        let header = MavHeader {
            system_id: u32::from(self.cfg.own_system),
            component_id: self.cfg.own_component,
            sequence: 0,
        };
        self.out
            .send(&self.conn, header, msg)
            .await
            .map(|_| ())
            .map_err(|reason| DriverError::Send {
                address: self.cfg.address.to_string(),
                message: mavlink::Message::message_name(msg),
                reason,
            })
    }

    /// The next message from any system on the link, with its system id;
    /// `Closed` when the link ends. For services that run beside the
    /// mission protocol (the terrain server).
    pub async fn recv(&mut self) -> Result<(u8, MavMessage), DriverError> {
        loop {
            match self.rx.recv().await {
                Some((_, h, msg)) => {
                    if let Ok(sys) = u8::try_from(h.system_id) {
                        return Ok((sys, msg));
                    }
                }
                None => {
                    return Err(DriverError::Closed {
                        address: self.cfg.address.to_string(),
                    })
                }
            }
        }
    }

    /// Run a transaction to its end.
    pub async fn run<T: Transaction>(
        &mut self,
        tx: &mut T,
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<T::Output, DriverError> {
        let mut timer: Option<Instant> = None;
        let started = Instant::now();
        // Whatever arrived before this transaction began cannot answer it
        // (a late ACK of the previous one could otherwise end it).
        while self.rx.try_recv().is_ok() {}
        let mut pending = tx.start();
        loop {
            if let Some((limit, err)) = tx.deadline() {
                if started.elapsed() > limit {
                    return Err(DriverError::Protocol(err));
                }
            }
            for a in std::mem::take(&mut pending) {
                match a {
                    Action::Send(m) => self.send(&m).await?,
                    Action::StartTimer(d) => timer = Some(Instant::now() + d),
                    Action::Event(e) => on_event(&e),
                    Action::Done(r) => return r.map_err(DriverError::from),
                }
            }
            let far = Instant::now() + Duration::from_secs(3600);
            // Wake at the deadline too, so a vehicle that keeps the timer
            // from firing still meets it.
            let deadline = tx
                .deadline()
                .map(|(limit, _)| started + limit + Duration::from_millis(1));
            let wake = match (timer, deadline) {
                (Some(t), Some(d)) => Some(t.min(d)),
                (t, d) => t.or(d),
            };
            tokio::select! {
                m = self.rx.recv() => match m {
                    Some((_, h, msg)) => {
                        let Ok(sys) = u8::try_from(h.system_id) else { continue };
                        pending = tx.on_message(sys, &msg);
                    }
                    None => return Err(DriverError::Closed { address: self.cfg.address.to_string() }),
                },
                _ = tokio::time::sleep_until(wake.unwrap_or(far)), if wake.is_some() => {
                    // The deadline is judged at the top of the loop.
                    if timer.is_some_and(|t| t <= Instant::now()) {
                        timer = None;
                        pending = tx.on_timeout();
                    }
                }
            }
        }
    }

    /// Upload `mission` with the vehicle's firmware conventions. A vehicle
    /// that answers DENIED (busy: ArduPilot still in an earlier, aborted
    /// upload until its 8 s cancel timer fires) is asked again after
    /// [`DENIED_BACKOFF`], doubling up to [`DENIED_BACKOFF_MAX`], at most
    /// `busy_retries` times.
    pub async fn upload(
        &mut self,
        mission: &RawMission,
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<Uploaded, DriverError> {
        let ep = self.endpoints();
        let items = to_wire(
            mission,
            self.vehicle.firmware,
            (ep.target_system, ep.target_component),
        )?;
        self.upload_wire(items, MavMissionType::MAV_MISSION_TYPE_MISSION, on_event)
            .await
    }

    /// Upload a fence or rally list (raw items as
    /// [`crate::mission::fence::items`] makes them) to the list of `mission_type`.
    /// These lists have no home slot on any firmware.
    pub async fn upload_list(
        &mut self,
        items: &[RawItem],
        mission_type: MavMissionType,
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<Uploaded, DriverError> {
        let ep = self.endpoints();
        let list = RawMission {
            firmware: Firmware::Generic,
            home: None,
            items: items.to_vec(),
        };
        let mut wire = to_wire(
            &list,
            Firmware::Generic,
            (ep.target_system, ep.target_component),
        )?;
        for w in &mut wire {
            w.mission_type = mission_type;
        }
        self.upload_wire(wire, mission_type, on_event).await
    }

    /// Download the fence or rally list of `mission_type` as raw items.
    pub async fn download_list(
        &mut self,
        mission_type: MavMissionType,
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<Vec<RawItem>, DriverError> {
        let mut d = Download::new(self.endpoints(), self.cfg.timing).of_type(mission_type);
        let Downloaded { items, .. } = self.run(&mut d, on_event).await?;
        Ok(from_wire(&items, Firmware::Generic).items)
    }

    /// Read the named parameters (see [`super::params`]): their values,
    /// and the names the vehicle has none for.
    pub async fn read_params(
        &mut self,
        names: &[&str],
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<super::params::ParamsRead, DriverError> {
        let mut r = super::params::ParamRead::new(self.endpoints(), self.cfg.timing, names);
        self.run(&mut r, on_event).await
    }

    /// Clear the list of `mission_type` (mission, fence or rally points).
    pub async fn clear_list(
        &mut self,
        mission_type: MavMissionType,
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<(), DriverError> {
        let mut c = Clear::new(self.endpoints(), self.cfg.timing).of_type(mission_type);
        self.run(&mut c, on_event).await
    }

    /// Upload numbered wire items to the list of `mission_type`, starting
    /// again (with a back-off) while the vehicle answers DENIED, and while
    /// it answers NO_SPACE within [`NO_SPACE_WINDOW`] (back-off 0.5, 1,
    /// 2, 4, 4 s: five more tries).
    async fn upload_wire(
        &mut self,
        items: Vec<MISSION_ITEM_INT_DATA>,
        mission_type: MavMissionType,
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<Uploaded, DriverError> {
        let ep = self.endpoints();
        let retries = self.cfg.busy_retries;
        let mut wait = DENIED_BACKOFF;
        let mut no_space_wait = DENIED_BACKOFF;
        let mut no_space_waited = Duration::ZERO;
        let mut attempt = 0u8;
        loop {
            attempt = attempt.saturating_add(1);
            let mut up = Upload::new(ep, items.clone(), self.cfg.timing).of_type(mission_type);
            match self.run(&mut up, on_event).await {
                Err(DriverError::Protocol(ProtocolError::Rejected {
                    result: MavMissionResult::MAV_MISSION_NO_SPACE,
                    ..
                })) if no_space_waited + no_space_wait <= NO_SPACE_WINDOW => {
                    on_event(&Event::NoSpace {
                        waited: no_space_waited,
                        wait: no_space_wait,
                    });
                    tokio::time::sleep(no_space_wait).await;
                    no_space_waited += no_space_wait;
                    no_space_wait = (no_space_wait * 2).min(DENIED_BACKOFF_MAX);
                    attempt = attempt.saturating_sub(1);
                }
                Err(DriverError::Protocol(ProtocolError::Rejected {
                    result: MavMissionResult::MAV_MISSION_DENIED,
                    ..
                })) if attempt <= retries => {
                    on_event(&Event::Busy {
                        attempt,
                        of: retries,
                        wait,
                    });
                    tokio::time::sleep(wait).await;
                    wait = (wait * 2).min(DENIED_BACKOFF_MAX);
                }
                other => return other,
            }
        }
    }

    /// Download the vehicle's mission (and its opaque_id, 0 if none).
    pub async fn download(
        &mut self,
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<(RawMission, u32), DriverError> {
        let mut d = Download::new(self.endpoints(), self.cfg.timing);
        if let Ok(mut v) = self.unreadable.lock() {
            v.clear();
        }
        let result = self.run(&mut d, on_event).await;
        let Downloaded { items, opaque_id } = match result {
            Err(e @ DriverError::Protocol(ProtocolError::Timeout { .. })) => {
                // A stall on an item the vehicle did send, but that we
                // could not read, is that item's fault, not the link's.
                let next = d.received() as u16;
                let seen = self
                    .unreadable
                    .lock()
                    .ok()
                    .and_then(|v| v.iter().find(|n| n.0 == next).copied());
                if let Some((seq, command, frame)) = seen {
                    let home = usize::from(self.vehicle.firmware == Firmware::ArduPilot);
                    return Err(DriverError::UnreadableItem {
                        item: usize::from(seq) + 1 - home,
                        seq,
                        command,
                        frame,
                    });
                }
                return Err(e);
            }
            other => other?,
        };
        Ok((from_wire(&items, self.vehicle.firmware), opaque_id))
    }

    /// Clear the vehicle's mission.
    pub async fn clear(
        &mut self,
        on_event: &mut (dyn FnMut(&Event) + Send),
    ) -> Result<(), DriverError> {
        let mut c = Clear::new(self.endpoints(), self.cfg.timing);
        self.run(&mut c, on_event).await
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::{MavCmd, MavFrame, MISSION_ITEM_INT_DATA};

    #[test]
    fn an_item_with_an_unknown_command_is_named_by_seq_command_and_frame() {
        let item = MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
            seq: 3,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            x: 473_977_420,
            ..Default::default()
        });
        let header = MavHeader {
            system_id: 1,
            component_id: 1,
            sequence: 0,
        };
        let mut raw = mavlink::MAVLinkV2MessageRaw::new();
        raw.serialize_message(header, &item);
        // A command no dialect knows, where the payload keeps it (the
        // frame header is 10 bytes).
        raw.as_mut_slice()[10 + COMMAND_AT..10 + COMMAND_AT + 2]
            .copy_from_slice(&60_000u16.to_le_bytes());
        let raw = mavlink::MAVLinkMessageRaw::V2(raw);
        assert!(
            <MavMessage as mavlink::Message>::parse(raw.version(), raw.message_id(), raw.payload())
                .is_err(),
            "an unknown MAV_CMD does not parse"
        );
        assert_eq!(unparsed_item(&raw), Some((3, 60_000, 3)));
    }
}
