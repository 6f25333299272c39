//! Generic helpers the domain modules share: none of them knows about
//! terrain, paths or missions.

pub mod atomic_write;
pub(crate) mod cpu;
pub(crate) mod fastmath;
pub(crate) mod input;
pub(crate) mod plane;
