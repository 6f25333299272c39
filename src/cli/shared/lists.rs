//! The three lists a vehicle holds (mission, fence, rally points), as the
//! link commands read them from a file and choose them with `--only`.
//!
//! A .plan carries all three (QGroundControl's `mission`, `geoFence` and
//! `rallyPoints`); a plan.json carries its fence and rally points in map
//! metres, placed on the earth through its home; a .waypoints file holds a
//! mission only. By default every list the file can carry is sent, an
//! empty one too (as QGroundControl does: it clears what the vehicle held).

use super::plan_json::{heights_of, plan_json_of, read_plan_file};
use crate::cli::CliError;
use anyhow::anyhow;
use clap::ValueEnum;
use dhole::apterrain::HeightSource;
use dhole::mission::fence::raw::{RawFence, RawRally};
use dhole::mission::raw::RawMission;
use dhole::mission::{read_bounded_text, read_raw_mission, MissionFormat};
use dhole::plan::pipeline::{anchor_for, geo_of};
use std::path::Path;

/// One of the vehicle's lists (MAVLink mission_type 0, 1, 2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ListKind {
    /// The mission (mission_type 0).
    Mission,
    /// The geofence (mission_type 1).
    Fence,
    /// The rally points (mission_type 2).
    Rally,
}

impl ListKind {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            ListKind::Mission => "mission",
            ListKind::Fence => "fence",
            ListKind::Rally => "rally",
        }
    }
}

/// Whether the vehicle answered that it keeps no such list
/// (MAV_MISSION_UNSUPPORTED), as a vehicle without fence or rally support does.
pub fn unsupported(e: &dhole::link::gcs::driver::DriverError) -> bool {
    use dhole::link::error::ProtocolError;
    use dhole::link::gcs::driver::DriverError;
    use mavlink::dialects::ardupilotmega::MavMissionResult;
    matches!(
        e,
        DriverError::Protocol(ProtocolError::Rejected {
            result: MavMissionResult::MAV_MISSION_UNSUPPORTED,
            ..
        })
    )
}

/// The MAVLink mission_type of a fence or rally list.
pub fn mission_type(kind: ListKind) -> mavlink::dialects::ardupilotmega::MavMissionType {
    use mavlink::dialects::ardupilotmega::MavMissionType;
    match kind {
        ListKind::Mission => MavMissionType::MAV_MISSION_TYPE_MISSION,
        ListKind::Fence => MavMissionType::MAV_MISSION_TYPE_FENCE,
        ListKind::Rally => MavMissionType::MAV_MISSION_TYPE_RALLY,
    }
}

/// What a file holds for the vehicle.
pub struct Lists {
    /// The mission.
    pub mission: RawMission,
    /// The fence (empty when the file has none).
    pub fence: RawFence,
    /// Rally points.
    pub rally: Vec<RawRally>,
    /// Whether the file can carry a fence and rally points at all.
    pub has_geo: bool,
}

impl Lists {
    /// The lists to send: `only`, or every list the file can carry.
    pub fn selected(&self, only: &Option<Vec<ListKind>>) -> Vec<ListKind> {
        match only {
            Some(v) => {
                let mut v = v.clone();
                v.dedup();
                v
            }
            None if self.has_geo => vec![ListKind::Mission, ListKind::Fence, ListKind::Rally],
            None => vec![ListKind::Mission],
        }
    }
}

/// Read the lists of a mission file (.plan, .waypoints or plan.json).
pub fn read_lists(file: &Path) -> Result<Lists, CliError> {
    let mission = read_raw_mission(file).map_err(CliError::bad_input)?;
    let named = |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", file.display()));
    match MissionFormat::from_path(file) {
        Some(MissionFormat::Plan) => {
            let text = read_bounded_text(file).map_err(CliError::bad_input)?;
            let (fence, rally) =
                dhole::mission::formats::qgc_plan::read_plan_fence(&text).map_err(|e| named(&e))?;
            Ok(Lists {
                mission,
                fence,
                rally,
                has_geo: true,
            })
        }
        Some(MissionFormat::PlanJson) => {
            let record = read_plan_file(file)?;
            let (fence, rally) = match (
                record.home,
                record.fence.is_some() || !record.rally.is_empty(),
            ) {
                (Some(home), true) => {
                    // The ground the plan was made over ties its map to
                    // the earth (over a DEM, map z is near AMSL).
                    let ground = record.ground().map_err(|e| named(&e))?;
                    let anchor = anchor_for(record.start, &ground, home).map_err(|e| named(&e))?;
                    geo_of(&record, &anchor)
                }
                _ => (RawFence::default(), Vec::new()),
            };
            Ok(Lists {
                mission,
                fence,
                rally,
                has_geo: true,
            })
        }
        _ => Ok(Lists {
            mission,
            fence: RawFence::default(),
            rally: Vec::new(),
            has_geo: false,
        }),
    }
}

/// Refuse, before anything is sent, a fence or rally list no vehicle
/// should get (exit 2, naming what and where); the terrain is taken from
/// the plan.json of `file` where there is one.
pub fn check_lists(file: &Path, lists: &Lists, send: &[ListKind]) -> Result<(), CliError> {
    let fence = if send.contains(&ListKind::Fence) {
        lists.fence.clone()
    } else {
        RawFence::default()
    };
    let rally: &[RawRally] = if send.contains(&ListKind::Rally) {
        &lists.rally
    } else {
        &[]
    };
    let heights = plan_json_of(file).and_then(|p| heights_of(&p).ok());
    let ground = heights
        .as_ref()
        .map(|h| move |lat: f64, lon: f64| h.height_amsl(lat, lon));
    let ground_ref = ground
        .as_ref()
        .map(|g| g as &dyn Fn(f64, f64) -> Option<f64>);
    dhole::mission::fence::upload::check_for_upload(&lists.mission, &fence, rally, ground_ref)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}; nothing was uploaded", file.display())))
}
