//! plan.json as the link and check commands read it: the planner's record,
//! the one beside a mission file, and the heights of its terrain.

use crate::cli::CliError;
use anyhow::anyhow;
use dhole::apterrain::ground::PlanHeights;
use dhole::mission::{read_bounded_text, MissionFormat};
use dhole::plan::validate_plan_record;
use dhole::plan::PlanRecord;
use std::path::{Path, PathBuf};

/// Read a plan.json as the planner's record; a file that is not a valid
/// plan (see [`validate_plan_record`]) is bad input.
pub(crate) fn read_plan_file(path: &Path) -> Result<PlanRecord, CliError> {
    let text = read_bounded_text(path).map_err(CliError::bad_input)?;
    let plan: PlanRecord = serde_json::from_str(&text).map_err(|e| {
        CliError::bad_input(anyhow!(
            "{}: line {}, column {}: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })?;
    validate_plan_record(&plan)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", path.display())))?;
    Ok(plan)
}

/// The plan.json holding the terrain of `file`: the file itself, or the
/// plan.json `dhole plan` wrote beside it.
pub(crate) fn plan_json_of(file: &Path) -> Option<PathBuf> {
    if MissionFormat::from_path(file) == Some(MissionFormat::PlanJson) {
        return Some(file.to_path_buf());
    }
    let beside = file.parent().unwrap_or(Path::new(".")).join("plan.json");
    beside.is_file().then_some(beside)
}

/// The heights AMSL of the ground `plan` (a plan.json) was made over: its
/// DEM when it has one, else its Gaussian terrain.
pub(crate) fn heights_of(plan: &Path) -> Result<PlanHeights, CliError> {
    let record = read_plan_file(plan)?;
    record
        .heights()
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", plan.display())))
}
