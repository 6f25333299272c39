//! `dhole terrain-server --plan PLAN.json --connect ADDR`: answer a
//! vehicle's TERRAIN_REQUEST with TERRAIN_DATA from the terrain a plan was
//! made over, as MAVProxy's terrain module does, until the link closes
//! (or, with `--idle-exit`, until the vehicle has stopped asking).
//! Also the terrain step of `dhole upload --serve-terrain`.

use super::link::{describe, driver_error, runtime, LinkArgs};
use super::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::apterrain::ground::PlanHeights;
use dhole::apterrain::Placement;
use dhole::link::driver::Session;
use dhole::link::terrain::{TerrainServer, DEFAULT_RATE_HZ};
use dhole::link::terrain_driver::{serve_terrain, ServeUntil, TerrainEvent};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

/// Serve terrain heights to a vehicle that asks for them.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// plan.json whose terrain (and home) give the heights.
    #[arg(long)]
    pub plan: PathBuf,
    #[command(flatten)]
    pub link: LinkArgs,
    /// Options of the terrain server.
    #[command(flatten)]
    pub terrain: TerrainArgs,
    /// Stop after this many seconds without a request (default: serve
    /// until the link closes).
    #[arg(long)]
    pub idle_exit: Option<f64>,
}

/// Terrain-server options shared with `dhole upload --serve-terrain`.
#[derive(ClapArgs, Debug, Clone)]
pub struct TerrainArgs {
    /// Most TERRAIN_DATA messages per second.
    #[arg(long, default_value_t = DEFAULT_RATE_HZ)]
    pub terrain_rate: f64,
    /// How the vehicle places its terrain grid: "4.1" for ArduPilot 4.1
    /// and later, "pre-4.1" for older firmware (requests placed the other
    /// way are refused and counted). Default: the plan's
    /// `vehicle.terrain_placement`, else 4.1.
    #[arg(long, value_enum)]
    pub terrain_placement: Option<Placement>,
}

/// What a terrain server answers from: the heights AMSL of the ground a
/// plan.json was made over (its DEM when it has one, else its Gaussian
/// terrain), placed as the command line or else the plan says.
pub(super) struct Terrain {
    heights: PlanHeights,
    placement: Placement,
}

/// The terrain of `plan` (a plan.json), placed by `cli` when given, else
/// by the plan's `vehicle.terrain_placement`.
pub(super) fn terrain_of(plan: &Path, cli: Option<Placement>) -> Result<Terrain, CliError> {
    let record = super::check::read_plan_file(plan)?;
    let heights = PlanHeights::of_plan(&record)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", plan.display())))?;
    Ok(Terrain {
        heights,
        placement: placement_for(cli, &record),
    })
}

/// The grid placement in force: `cli`, else the plan's
/// `vehicle.terrain_placement` (4.1 when the plan has no `[vehicle]`).
pub(super) fn placement_for(cli: Option<Placement>, plan: &dhole::plan::PlanFile) -> Placement {
    cli.unwrap_or_else(|| {
        plan.vehicle
            .as_ref()
            .map_or(Placement::Current, |v| v.terrain_placement)
    })
}

fn check_rate(rate: f64) -> Result<(), CliError> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(CliError::bad_input(anyhow!(
            "--terrain-rate {rate}: expected a positive number of messages per second"
        )));
    }
    Ok(())
}

/// Serve terrain on an open session until `until`; print each request
/// and a summary.
pub(super) async fn serve(
    session: &mut Session,
    terrain: Terrain,
    args: &TerrainArgs,
    until: ServeUntil,
) -> Result<(), CliError> {
    check_rate(args.terrain_rate)?;
    let Terrain { heights, placement } = terrain;
    println!(
        "terrain: heights from {}, grid placed as ArduPilot {placement} places it",
        heights.describe(),
    );
    let mut server = TerrainServer::new(heights, args.terrain_rate).with_placement(placement);
    let started = std::time::Instant::now();
    let stats = serve_terrain(session, &mut server, until, &mut |e| match e {
        TerrainEvent::Request {
            lat,
            lon,
            spacing,
            subgrids,
        } => println!(
            "terrain request: block at ({:.7}, {:.7}), {spacing} m spacing, {subgrids} sub-grid(s)",
            f64::from(*lat) * 1e-7,
            f64::from(*lon) * 1e-7
        ),
    })
    .await
    .map_err(driver_error)?;
    println!(
        "terrain served: {} TERRAIN_DATA for {} request(s) in {:.1} s ({} sub-grid(s) outside the terrain data, not sent)",
        stats.sent,
        stats.requests,
        started.elapsed().as_secs_f64(),
        stats.unavailable
    );
    if stats.refused > 0 {
        println!(
            "terrain refused: {} request(s) for blocks that ArduPilot {} does not place there; \
             if the vehicle runs firmware {}, pass --terrain-placement {}",
            stats.refused,
            placement,
            match placement {
                Placement::Current => "older than 4.1",
                Placement::Pre41 => "4.1 or later",
            },
            match placement {
                Placement::Current => Placement::Pre41,
                Placement::Pre41 => Placement::Current,
            }
        );
    }
    Ok(())
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let cfg = args.link.config()?;
    check_rate(args.terrain.terrain_rate)?;
    let idle = match args.idle_exit {
        Some(s) if !(s.is_finite() && s > 0.0) => {
            return Err(CliError::bad_input(anyhow!(
                "--idle-exit {s}: expected a positive number of seconds"
            )))
        }
        Some(s) => Some(Duration::from_secs_f64(s)),
        None => None,
    };
    let terrain = terrain_of(&args.plan, args.terrain.terrain_placement)?;
    let rt = runtime()?;
    rt.block_on(async {
        let mut session = Session::open(&cfg).await.map_err(driver_error)?;
        describe(&session.vehicle());
        serve(&mut session, terrain, &args.terrain, ServeUntil { idle }).await?;
        Ok(ExitCode::SUCCESS)
    })
}
