//! Serving a vehicle's TERRAIN_REQUEST on an open link: the options and
//! the loop shared by `dhole terrain-server` and `dhole upload
//! --serve-terrain`.

use super::link::driver_error;
use super::plan_json::read_plan_file;
use crate::cli::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::apterrain::ground::PlanHeights;
use dhole::apterrain::Placement;
use dhole::link::gcs::driver::Session;
use dhole::link::gcs::terrain::{TerrainServer, DEFAULT_RATE_HZ};
use dhole::link::gcs::terrain_driver::{serve_terrain, ServeUntil, TerrainEvent};
use dhole::plan::PlanRecord;
use std::path::Path;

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
pub(crate) struct Terrain {
    heights: PlanHeights,
    placement: Placement,
}

/// The terrain of `plan` (a plan.json), placed by `cli` when given, else
/// by the plan's `vehicle.terrain_placement`.
pub(crate) fn terrain_of(plan: &Path, cli: Option<Placement>) -> Result<Terrain, CliError> {
    let record = read_plan_file(plan)?;
    let heights = record
        .heights()
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", plan.display())))?;
    Ok(Terrain {
        heights,
        placement: placement_for(cli, &record),
    })
}

/// The grid placement in force: `cli`, else the plan's
/// `vehicle.terrain_placement` (4.1 when the plan has no `[vehicle]`).
pub(crate) fn placement_for(cli: Option<Placement>, plan: &PlanRecord) -> Placement {
    cli.unwrap_or_else(|| {
        plan.vehicle
            .as_ref()
            .map_or(Placement::Current, |v| v.terrain_placement)
    })
}

pub(crate) fn check_rate(rate: f64) -> Result<(), CliError> {
    if !(rate.is_finite() && rate > 0.0) {
        return Err(CliError::bad_input(anyhow!(
            "--terrain-rate {rate}: expected a positive number of messages per second"
        )));
    }
    Ok(())
}

/// Serve terrain on an open session until `until`; print each request
/// and a summary.
pub(crate) async fn serve(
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
