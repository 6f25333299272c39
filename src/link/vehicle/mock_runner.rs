//! Serves a [`MockVehicle`] on a real link. UDP and TCP listeners use their
//! own sockets so that several ground stations can be told apart (each
//! datagram's sender, each TCP connection is a peer: that is what lets the
//! ArduPilot personality answer a second GCS with DENIED); outbound UDP/TCP
//! and serial use the same code with one fixed peer. Delays from fault
//! injection are honoured with a timer queue; the state machine is ticked
//! every 50 ms.

use super::mock::{Dest, MockStats, MockVehicle, Outgoing, PeerId};
use super::terrain::{TerrainProgress, TerrainRequester};
use crate::link::address::Address;
use crate::link::signing::{Signer, SignerState, SigningKey};
use crate::link::wire::{accept, decode_datagram, encode};
use crate::link::MavMessage;
use crate::mission::raw::RawMission;
use mavlink::{AsyncMavConnection, AsyncMavlinkReader, MavHeader};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::net::SocketAddr;
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::io::AsyncWriteExt;
use tokio::net::{TcpListener, TcpStream, UdpSocket};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;
use tokio::time::Instant;

/// Why the mock could not serve.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MockError {
    /// Binding, connecting or opening the device failed.
    #[error("mock autopilot: cannot open {address}: {source}")]
    Open {
        /// The address.
        address: String,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Called with the stored mission after each accepted upload or clear (and
/// after a failed ArduPilot upload, which leaves a partial mission).
pub type OnStore = Box<dyn FnMut(&RawMission) + Send>;

/// Options beyond the vehicle itself.
#[derive(Default)]
pub struct ServeOptions {
    /// MAVLink 2 signing key: sign what we send.
    pub signing: Option<SigningKey>,
    /// With `signing`: drop every unsigned frame too (`--require-signing`).
    /// Frames signed with another key, or replayed, are always dropped.
    pub require_signing: bool,
    /// Store hook (`--store FILE`).
    pub on_store: Option<OnStore>,
    /// With `signing`: the persisted signing state to start from.
    pub signing_state: Option<SignerState>,
    /// With `signing`: called with the signing state whenever it changed
    /// (at most every 50 ms), to persist it.
    pub on_signing_state: Option<OnSigningState>,
    /// Terrain mode: once a terrain-frame mission is stored, ask for its
    /// terrain with TERRAIN_REQUEST at this grid spacing, metres, as
    /// ArduPilot does (see [`super::terrain`]): only after a ground
    /// station asked for the EXTRA3 stream (REQUEST_DATA_STREAM for EXTRA3
    /// or all streams, at a non-zero rate), which is what makes ArduPilot
    /// send its terrain requests on a link.
    pub terrain: Option<u16>,
}

/// What the serving loop reports to its owner.
struct Hooks {
    on_store: Option<OnStore>,
    on_signing_state: Option<OnSigningState>,
    terrain: TerrainMode,
}

/// Called with the signing state to persist.
pub type OnSigningState = Box<dyn FnMut(&SignerState) + Send>;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum PeerKey {
    Udp(SocketAddr),
    Tcp(u64),
}

enum Inbound {
    Message(PeerKey, MavHeader, Box<MavMessage>),
    TcpOpen(u64, mpsc::UnboundedSender<Vec<u8>>),
    TcpClosed(u64),
}

enum Sink {
    Udp(Arc<UdpSocket>, SocketAddr),
    Tcp(mpsc::UnboundedSender<Vec<u8>>),
    Conn(Arc<Conn>),
    Gone,
}

/// A running mock; dropping it stops it.
pub struct MockServer {
    address: Address,
    vehicle: Arc<Mutex<MockVehicle>>,
    terrain: Arc<Mutex<Option<TerrainRequester>>>,
    task: JoinHandle<()>,
}

impl Drop for MockServer {
    fn drop(&mut self) {
        self.task.abort();
    }
}

impl MockServer {
    /// The address it is bound to (the OS-assigned port filled in), as a
    /// ground station on this host would see it for `*in` addresses.
    pub fn address(&self) -> &Address {
        &self.address
    }

    /// The mission the vehicle holds now.
    pub fn mission(&self) -> RawMission {
        self.vehicle
            .lock()
            .map(|v| v.mission())
            .unwrap_or_else(|p| p.into_inner().mission())
    }

    /// Counters so far.
    pub fn stats(&self) -> MockStats {
        self.vehicle
            .lock()
            .map(|v| v.stats())
            .unwrap_or_else(|p| p.into_inner().stats())
    }

    /// In terrain mode, how far the terrain of the stored mission has got
    /// (`None` before a terrain-frame mission is stored).
    pub fn terrain_progress(&self) -> Option<TerrainProgress> {
        let t = self.terrain.lock().unwrap_or_else(|p| p.into_inner());
        t.as_ref().map(|r| r.progress())
    }

    /// In terrain mode, every height received so far: (block, grid point
    /// north/east, metres AMSL).
    pub fn terrain_received(&self) -> Vec<(crate::apterrain::BlockId, (usize, usize), i16)> {
        let t = self.terrain.lock().unwrap_or_else(|p| p.into_inner());
        t.as_ref().map(|r| r.received()).unwrap_or_default()
    }

    /// Serve until the task ends (it does not, unless aborted).
    pub async fn wait(mut self) {
        let task = std::mem::replace(&mut self.task, tokio::spawn(async {}));
        let _ = task.await;
    }
}

fn spawn_tcp(
    id: u64,
    stream: TcpStream,
    inbound: mpsc::UnboundedSender<Inbound>,
    signing: Option<Arc<Signer>>,
) {
    let (read, mut write) = stream.into_split();
    let (out_tx, mut out_rx) = mpsc::unbounded_channel::<Vec<u8>>();
    if inbound.send(Inbound::TcpOpen(id, out_tx)).is_err() {
        return;
    }
    tokio::spawn(async move {
        while let Some(bytes) = out_rx.recv().await {
            if write.write_all(&bytes).await.is_err() {
                break;
            }
        }
    });
    tokio::spawn(async move {
        let mut reader = AsyncMavlinkReader::new(read);
        loop {
            match reader.read_any_raw_message::<MavMessage>().await {
                Ok(raw) => {
                    let Some((h, m)) = accept(&raw, signing.as_deref()) else {
                        continue;
                    };
                    if inbound
                        .send(Inbound::Message(PeerKey::Tcp(id), h, Box::new(m)))
                        .is_err()
                    {
                        return;
                    }
                }
                Err(mavlink::error::MessageReadError::Parse(_)) => continue,
                Err(_) => break,
            }
        }
        let _ = inbound.send(Inbound::TcpClosed(id));
    });
}

fn spawn_udp(
    socket: Arc<UdpSocket>,
    inbound: mpsc::UnboundedSender<Inbound>,
    signing: Option<Arc<Signer>>,
) {
    tokio::spawn(async move {
        let mut buf = vec![0u8; 65_536];
        loop {
            let Ok((n, from)) = socket.recv_from(&mut buf).await else {
                continue;
            };
            for (h, m) in decode_datagram(&buf[..n], signing.as_deref()) {
                if inbound
                    .send(Inbound::Message(PeerKey::Udp(from), h, Box::new(m)))
                    .is_err()
                {
                    return;
                }
            }
        }
    });
}

type Conn = mavlink::AsyncConnection<MavMessage>;

/// Serial devices: rust-mavlink's connection (tokio-serial underneath), one
/// peer. Frames are checked by our [`Signer`], as on the other transports.
async fn open_serial(
    address: &Address,
    inbound: mpsc::UnboundedSender<Inbound>,
    signing: Option<Arc<Signer>>,
) -> Result<Arc<Conn>, MockError> {
    let mut conn = mavlink::connect_async::<MavMessage>(&address.to_string())
        .await
        .map_err(|source| MockError::Open {
            address: address.to_string(),
            source,
        })?;
    conn.set_allow_recv_any_version(true);
    let conn = Arc::new(conn);
    let rx = conn.clone();
    tokio::spawn(async move {
        loop {
            match rx.recv_raw().await {
                Ok(raw) => {
                    let Some((h, m)) = accept(&raw, signing.as_deref()) else {
                        continue;
                    };
                    if inbound
                        .send(Inbound::Message(PeerKey::Tcp(0), h, Box::new(m)))
                        .is_err()
                    {
                        return;
                    }
                }
                Err(mavlink::error::MessageReadError::Parse(_)) => continue,
                // A pty with no writer yet reports errors; wait and retry.
                Err(_) => tokio::time::sleep(Duration::from_millis(20)).await,
            }
        }
    });
    Ok(conn)
}

/// Bind `address` and serve `vehicle` on it in a background task.
pub async fn serve(
    address: &Address,
    vehicle: MockVehicle,
    opts: ServeOptions,
) -> Result<MockServer, MockError> {
    let open_err = |source| MockError::Open {
        address: address.to_string(),
        source,
    };
    let allow_unsigned = !opts.require_signing;
    let signing = opts.signing.as_ref().map(|k| {
        Arc::new(Signer::new(
            k,
            0,
            allow_unsigned,
            opts.signing_state.clone().unwrap_or_default(),
        ))
    });
    let (in_tx, in_rx) = mpsc::unbounded_channel();
    let mut udp: Option<Arc<UdpSocket>> = None;
    let mut fixed_peer: Option<PeerKey> = None;
    let mut serial: Option<Arc<Conn>> = None;
    let bound = match address {
        Address::UdpIn(a) | Address::UdpOut(a) => {
            let out = matches!(address, Address::UdpOut(_));
            let socket = if out {
                UdpSocket::bind("0.0.0.0:0").await
            } else {
                UdpSocket::bind(a.as_str()).await
            }
            .map_err(open_err)?;
            let local = socket.local_addr().map_err(open_err)?;
            if out {
                let dest = tokio::net::lookup_host(a.as_str())
                    .await
                    .map_err(open_err)?
                    .next()
                    .ok_or_else(|| {
                        open_err(std::io::Error::new(
                            std::io::ErrorKind::NotFound,
                            "no address",
                        ))
                    })?;
                fixed_peer = Some(PeerKey::Udp(dest));
            }
            let socket = Arc::new(socket);
            spawn_udp(socket.clone(), in_tx.clone(), signing.clone());
            udp = Some(socket);
            if out {
                address.clone()
            } else {
                Address::UdpIn(local.to_string())
            }
        }
        Address::TcpIn(a) => {
            let listener = TcpListener::bind(a.as_str()).await.map_err(open_err)?;
            let local = listener.local_addr().map_err(open_err)?;
            let (tx, signing) = (in_tx.clone(), signing.clone());
            tokio::spawn(async move {
                let mut next_id = 1u64;
                while let Ok((stream, _)) = listener.accept().await {
                    spawn_tcp(next_id, stream, tx.clone(), signing.clone());
                    next_id += 1;
                }
            });
            Address::TcpIn(local.to_string())
        }
        Address::TcpOut(a) => {
            let stream = TcpStream::connect(a.as_str()).await.map_err(open_err)?;
            spawn_tcp(1, stream, in_tx.clone(), signing.clone());
            address.clone()
        }
        Address::Serial { .. } => {
            serial = Some(open_serial(address, in_tx.clone(), signing.clone()).await?);
            fixed_peer = Some(PeerKey::Tcp(0));
            address.clone()
        }
    };
    let vehicle = Arc::new(Mutex::new(vehicle));
    let terrain = Arc::new(Mutex::new(None));
    let task = tokio::spawn(run_loop(
        vehicle.clone(),
        in_rx,
        udp,
        fixed_peer,
        serial,
        signing,
        Hooks {
            on_store: opts.on_store,
            on_signing_state: opts.on_signing_state,
            terrain: TerrainMode {
                spacing: opts.terrain,
                requester: terrain.clone(),
                mission: None,
                extra3: false,
            },
        },
    ));
    drop(in_tx);
    Ok(MockServer {
        address: bound,
        vehicle,
        terrain,
        task,
    })
}

struct Delayed {
    at: Instant,
    order: u64,
    to: Dest,
    msg: MavMessage,
}
impl PartialEq for Delayed {
    fn eq(&self, o: &Self) -> bool {
        (self.at, self.order) == (o.at, o.order)
    }
}
impl Eq for Delayed {}
impl PartialOrd for Delayed {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Delayed {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (self.at, self.order).cmp(&(o.at, o.order))
    }
}

struct Peers {
    ids: HashMap<PeerKey, PeerId>,
    sinks: Vec<Sink>,
}

impl Peers {
    fn id(&mut self, key: PeerKey, udp: &Option<Arc<UdpSocket>>) -> (PeerId, bool) {
        if let Some(id) = self.ids.get(&key) {
            return (*id, false);
        }
        let id = self.sinks.len() as PeerId;
        let sink = match (key, udp) {
            (PeerKey::Udp(a), Some(s)) => Sink::Udp(s.clone(), a),
            _ => Sink::Gone,
        };
        self.sinks.push(sink);
        self.ids.insert(key, id);
        (id, true)
    }
}

/// The terrain-requesting side of the mock, beside the mission protocol.
struct TerrainMode {
    spacing: Option<u16>,
    requester: Arc<Mutex<Option<TerrainRequester>>>,
    /// The mission whose terrain is wanted.
    mission: Option<RawMission>,
    /// A ground station asked for the EXTRA3 stream: until then no
    /// request is sent, as ArduPilot sends none.
    extra3: bool,
}

impl TerrainMode {
    fn with<T>(&self, f: impl FnOnce(&mut Option<TerrainRequester>) -> T) -> T {
        f(&mut self.requester.lock().unwrap_or_else(|p| p.into_inner()))
    }

    /// A list was stored: want the terrain of the mission (if it is in the
    /// terrain frame and not the one already asked for: a fence or rally
    /// upload leaves the mission as it was).
    fn stored(&mut self, mission: &RawMission) {
        let Some(spacing) = self.spacing else { return };
        if self.mission.as_ref() == Some(mission) {
            return;
        }
        self.mission = Some(mission.clone());
        let r = TerrainRequester::for_mission(mission, None, spacing);
        self.with(|slot| *slot = r.wants_terrain().then_some(r));
    }

    fn on_message(&mut self, msg: &MavMessage, now_ms: f64) {
        if let Some(on) = extra3_asked(msg) {
            self.extra3 = on;
        }
        self.with(|slot| {
            if let Some(r) = slot.as_mut() {
                r.handle(msg, now_ms);
            }
        });
    }

    fn poll(&mut self, now_ms: f64) -> Vec<Outgoing> {
        if !self.extra3 {
            return Vec::new();
        }
        self.with(|slot| {
            let Some(r) = slot.as_mut() else {
                return Vec::new();
            };
            r.poll(now_ms)
                .into_iter()
                .map(|msg| Outgoing {
                    to: Dest::All,
                    msg,
                    delay: Duration::ZERO,
                })
                .collect()
        })
    }
}

/// Whether `msg` starts (`Some(true)`) or stops (`Some(false)`) the EXTRA3
/// stream, directly or as part of all streams; `None` for anything else.
#[allow(deprecated)]
fn extra3_asked(msg: &MavMessage) -> Option<bool> {
    use mavlink::dialects::ardupilotmega::MavDataStream;
    let MavMessage::REQUEST_DATA_STREAM(r) = msg else {
        return None;
    };
    matches!(
        r.req_stream_id,
        MavDataStream::MAV_DATA_STREAM_EXTRA3 | MavDataStream::MAV_DATA_STREAM_ALL
    )
    .then_some(r.start_stop != 0 && r.req_message_rate > 0)
}

/// Hand the signing state to its hook if it changed since the last time.
fn flush_signing_state(signing: Option<&Signer>, hook: &mut Option<OnSigningState>) {
    if let (Some(s), Some(hook)) = (signing, hook.as_mut()) {
        if let Some(state) = s.take_changed() {
            hook(&state);
        }
    }
}

async fn run_loop(
    vehicle: Arc<Mutex<MockVehicle>>,
    mut inbound: mpsc::UnboundedReceiver<Inbound>,
    udp: Option<Arc<UdpSocket>>,
    fixed_peer: Option<PeerKey>,
    serial: Option<Arc<Conn>>,
    signing: Option<Arc<Signer>>,
    hooks: Hooks,
) {
    let Hooks {
        mut on_store,
        mut on_signing_state,
        mut terrain,
    } = hooks;
    let start = Instant::now();
    let (system, component) = {
        let v = vehicle.lock().unwrap_or_else(|p| p.into_inner());
        (v.config().system, v.config().component)
    };
    let mut peers = Peers {
        ids: HashMap::new(),
        sinks: Vec::new(),
    };
    let mut queue: BinaryHeap<Reverse<Delayed>> = BinaryHeap::new();
    let mut order = 0u64;
    let mut sequence = 0u8;
    let mut tick = tokio::time::interval(Duration::from_millis(50));
    if let Some(k) = fixed_peer {
        let (id, _) = peers.id(k, &udp);
        if let Some(c) = serial {
            peers.sinks[id as usize] = Sink::Conn(c);
        }
    }
    loop {
        let mut outs: Vec<Outgoing> = Vec::new();
        let next_due = queue.peek().map(|Reverse(d)| d.at);
        tokio::select! {
            ev = inbound.recv() => {
                let Some(ev) = ev else { return };
                let mut v = vehicle.lock().unwrap_or_else(|p| p.into_inner());
                match ev {
                    Inbound::Message(key, h, msg) => {
                        let (id, new) = peers.id(key, &udp);
                        if new {
                            outs.extend(v.on_new_peer(id));
                        }
                        let from = (u8::try_from(h.system_id).unwrap_or(0), h.component_id);
                        outs.extend(v.on_message(start.elapsed(), id, from, &msg));
                        terrain.on_message(&msg, start.elapsed().as_secs_f64() * 1000.0);
                    }
                    Inbound::TcpOpen(conn, tx) => {
                        let (id, _) = peers.id(PeerKey::Tcp(conn), &udp);
                        peers.sinks[id as usize] = Sink::Tcp(tx);
                        outs.extend(v.on_new_peer(id));
                    }
                    Inbound::TcpClosed(conn) => {
                        if let Some(id) = peers.ids.get(&PeerKey::Tcp(conn)) {
                            peers.sinks[*id as usize] = Sink::Gone;
                        }
                    }
                }
                if v.take_changed() && !v.is_receiving() {
                    // The frames that made this list are on disk before
                    // the ACK that accepts it goes out: a restart right
                    // after it still refuses their replay.
                    flush_signing_state(signing.as_deref(), &mut on_signing_state);
                    let mission = v.mission();
                    if let Some(hook) = on_store.as_mut() {
                        hook(&mission);
                    }
                    terrain.stored(&mission);
                }
            }
            _ = tick.tick() => {
                // The signing state goes to disk every tick it changed, so
                // a restart refuses replays of what was accepted before.
                flush_signing_state(signing.as_deref(), &mut on_signing_state);
                let mut v = vehicle.lock().unwrap_or_else(|p| p.into_inner());
                outs.extend(v.on_tick(start.elapsed()));
                outs.extend(terrain.poll(start.elapsed().as_secs_f64() * 1000.0));
                if v.take_changed() && !v.is_receiving() {
                    let mission = v.mission();
                    if let Some(hook) = on_store.as_mut() {
                        hook(&mission);
                    }
                    terrain.stored(&mission);
                }
            }
            _ = tokio::time::sleep_until(next_due.unwrap_or_else(Instant::now)), if next_due.is_some() => {
                let now = Instant::now();
                while queue.peek().is_some_and(|Reverse(d)| d.at <= now) {
                    if let Some(Reverse(d)) = queue.pop() {
                        outs.push(Outgoing { to: d.to, msg: d.msg, delay: Duration::ZERO });
                    }
                }
            }
        }
        for o in outs {
            if !o.delay.is_zero() {
                order += 1;
                queue.push(Reverse(Delayed {
                    at: Instant::now() + o.delay,
                    order,
                    to: o.to,
                    msg: o.msg,
                }));
                continue;
            }
            let header = MavHeader {
                system_id: u32::from(system),
                component_id: component,
                sequence,
            };
            sequence = sequence.wrapping_add(1);
            let Ok(bytes) = encode(header, &o.msg, signing.as_deref()) else {
                continue;
            };
            let targets: Vec<usize> = match o.to {
                Dest::Peer(p) => vec![p as usize],
                Dest::All => (0..peers.sinks.len()).collect(),
            };
            for t in targets {
                match peers.sinks.get(t) {
                    Some(Sink::Udp(s, a)) => {
                        let _ = s.send_to(&bytes, *a).await;
                    }
                    Some(Sink::Tcp(tx)) => {
                        let _ = tx.send(bytes.clone());
                    }
                    Some(Sink::Conn(c)) => {
                        let _ = match signing.as_deref() {
                            Some(sg) => {
                                let raw = mavlink::MAVLinkMessageRaw::V2(sg.sign(header, &o.msg));
                                c.send_raw(&raw).await
                            }
                            None => c.send(&header, &o.msg).await,
                        };
                    }
                    _ => {}
                }
            }
        }
    }
}
