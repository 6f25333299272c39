//! The mission file (TOML): every scenario and algorithm setting, with the
//! paper's values (Table 3) as defaults, validated into a checked
//! configuration before any work starts.
//!
//! Errors name the file, the key (as a dotted path) and the reason, so a user
//! can fix a broken file without reading the source.
//!
//! The parts, all re-exported here (this module is the public face):
//! the schema (`schema.rs`: one type per TOML table, with the defaults),
//! the resolution of a mission over a DEM into the local map (`geo.rs`:
//! [`PointSpec`], [`GeoMission`]),
//! reading ([`load`] and [`parse`], with [`ConfigError`]), the checks and
//! their limits ([`MissionConfig::validate`], [`MAX_BUDGET`], ...) and the
//! profiles' defaults ([`Profile`], [`Algorithm`], [`FLIGHT_BUDGET`], ...).
//!
//! ```
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper.toml");
//! let cfg = dhole::config::load(std::path::Path::new(path)).unwrap();
//! assert_eq!(cfg.planner.population, 50);
//! assert!(cfg.straight_line() > 0.0);
//!
//! // A misspelt key is refused, naming the file and the key.
//! let text = "start = [10.0, 10.0, 10.0]\ngoal = [90.0, 90.0, 30.0]\n[map]\nsize_z = 3.0\n";
//! let err = dhole::config::parse(text, std::path::Path::new("bad.toml")).unwrap_err();
//! let shown = err.to_string();
//! assert!(shown.starts_with("bad.toml: line 4"), "{shown}");
//! assert!(shown.contains("size_z"), "{shown}");
//! ```

mod geo;
mod load;
mod profile;
mod schema;
mod validate;

pub use geo::GeoMission;
pub use load::{load, parse, ConfigError};
pub(crate) use profile::FLIGHT_POLISH;
pub use profile::{Algorithm, Profile, FLIGHT_BUDGET};
pub use schema::{HomeConfig, MapConfig, MissionConfig, PlannerConfig, TerrainConfig};
pub(crate) use schema::{TerrainModel, MIN_AGL_BAND_M};
pub use validate::MAX_BUDGET;
