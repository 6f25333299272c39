//! The mission's file formats: each reads from `impl Read` or text and
//! writes to `impl Write`, and every item it reads goes through
//! `mission::validate`. [`qgc_plan`] is QGroundControl's .plan, [`wpl`]
//! QGC WPL 110 .waypoints (Mission Planner), [`plan_json`] the records
//! plan.json keeps, [`geojson`] and [`kml`] the GIS exports.

pub mod geojson;
pub mod kml;
pub mod plan_json;
pub mod qgc_plan;
pub mod wpl;
