//! `dhole download --connect ADDR -o FILE`: read the vehicle's mission and
//! write it as .plan or .waypoints (by extension). A .plan gets the
//! vehicle's fence and rally points too (QGroundControl's `geoFence` and
//! `rallyPoints`); `--only` chooses which lists are read.

use super::shared::link::{describe, driver_error, runtime, LinkArgs, Progress};
use super::shared::lists::ListKind;
use super::CliError;
use clap::Args as ClapArgs;
use dhole::link::gcs::driver::Session;
use dhole::mission::fence::items::{fence_from_items, rally_from_items};
use dhole::mission::fence::raw::RawFence;
use std::path::PathBuf;
use std::process::ExitCode;

/// Download the vehicle's mission to a .plan or .waypoints file.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Output file: .plan or .waypoints.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub link: LinkArgs,
    /// Which lists to read, comma-separated (default: mission, fence and
    /// rally for a .plan, the mission for a .waypoints file).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub only: Option<Vec<ListKind>>,
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let cfg = args.link.config()?;
    let ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("");
    if !matches!(ext, "plan" | "waypoints") {
        return Err(CliError::bad_input(anyhow::anyhow!(
            "{}: the output must be a .plan or .waypoints file",
            args.output.display()
        )));
    }
    let is_plan = ext == "plan";
    let only = args.only.clone().unwrap_or_else(|| {
        if is_plan {
            vec![ListKind::Mission, ListKind::Fence, ListKind::Rally]
        } else {
            vec![ListKind::Mission]
        }
    });
    if !is_plan && only.iter().any(|k| *k != ListKind::Mission) {
        return Err(CliError::bad_input(anyhow::anyhow!(
            "{}: a .waypoints file holds no fence or rally points (write a .plan)",
            args.output.display()
        )));
    }
    writable_target(&args.output)?;
    let rt = runtime()?;
    let (mission, opaque_id, fence, rally) = rt.block_on(async {
        let mut session = Session::open(&cfg).await.map_err(driver_error)?;
        describe(&session.vehicle());
        let (mission, opaque_id) = if only.contains(&ListKind::Mission) {
            let progress = Progress::new("download");
            let result = session.download(&mut |e| progress.event(e)).await;
            progress.finish();
            result.map_err(driver_error)?
        } else {
            let firmware = session.vehicle().firmware;
            (
                dhole::mission::raw::RawMission {
                    firmware,
                    home: None,
                    items: Vec::new(),
                },
                0,
            )
        };
        let mut fence = RawFence::default();
        let mut rally = Vec::new();
        let explicit = args.only.is_some();
        for kind in [ListKind::Fence, ListKind::Rally] {
            if !only.contains(&kind) {
                continue;
            }
            if session.mavlink1() {
                if explicit {
                    return Err(CliError::bad_input(anyhow::anyhow!(
                        "the vehicle speaks MAVLink 1, whose frames carry no mission_type: its {} list cannot be read",
                        kind.name()
                    )));
                }
                eprintln!("note: the vehicle speaks MAVLink 1: its {} list cannot be read", kind.name());
                continue;
            }
            let t = super::shared::lists::mission_type(kind);
            let progress = Progress::new(kind.name());
            let got = session.download_list(t, &mut |e| progress.event(e)).await;
            progress.finish();
            let items = match got {
                Err(e) if super::shared::lists::unsupported(&e) && !explicit => {
                    eprintln!("note: the vehicle keeps no {} list (MAV_MISSION_UNSUPPORTED)", kind.name());
                    continue;
                }
                other => other.map_err(driver_error)?,
            };
            if kind == ListKind::Fence {
                fence = fence_from_items(&items).map_err(|e| {
                    CliError::failed(anyhow::anyhow!(
                        "the vehicle's fence: {e}; not written to {}",
                        args.output.display()
                    ))
                })?;
            } else {
                rally = rally_from_items(&items);
            }
        }
        Ok::<_, CliError>((mission, opaque_id, fence, rally))
    })?;
    // What the vehicle holds passes the same gate as a file: an item that
    // fails it is reported (exit 1) and nothing is written, so a NaN is
    // never saved as a 0.
    if let Err(e) = dhole::mission::validate::validate_mission(&mission) {
        return Err(CliError::failed(anyhow::anyhow!(
            "the vehicle's mission: {e}; not written to {}",
            args.output.display()
        )));
    }
    if is_plan {
        let mut bytes = Vec::new();
        let options = dhole::mission::formats::qgc_plan::QgcPlanOptions::for_mission(&mission);
        dhole::mission::formats::qgc_plan::write_plan_with(
            &mut bytes, &mission, &options, &fence, &rally,
        )
        .map_err(|e| CliError::failed(anyhow::anyhow!("{}: {e}", args.output.display())))?;
        dhole::mission::write_file(&args.output, &bytes).map_err(CliError::bad_input)?;
    } else {
        dhole::mission::write_raw_mission(&args.output, &mission).map_err(CliError::bad_input)?;
    }
    let opaque = if opaque_id != 0 {
        format!(" (opaque_id {opaque_id})")
    } else {
        String::new()
    };
    let geo = if is_plan {
        format!(
            ", {} fence polygon(s), {} fence circle(s), {} rally point(s)",
            fence.polygons.len(),
            fence.circles.len(),
            rally.len()
        )
    } else {
        String::new()
    };
    println!(
        "downloaded {} items{geo} to {}{opaque}",
        mission.items.len(),
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Refuse (exit 2), before the link opens, an output path that cannot be
/// written: its folder missing or not a folder, or the path itself a
/// folder. Writing can still fail later (a full disk), but a download is
/// not made only to be thrown away for a mistyped path.
fn writable_target(output: &std::path::Path) -> Result<(), CliError> {
    let bad = |why: String| {
        CliError::bad_input(anyhow::anyhow!(
            "{}: {why}; nothing was downloaded",
            output.display()
        ))
    };
    let dir = match output.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(bad(format!("{} is not a directory", dir.display()))),
        Err(e) => return Err(bad(format!("cannot use directory {}: {e}", dir.display()))),
    }
    if std::fs::metadata(output).is_ok_and(|m| m.is_dir()) {
        return Err(bad("is a directory".to_string()));
    }
    Ok(())
}
