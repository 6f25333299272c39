//! Subcommand wiring: one file per subcommand, each with an `Args` struct
//! (clap) and a `run(args) -> Result<ExitCode, CliError>`; the pieces they
//! share are in [`shared`].

use clap::{Parser, Subcommand};
use std::process::ExitCode;

// One file per subcommand; no subcommand file uses another. What they
// share (argument types, plan.json loading, the judgment of a file, report
// lines, the link) lives in `shared`.
mod shared;
// Planning, mission check and export.
mod check;
mod export;
mod plan;
// MAVLink link commands.
mod clear;
mod download;
mod mock_autopilot;
mod terrain_server;
mod upload;
// Experiments.
mod benchfn;
mod compare;
mod dem;
mod render;
mod track;

/// Offline 3D path planning for quadrotor UAVs over hilly terrain, and the
/// mission export and MAVLink upload that make the plan flyable.
#[derive(Parser)]
#[command(name = "dhole", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Plan a path for a mission file and write plan.json.
    Plan(plan::Args),
    /// Check a mission (plan.json, .plan, .waypoints) against terrain and vehicle limits.
    Check(check::Args),
    /// Export a plan's mission as .plan, .waypoints, GeoJSON or KML.
    Export(export::Args),
    /// Upload a mission file to a vehicle over MAVLink (optionally verify).
    Upload(upload::Args),
    /// Download the vehicle's mission to a .plan or .waypoints file.
    Download(download::Args),
    /// Clear the vehicle's mission.
    Clear(clear::Args),
    /// Run a mock ArduPilot / PX4 autopilot for testing uploads.
    MockAutopilot(mock_autopilot::Args),
    /// Answer a vehicle's TERRAIN_REQUEST with the heights of a plan's terrain.
    TerrainServer(terrain_server::Args),
    /// Compare optimizers on a mission over many seeds; write result tables.
    Compare(compare::Args),
    /// Run the benchmark-function study (paper Table 2); write its tables.
    Benchfn(benchfn::Args),
    /// Draw a plan.json, a mission file's terrain or a compare folder as PNG or SVG.
    Render(render::Args),
    /// Read a DEM file (GeoTIFF or SRTM .hgt): extent, heights, lookups.
    Dem(dem::Args),
    /// Judge a flown track (.tlog) against its plan.json; draw it over the plan.
    Track(track::Args),
}

/// A failure with the exit code it maps to (see `main.rs`).
#[derive(Debug)]
pub struct CliError {
    /// Process exit code.
    pub code: u8,
    /// What went wrong, printed as `error: ...` with its causes.
    pub error: anyhow::Error,
}

impl CliError {
    /// Exit 1: the work ran and the answer is no (violations, rejection).
    pub fn failed(error: impl Into<anyhow::Error>) -> Self {
        CliError {
            code: 1,
            error: error.into(),
        }
    }
    /// Exit 2: bad input.
    pub fn bad_input(error: impl Into<anyhow::Error>) -> Self {
        CliError {
            code: 2,
            error: error.into(),
        }
    }
    /// Exit 3: no vehicle or link timeout.
    pub fn link(error: impl Into<anyhow::Error>) -> Self {
        CliError {
            code: 3,
            error: error.into(),
        }
    }
}

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            // clap's own usage errors are bad input; --help/--version are not.
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let outcome: Result<ExitCode, CliError> = match cli.command {
        Command::Plan(a) => plan::run(a),
        Command::Check(a) => check::run(a),
        Command::Export(a) => export::run(a),
        Command::Upload(a) => upload::run(a),
        Command::Download(a) => download::run(a),
        Command::Clear(a) => clear::run(a),
        Command::MockAutopilot(a) => mock_autopilot::run(a),
        Command::TerrainServer(a) => terrain_server::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Benchfn(a) => benchfn::run(a),
        Command::Render(a) => render::run(a),
        Command::Dem(a) => dem::run(a),
        Command::Track(a) => track::run(a),
    };
    match outcome {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", message(&e.error));
            ExitCode::from(e.code)
        }
    }
}

/// The error and its causes on one line, skipping a cause whose text the
/// message already includes (library errors often embed their source).
fn message(error: &anyhow::Error) -> String {
    let mut text = error.to_string();
    for cause in error.chain().skip(1) {
        let cause = cause.to_string();
        if !text.contains(&cause) {
            text.push_str(": ");
            text.push_str(&cause);
        }
    }
    text
}
