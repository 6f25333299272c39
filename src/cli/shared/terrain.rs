//! Serving a vehicle's TERRAIN_REQUEST on an open link: the options and
//! the loop shared by `dhole terrain-server` and `dhole upload
//! --serve-terrain`.

use super::link::driver_error;
use crate::cli::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::apterrain::ground::PlanHeights;
use dhole::apterrain::Placement;
use dhole::link::driver::Session;
use dhole::link::terrain::{TerrainServer, DEFAULT_RATE_HZ};
use dhole::link::terrain_driver::{serve_terrain, ServeUntil, TerrainEvent};

/// Terrain-server options shared with `dhole upload --serve-terrain`.
#[derive(ClapArgs, Debug, Clone)]
pub struct TerrainArgs {
    /// Most TERRAIN_DATA messages per second.
    #[arg(long, default_value_t = DEFAULT_RATE_HZ)]
    pub terrain_rate: f64,
    /// How the vehicle places its terrain grid: "4.1" for ArduPilot 4.1
    /// and later, "pre-4.1" for older firmware (requests placed the other
    /// way are refused and counted).
    #[arg(long, value_enum, default_value_t = Placement::Current)]
    pub terrain_placement: Placement,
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
    heights: PlanHeights,
    args: &TerrainArgs,
    until: ServeUntil,
) -> Result<(), CliError> {
    check_rate(args.terrain_rate)?;
    println!(
        "terrain: heights from {}, grid placed as ArduPilot {} places it",
        heights.describe(),
        args.terrain_placement
    );
    let mut server =
        TerrainServer::new(heights, args.terrain_rate).with_placement(args.terrain_placement);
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
            args.terrain_placement,
            match args.terrain_placement {
                Placement::Current => "older than 4.1",
                Placement::Pre41 => "4.1 or later",
            },
            match args.terrain_placement {
                Placement::Current => Placement::Pre41,
                Placement::Pre41 => Placement::Current,
            }
        );
    }
    Ok(())
}
