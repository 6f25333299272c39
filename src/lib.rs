//! dhole: offline 3D path planning for quadrotor UAVs over hilly terrain,
//! and the mission export and MAVLink upload that make the plan flyable.
//!
//! The planner core (terrain, path, fitness, optimizers, frames, mission
//! model and file formats) is pure and synchronous; only `link` does I/O.

pub mod apterrain;
pub mod atomic;
pub mod config;
pub mod cpu;
pub mod experiment;
pub mod fastmath;
pub mod fitness;
pub mod flight;
pub mod frames;
pub mod link;
pub mod mission;
pub mod optim;
pub mod par;
pub mod path;
pub mod plan;
pub mod render;
pub mod terrain;
