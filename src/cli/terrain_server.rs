//! `dhole terrain-server --plan PLAN.json --connect ADDR`: answer a
//! vehicle's TERRAIN_REQUEST with TERRAIN_DATA from the terrain a plan was
//! made over, as MAVProxy's terrain module does, until the link closes
//! (or, with `--idle-exit`, until the vehicle has stopped asking).

use super::shared::link::{describe, driver_error, runtime, LinkArgs};
use super::shared::terrain::{check_rate, serve, terrain_of, TerrainArgs};
use super::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::link::gcs::driver::Session;
use dhole::link::gcs::terrain_driver::ServeUntil;
use std::path::PathBuf;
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
