//! The vehicle side of the link: the mock autopilot ([`mock`], a state
//! machine without I/O), what it asks of a ground station's terrain server
//! ([`terrain`]), and [`mock_runner`], which serves it on UDP, TCP or
//! serial.

pub mod mock;
pub mod mock_runner;
pub(crate) mod terrain;
