//! What the subcommands share: argument types, plan.json loading, the
//! judgment of a mission file, report lines, the link and its lists.
//! Domain logic stays in the library; these are the CLI's own pieces.

pub(crate) mod files;
pub(crate) mod judge;
pub(crate) mod limits;
pub(crate) mod link;
pub(crate) mod lists;
pub(crate) mod mission_files;
pub(crate) mod plan_json;
pub(crate) mod preflight;
pub(crate) mod progress;
pub(crate) mod report;
pub(crate) mod terrain;
pub(crate) mod vehicle_params;
