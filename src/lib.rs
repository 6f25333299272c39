//! dhole: offline 3D path planning for quadrotor UAVs over hilly terrain,
//! and the mission export and MAVLink upload that make the plan flyable.
//!
//! The planner core (terrain, path, fitness, optimizers, frames, mission
//! model and file formats) is pure and synchronous; only `link` does I/O.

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
mod util;

/// All-or-nothing output files: what every command that writes results
/// uses, so a failed or interrupted command leaves no half-written set.
pub use util::atomic_write as output;
