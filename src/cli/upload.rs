//! `dhole upload FILE --connect ADDR [--verify]`: put a mission file on a
//! vehicle with the MAVLink mission protocol and, with `--verify`, download
//! it back and compare. Also holds the link options that `download` and
//! `clear` share.

use super::shared::link::{describe, driver_error, runtime, LinkArgs, Progress};
use super::shared::lists::{check_lists, read_lists, ListKind};
use super::CliError;
use clap::Args as ClapArgs;
use dhole::link::error::ProtocolError;
use dhole::link::gcs::driver::{DriverError, Session};
use dhole::link::gcs::verify::{compare, compare_list};
use dhole::link::storage::List;
use dhole::mission::fence::items::{fence_items, rally_items};
use dhole::mission::raw::Firmware;
use dhole::mission::vehicle_params::{parameter_names, FlightParams};
use mavlink::dialects::ardupilotmega::MavMissionType;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Upload a mission file (.plan, .waypoints or plan.json) to a vehicle.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Mission file: plan.json, .plan or .waypoints.
    pub file: PathBuf,
    #[command(flatten)]
    pub link: LinkArgs,
    /// Download the mission back and compare it with the file.
    #[arg(long)]
    pub verify: bool,
    /// After the upload, stay connected and answer the vehicle's
    /// TERRAIN_REQUEST with the plan's terrain until it has stopped asking
    /// for --terrain-idle seconds.
    #[arg(long)]
    pub serve_terrain: bool,
    /// plan.json with the terrain to serve (default: the file itself if it
    /// is one, or the plan.json beside it).
    #[arg(long, requires = "serve_terrain")]
    pub plan: Option<PathBuf>,
    /// Seconds without a terrain request after which serving ends.
    #[arg(long, default_value_t = 5.0, requires = "serve_terrain")]
    pub terrain_idle: f64,
    #[command(flatten)]
    pub terrain: super::shared::terrain::TerrainArgs,
    /// Which lists to send, comma-separated (default: every list the file
    /// carries: mission, fence and rally for .plan and plan.json, the
    /// mission for .waypoints). An empty fence or rally list is sent too,
    /// and clears the vehicle's.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub only: Option<Vec<ListKind>>,
    /// Send a mission that fails its pre-flight check (terrain, obstacles,
    /// limits and fence, as `dhole check` judges them, and the vehicle's
    /// own parameters, read from it before sending), and say so.
    #[arg(long)]
    pub force: bool,
}

const PARTIAL: &str = "warning: the vehicle may now hold a partial or broken mission \
(ArduPilot replaces its mission as soon as MISSION_COUNT arrives): upload again, or run `dhole clear`, before flying";

/// The plan.json whose terrain `--serve-terrain` serves.
fn terrain_plan(args: &Args) -> PathBuf {
    if let Some(p) = &args.plan {
        return p.clone();
    }
    if dhole::mission::MissionFormat::from_path(&args.file)
        == Some(dhole::mission::MissionFormat::PlanJson)
    {
        return args.file.clone();
    }
    args.file
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join("plan.json")
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let cfg = args.link.config()?;
    let lists = read_lists(&args.file)?;
    let send = lists.selected(&args.only);
    if !lists.has_geo && send.iter().any(|k| *k != ListKind::Mission) {
        return Err(CliError::bad_input(anyhow::anyhow!(
            "{}: a .waypoints file carries no fence or rally points (use a .plan or plan.json)",
            args.file.display()
        )));
    }
    check_lists(&args.file, &lists, &send)?;
    // Judged before any link opens: a refused mission sends nothing.
    super::shared::preflight::gate(&args.file, &lists, &send, args.force)?;
    let mission = lists.mission.clone();
    // Everything the terrain step needs is checked before anything is sent.
    let terrain = if args.serve_terrain {
        if !(args.terrain_idle.is_finite() && args.terrain_idle > 0.0) {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "--terrain-idle {}: expected a positive number of seconds",
                args.terrain_idle
            )));
        }
        Some(super::shared::terrain::terrain_of(
            &terrain_plan(&args),
            args.terrain.terrain_placement,
        )?)
    } else {
        None
    };
    let rt = runtime()?;
    rt.block_on(async {
        let mut session = Session::open(&cfg).await.map_err(driver_error)?;
        // The fence and rally lists for this vehicle's firmware, refused
        // before anything is sent if the firmware cannot take them.
        let firmware = session.vehicle().firmware;
        let bad = |e: &dyn std::fmt::Display| {
            CliError::bad_input(anyhow::anyhow!(
                "{}: {e}; nothing was uploaded",
                args.file.display()
            ))
        };
        let mut others = Vec::new();
        let explicit = args.only.is_some();
        let mut send = send.clone();
        if session.mavlink1() && send.iter().any(|k| *k != ListKind::Mission) {
            if explicit {
                return Err(CliError::bad_input(anyhow::anyhow!(
                    "the vehicle speaks MAVLink 1, whose frames carry no mission_type: its fence and rally lists cannot be addressed; nothing was uploaded"
                )));
            }
            eprintln!("note: the vehicle speaks MAVLink 1, whose frames carry no mission_type: sending the mission only");
            send.retain(|k| *k == ListKind::Mission);
        }
        if send.contains(&ListKind::Fence) {
            let items = fence_items(&lists.fence, firmware).map_err(|e| bad(&e))?;
            others.push((
                ListKind::Fence,
                MavMissionType::MAV_MISSION_TYPE_FENCE,
                items,
            ));
        }
        if send.contains(&ListKind::Rally) {
            let items = rally_items(&lists.rally, firmware).map_err(|e| bad(&e))?;
            others.push((
                ListKind::Rally,
                MavMissionType::MAV_MISSION_TYPE_RALLY,
                items,
            ));
        }
        if send.contains(&ListKind::Mission) {
            // Judged before anything is sent: a refusal leaves the
            // vehicle's lists as they were.
            let (params, source) = vehicle_params(&mut session, firmware, args.force).await?;
            super::shared::preflight::params_gate(&args.file, &lists, &params, source, args.force)?;
        }
        let mut code = ExitCode::SUCCESS;
        if send.contains(&ListKind::Mission) {
            code = upload_and_verify(&args, &mission, &mut session).await?;
        } else {
            describe(&session.vehicle());
        }
        for (kind, t, items) in others {
            upload_list(&args, kind, t, &items, explicit, &mut session).await?;
        }
        if let Some(terrain) = terrain {
            let until = dhole::link::gcs::terrain_driver::ServeUntil {
                idle: Some(Duration::from_secs_f64(args.terrain_idle)),
            };
            super::shared::terrain::serve(&mut session, terrain, &args.terrain, until).await?;
        }
        Ok(code)
    })
}

/// The vehicle's flight parameters, read by name (see
/// [`dhole::link::gcs::params`]), and whether they came from the vehicle. A
/// vehicle that answers no parameter read is a link failure (exit 3),
/// unless `force`, when the firmware's defaults stand in and a warning
/// says so. A value the model refuses (a rate of 0) is refused (exit 1)
/// unless `force`, when the defaults stand in for it. The second value
/// says where the parameters came from.
async fn vehicle_params(
    session: &mut Session,
    firmware: Firmware,
    force: bool,
) -> Result<(FlightParams, &'static str), CliError> {
    let names = parameter_names(firmware);
    let progress = Progress::new("parameters");
    let read = session
        .read_params(&names, &mut |e| progress.event(e))
        .await;
    progress.finish();
    let read = match read {
        Ok(r) => r,
        Err(e @ DriverError::Protocol(ProtocolError::Timeout { .. })) if force => {
            eprintln!("warning: --force: {e}; judging the mission at the firmware's defaults");
            return Ok((
                FlightParams::defaults(firmware),
                "the firmware's defaults: the vehicle answered no parameter read",
            ));
        }
        Err(e @ DriverError::Protocol(ProtocolError::Timeout { .. })) => {
            return Err(CliError::link(anyhow::anyhow!(
                "{e}: the mission cannot be checked against the vehicle's parameters; nothing was sent (--force sends it judged at the firmware's defaults)"
            )))
        }
        Err(e) => return Err(driver_error(e)),
    };
    if !read.missing.is_empty() {
        eprintln!(
            "note: the vehicle has no value for {} (older firmware lacks some): their firmware defaults are used",
            read.missing.join(", ")
        );
    }
    match FlightParams::from_params(firmware, &read.values) {
        Ok(p) => Ok((p, "read from the vehicle")),
        Err(e) if force => {
            eprintln!("warning: --force: the vehicle's {e}; judging the mission at the firmware's defaults");
            Ok((
                FlightParams::defaults(firmware),
                "the firmware's defaults: the vehicle's values are refused",
            ))
        }
        Err(e) => Err(CliError::failed(anyhow::anyhow!(
            "the vehicle's {e}; nothing was sent (--force sends it anyway)"
        ))),
    }
}

/// Upload one fence or rally list and, with `--verify`, read it back and
/// compare (exit 1 on a difference).
async fn upload_list(
    args: &Args,
    kind: ListKind,
    mission_type: MavMissionType,
    items: &[dhole::mission::raw::RawItem],
    explicit: bool,
    session: &mut Session,
) -> Result<(), CliError> {
    let name = kind.name();
    let system = session.vehicle().system;
    let progress = Progress::new(name);
    let result = session
        .upload_list(items, mission_type, &mut |e| progress.event(e))
        .await;
    progress.finish();
    let confirmed = match result {
        Ok(_) => {
            println!("{name}: uploaded {} items to system {system}", items.len());
            true
        }
        Err(DriverError::Protocol(e @ ProtocolError::Unconfirmed { .. })) => {
            eprintln!("warning: {name}: {e}; downloading the list to check");
            false
        }
        // An empty list for a vehicle that keeps none: nothing to do.
        Err(e) if super::shared::lists::unsupported(&e) && items.is_empty() && !explicit => {
            eprintln!("note: the vehicle keeps no {name} list (MAV_MISSION_UNSUPPORTED); the file has none");
            return Ok(());
        }
        Err(e) => return Err(driver_error(e)),
    };
    if !args.verify && confirmed {
        return Ok(());
    }
    let progress = Progress::new(&format!("verify {name}"));
    let back = session
        .download_list(mission_type, &mut |e| progress.event(e))
        .await;
    progress.finish();
    let back = back.map_err(driver_error)?;
    let list = match kind {
        ListKind::Mission => List::Mission,
        ListKind::Fence => List::Fence,
        ListKind::Rally => List::Rally,
    };
    let diffs = compare_list(session.vehicle().firmware, list, items, &back);
    if !diffs.is_empty() {
        for d in &diffs {
            eprintln!("mismatch: {name}: {d}");
        }
        return Err(CliError::failed(anyhow::anyhow!(
            "verify failed: {} difference(s) between the {name} of {} and the vehicle's",
            diffs.len(),
            args.file.display()
        )));
    }
    if !confirmed {
        println!(
            "{name}: uploaded {} items to system {system} (confirmed by download)",
            items.len()
        );
    }
    println!(
        "verified {name}: the vehicle holds the {} items sent",
        items.len()
    );
    Ok(())
}

async fn upload_and_verify(
    args: &Args,
    mission: &dhole::mission::raw::RawMission,
    session: &mut Session,
) -> Result<ExitCode, CliError> {
    let mission = mission.clone();
    {
        let vehicle = session.vehicle();
        describe(&vehicle);
        if mission.firmware != vehicle.firmware && mission.firmware != Firmware::Generic {
            eprintln!(
                "warning: {} is written for {:?} but the vehicle gets {:?} conventions",
                args.file.display(),
                mission.firmware,
                vehicle.firmware
            );
        }
        let progress = Progress::new("upload");
        let result = session.upload(&mission, &mut |e| progress.event(e)).await;
        progress.finish();
        let home = if vehicle.firmware == Firmware::ArduPilot {
            " (plus ArduPilot's home at seq 0)"
        } else {
            ""
        };
        let confirmed = match result {
            Ok(uploaded) => {
                let opaque = if uploaded.opaque_id != 0 {
                    format!(", opaque_id {}", uploaded.opaque_id)
                } else {
                    String::new()
                };
                println!(
                    "uploaded {} items{home} to system {}{opaque}",
                    mission.items.len(),
                    vehicle.system
                );
                if !args.verify {
                    return Ok(ExitCode::SUCCESS);
                }
                true
            }
            Err(e @ DriverError::Items(_)) => return Err(driver_error(e)),
            // Every item went out but the ACK never came: download and see.
            Err(DriverError::Protocol(e @ ProtocolError::Unconfirmed { .. })) => {
                eprintln!("warning: {e}; downloading the mission to check");
                false
            }
            Err(e) => {
                eprintln!("{PARTIAL}");
                return Err(driver_error(e));
            }
        };
        let progress = Progress::new("verify");
        let result = session.download(&mut |e| progress.event(e)).await;
        progress.finish();
        let (stored, opaque_id) = result.map_err(|e| {
            if confirmed {
                eprintln!("warning: the upload was accepted but could not be verified");
            } else {
                eprintln!("{PARTIAL}");
            }
            driver_error(e)
        })?;
        if !confirmed && compare(&mission, &stored).is_empty() {
            println!(
                "uploaded {} items{home} to system {} (confirmed by download)",
                mission.items.len(),
                vehicle.system
            );
        }
        let diffs = compare(&mission, &stored);
        if diffs.is_empty() {
            let opaque = if opaque_id != 0 {
                format!(" (opaque_id {opaque_id})")
            } else {
                String::new()
            };
            println!(
                "verified: the vehicle holds the {} items sent{opaque}",
                mission.items.len()
            );
            Ok(ExitCode::SUCCESS)
        } else {
            for d in &diffs {
                eprintln!("mismatch: {d}");
            }
            eprintln!("{PARTIAL}");
            Err(CliError::failed(anyhow::anyhow!(
                "verify failed: {} difference(s) between {} and the vehicle's mission",
                diffs.len(),
                args.file.display()
            )))
        }
    }
}
