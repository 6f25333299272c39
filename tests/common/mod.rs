//! Helpers shared by the integration tests: the mock and peer vehicles
//! (`link`), ArduCopter SITL (`sitl`), picture checks (`render`) and DEM
//! files made on the fly (`dem`).

pub mod dem;
pub mod link;
pub mod render;
pub mod sitl;
