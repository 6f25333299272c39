//! A virtual-time network between ground-station transactions
//! ([`super::gcs::transaction`]) and the mock vehicle
//! ([`super::vehicle::mock`]): no sockets, no sleeping, so hundreds of
//! uploads through loss, duplication, delay and reordering run in well
//! under a second and replay bit for bit from a seed. The soak test and the
//! protocol tests use it; the integration tests cover the same machines
//! over real sockets.
//!
//! Faults come from the vehicle's [`Faults`](super::vehicle::mock::Faults):
//! it drops what it receives and drops, duplicates and delays what it
//! sends. Messages from the ground station take [`Sim::GCS_LATENCY`].
//! Messages still in flight when a transaction ends stay in flight and
//! reach the next one, as they would on a radio link.

use super::error::ProtocolError;
use super::gcs::transaction::{Action, Endpoints, Event, Transaction};
use super::vehicle::mock::{Dest, MockVehicle, Outgoing, PeerId};
use super::MavMessage;
use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Duration;

#[derive(Debug, Clone)]
enum Ev {
    Tick,
    ToVehicle {
        peer: PeerId,
        from: (u8, u8),
        msg: MavMessage,
    },
    ToGcs {
        peer: PeerId,
        msg: MavMessage,
    },
    Timer {
        generation: u64,
    },
}

#[derive(Debug, Clone)]
struct Queued {
    at: Duration,
    order: u64,
    ev: Ev,
}

impl PartialEq for Queued {
    fn eq(&self, o: &Self) -> bool {
        (self.at, self.order) == (o.at, o.order)
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (self.at, self.order).cmp(&(o.at, o.order))
    }
}

/// How a simulated transaction ended.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum SimError {
    /// The transaction failed (rejected, timed out).
    Protocol(ProtocolError),
    /// It neither finished nor failed within the budget: a bug.
    Stalled(Duration),
}

/// The result of one simulated transaction.
#[derive(Debug, Clone)]
pub struct SimOutcome<T> {
    /// Output or failure.
    pub result: Result<T, SimError>,
    /// Virtual time it took.
    pub elapsed: Duration,
    /// Events the transaction reported, in order.
    pub events: Vec<Event>,
}

/// The simulated link with one mock vehicle on it.
#[derive(Debug)]
pub struct Sim {
    /// The vehicle (inspect its store after a run).
    pub vehicle: MockVehicle,
    now: Duration,
    queue: BinaryHeap<Reverse<Queued>>,
    order: u64,
    generation: u64,
    /// When true, every delivery is logged to `trace` (for debugging a seed).
    pub tracing: bool,
    /// The log: virtual time, direction, message.
    pub trace: Vec<String>,
}

fn brief(msg: &MavMessage) -> String {
    #[allow(deprecated)]
    match msg {
        MavMessage::MISSION_ITEM_INT(m) => format!("MISSION_ITEM_INT {}", m.seq),
        MavMessage::MISSION_REQUEST_INT(m) => format!("MISSION_REQUEST_INT {}", m.seq),
        MavMessage::MISSION_REQUEST(m) => format!("MISSION_REQUEST {}", m.seq),
        MavMessage::MISSION_COUNT(m) => format!("MISSION_COUNT {}", m.count),
        MavMessage::MISSION_ACK(m) => format!("MISSION_ACK {:?}", m.mavtype),
        other => mavlink::Message::message_name(other).to_string(),
    }
}

impl Sim {
    /// One-way latency of ground-station messages.
    pub(crate) const GCS_LATENCY: Duration = Duration::from_millis(2);
    /// How often the vehicle's `on_tick` runs.
    pub(crate) const TICK: Duration = Duration::from_millis(50);

    /// A link with `vehicle` on it, at virtual time zero.
    pub fn new(vehicle: MockVehicle) -> Self {
        let mut sim = Sim {
            vehicle,
            now: Duration::ZERO,
            queue: BinaryHeap::new(),
            order: 0,
            generation: 0,
            tracing: false,
            trace: Vec::new(),
        };
        sim.push(Duration::ZERO, Ev::Tick);
        sim
    }

    /// Virtual time now.
    pub fn now(&self) -> Duration {
        self.now
    }

    fn push(&mut self, at: Duration, ev: Ev) {
        self.order += 1;
        self.queue.push(Reverse(Queued {
            at,
            order: self.order,
            ev,
        }));
    }

    fn schedule(&mut self, outs: Vec<Outgoing>) {
        for o in outs {
            let peers: Vec<PeerId> = match o.to {
                Dest::Peer(p) => vec![p],
                // Only peers that have spoken are known; the sim keeps it
                // simple and delivers broadcasts to peer 0 and 1.
                Dest::All => vec![0, 1],
            };
            for peer in peers {
                self.push(
                    self.now + o.delay + Self::GCS_LATENCY,
                    Ev::ToGcs {
                        peer,
                        msg: o.msg.clone(),
                    },
                );
            }
        }
    }

    /// Run `tx` as the ground station on transport peer `peer` until it
    /// finishes, or until `budget` of virtual time has passed.
    pub fn run<T: Transaction>(
        &mut self,
        peer: PeerId,
        ep: Endpoints,
        tx: &mut T,
        budget: Duration,
    ) -> SimOutcome<T::Output> {
        let start = self.now;
        let mut events = Vec::new();
        let mut current_timer = None;
        let mut pending: Vec<Action<T::Output>> = tx.start();
        loop {
            for a in pending.drain(..) {
                match a {
                    Action::Send(msg) => {
                        let from = (ep.own_system, ep.own_component);
                        self.push(
                            self.now + Self::GCS_LATENCY,
                            Ev::ToVehicle { peer, from, msg },
                        );
                    }
                    Action::StartTimer(d) => {
                        self.generation += 1;
                        current_timer = Some(self.generation);
                        self.push(
                            self.now + d,
                            Ev::Timer {
                                generation: self.generation,
                            },
                        );
                    }
                    Action::Event(e) => events.push(e),
                    Action::Done(r) => {
                        return SimOutcome {
                            result: r.map_err(SimError::Protocol),
                            elapsed: self.now - start,
                            events,
                        };
                    }
                }
            }
            let Some(Reverse(q)) = self.queue.pop() else {
                return SimOutcome {
                    result: Err(SimError::Stalled(self.now - start)),
                    elapsed: self.now - start,
                    events,
                };
            };
            if q.at.saturating_sub(start) > budget {
                self.queue.push(Reverse(q));
                return SimOutcome {
                    result: Err(SimError::Stalled(budget)),
                    elapsed: budget,
                    events,
                };
            }
            self.now = q.at;
            match q.ev {
                Ev::Tick => {
                    let outs = self.vehicle.on_tick(self.now);
                    if self.tracing {
                        for o in outs.iter().filter(|o| {
                            !matches!(
                                o.msg,
                                MavMessage::HEARTBEAT(_) | MavMessage::MISSION_CURRENT(_)
                            )
                        }) {
                            self.trace.push(format!(
                                "{:?} vehicle timer => {}",
                                self.now,
                                brief(&o.msg)
                            ));
                        }
                    }
                    self.schedule(outs);
                    self.push(self.now + Self::TICK, Ev::Tick);
                }
                Ev::ToVehicle { peer, from, msg } => {
                    let outs = self.vehicle.on_message(self.now, peer, from, &msg);
                    if self.tracing {
                        let answers: Vec<String> = outs.iter().map(|o| brief(&o.msg)).collect();
                        self.trace.push(format!(
                            "{:?} gcs -> vehicle {} => {answers:?}",
                            self.now,
                            brief(&msg)
                        ));
                    }
                    self.schedule(outs);
                }
                Ev::ToGcs { peer: p, msg } if p == peer => {
                    if self.tracing
                        && !matches!(
                            msg,
                            MavMessage::HEARTBEAT(_) | MavMessage::MISSION_CURRENT(_)
                        )
                    {
                        self.trace
                            .push(format!("{:?} vehicle -> gcs {}", self.now, brief(&msg)));
                    }
                    pending = tx.on_message(self.vehicle.config().system, &msg);
                }
                Ev::ToGcs { .. } => {}
                Ev::Timer { generation } if current_timer == Some(generation) => {
                    current_timer = None;
                    pending = tx.on_timeout();
                }
                Ev::Timer { .. } => {}
            }
        }
    }
}
