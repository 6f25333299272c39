//! dhole: offline 3D path planning for quadrotor UAVs over hilly terrain,
//! and the mission export and MAVLink upload that make the plan flyable.
//!
//! The planner core (terrain, path, fitness, optimizers, frames, mission
//! model and file formats) is pure and synchronous; only `link` does I/O.
//!
//! From a mission file to a vehicle, in the order the data flows:
//! [`config`] reads the mission file; [`terrain`] makes the ground (Gaussian
//! peaks or a DEM) and its obstacles; [`path`] is the cubic B-spline;
//! [`fitness`] is the paper's objective and [`flight`] the default one
//! along the whole curve; [`optim`] holds the optimizers and the run that
//! counts their evaluations; [`plan`] ties these into one planning run and
//! its `plan.json` record; [`mission`] samples the curve into waypoints,
//! checks them, and reads and writes .plan, .waypoints, GeoJSON and KML;
//! [`frames`] converts between the local map and WGS84; [`link`] speaks
//! the MAVLink mission protocol (and holds the mock autopilot);
//! [`apterrain`] writes ArduPilot's terrain files. [`render`] draws plans
//! and [`experiment`] runs the paper's comparisons; [`track`] judges a
//! flown track (read from a telemetry log by [`link::gcs::tlog`]) against its plan.

#![deny(missing_docs)]

pub mod apterrain;
pub mod config;
pub mod experiment;
pub mod fitness;
pub mod flight;
pub mod frames;
pub mod link;
pub mod mission;
pub mod optim;
pub mod path;
pub mod plan;
pub mod render;
pub mod terrain;
pub mod track;
mod util;

/// All-or-nothing output files: what every command that writes results
/// uses, so a failed or interrupted command leaves no half-written set.
pub use util::atomic_write as output;
