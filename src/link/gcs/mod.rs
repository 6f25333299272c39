//! The ground-station side of the link.
//!
//! The mission protocol as pure state machines: [`upload`], [`download`]
//! and [`clear`] on the common ground of [`transaction`], and [`params`],
//! which reads the vehicle's parameters by name the same way. [`verify`]
//! compares what was sent with what came back. [`terrain`] answers the
//! vehicle's TERRAIN_REQUEST. The tokio side: [`driver`] runs a transaction
//! over a rust-mavlink connection, [`terrain_driver`] runs the terrain
//! server over the driver's session. [`tlog`] reads the telemetry logs
//! ground stations record.

pub mod clear;
pub mod download;
pub mod driver;
pub mod params;
pub mod terrain;
pub mod terrain_driver;
pub mod tlog;
pub mod transaction;
pub mod upload;
pub mod verify;
