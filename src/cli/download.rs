//! `dhole download --connect ADDR -o FILE`: read the vehicle's mission and
//! write it as .plan or .waypoints (by extension).

use super::upload::{describe, driver_error, runtime, LinkArgs, Progress};
use super::CliError;
use clap::Args as ClapArgs;
use dhole::link::driver::Session;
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
    let rt = runtime()?;
    let (mission, opaque_id) = rt.block_on(async {
        let mut session = Session::open(&cfg).await.map_err(driver_error)?;
        describe(&session.vehicle());
        let progress = Progress::new("download");
        let result = session.download(&mut |e| progress.event(e)).await;
        progress.finish();
        result.map_err(driver_error)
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
    dhole::mission::write_raw_mission(&args.output, &mission).map_err(CliError::bad_input)?;
    let opaque = if opaque_id != 0 {
        format!(" (opaque_id {opaque_id})")
    } else {
        String::new()
    };
    println!(
        "downloaded {} items to {}{opaque}",
        mission.items.len(),
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}
