//! The MAVLink link: getting a [`RawMission`](crate::mission::raw::RawMission)
//! onto a vehicle, reading it back, clearing it, and proving it got there.
//!
//! The layer is split the way the protocol is: the ground-station side of the
//! mission protocol ([`upload`], [`download`] and [`clear`], on the common
//! ground of [`transaction`], failing with an [`error`]) and the vehicle side
//! ([`mock`]) are pure state machines (a message or a timer expiry in,
//! messages to send and a verdict out) that touch no sockets and no clocks,
//! so every retry and every fault can be scripted in a unit test or simulated
//! in virtual time ([`sim`]). The tokio code is kept thin and apart:
//! [`driver`] runs a ground-station transaction over a rust-mavlink
//! connection, [`mock_runner`] serves the mock vehicle on UDP, TCP or serial.
//! [`params`] reads the vehicle's parameters by name the same way.
//! [`items`] converts between the raw mission and MISSION_ITEM_INT,
//! [`verify`] compares what was sent with what came back, [`signing`] loads
//! MAVLink 2 signing keys.

pub mod address;
pub mod clear;
pub mod download;
pub mod driver;
pub mod error;
pub mod fence_items;
pub mod items;
pub mod mock;
pub mod mock_runner;
pub mod params;
pub mod signing;
pub mod sim;
pub mod storage;
pub mod terrain;
pub mod terrain_driver;
pub(crate) mod terrain_vehicle;
pub mod tlog;
pub mod transaction;
pub mod upload;
pub mod verify;
pub mod wire;

pub use mavlink::dialects::ardupilotmega::MavMessage;

/// MAV_COMP_ID_MISSIONPLANNER: the component id a mission-planning GCS uses.
pub const GCS_COMPONENT: u8 = 190;
/// The system id ground stations conventionally use.
pub const GCS_SYSTEM: u8 = 255;
