//! The MAVLink link: getting a [`RawMission`](crate::mission::raw::RawMission)
//! onto a vehicle, reading it back, clearing it, and proving it got there.
//!
//! The layer is split the way the protocol is: the ground-station side
//! ([`gcs`]: upload, download, clear, parameter reads, verify, the terrain
//! server) and the vehicle side ([`vehicle`]: the mock autopilot) are pure
//! state machines (a message or a timer expiry in, messages to send and a
//! verdict out) that touch no sockets and no clocks, so every retry and
//! every fault can be scripted in a unit test or simulated in virtual time
//! ([`sim`], which runs the one against the other). The tokio code is kept
//! thin and apart: [`gcs::driver`] runs a ground-station transaction over a
//! rust-mavlink connection, [`vehicle::mock_runner`] serves the mock
//! vehicle on UDP, TCP or serial.
//!
//! What both sides share stays here: [`address`] parses link addresses,
//! [`error`] names why a transaction failed, [`items`] converts between the
//! raw mission and MISSION_ITEM_INT, [`storage`] is what a firmware keeps
//! of an item, [`signing`] loads MAVLink 2 signing keys and [`wire`] frames
//! messages.

pub mod address;
pub mod error;
pub mod gcs;
pub mod items;
pub mod signing;
pub mod sim;
pub mod storage;
pub mod vehicle;
pub mod wire;

pub use mavlink::dialects::ardupilotmega::MavMessage;

/// MAV_COMP_ID_MISSIONPLANNER: the component id a mission-planning GCS uses.
pub(crate) const GCS_COMPONENT: u8 = 190;
/// The system id ground stations conventionally use.
pub(crate) const GCS_SYSTEM: u8 = 255;
