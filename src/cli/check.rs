//! `dhole check FILE [--mission MISSION.toml]`: judge a mission file
//! (plan.json, .plan or .waypoints) against the terrain and the vehicle's
//! limits. Exit 0 when every rule holds, 1 with a line per violation, 2 when
//! the input cannot be read.
//!
//! The terrain, home, h_safe and vehicle limits come from `--mission`, or
//! from the plan.json itself, or (for a .plan / .waypoints) from the
//! plan.json that `dhole plan` wrote beside it.

use super::shared::judge::{firmware_limits, from_plan, judge, Context, Judgment};
use super::shared::lists::read_lists;
use super::shared::plan_json::read_plan_file;
use super::shared::report::{fence_line, print_report, print_track};
use super::shared::vehicle_params;
use super::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::config;
use dhole::mission::check::Rules;
use dhole::mission::limits::VehicleConfig;
use dhole::mission::raw::RawHome;
use dhole::mission::{read_raw_mission, MissionFormat};
use dhole::plan::Site;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Check a mission file against the terrain and the vehicle limits.
#[derive(ClapArgs)]
pub struct Args {
    /// plan.json, .plan or .waypoints file.
    pub file: PathBuf,
    /// Mission file (TOML) with the terrain, home, h_safe and [vehicle]
    /// limits (default: the plan.json itself, or the one beside FILE).
    #[arg(long)]
    pub mission: Option<PathBuf>,
    /// Autopilot parameter file (Mission Planner / MAVProxy `.param` or
    /// QGC `.params`): the flight time, and `vehicle.endurance_s`, are
    /// judged at these parameters (default: the firmware's defaults).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
}

fn context(args: &Args) -> Result<Context, CliError> {
    if let Some(path) = &args.mission {
        let cfg = config::load(path).map_err(CliError::bad_input)?;
        let world =
            Site::new(&cfg).map_err(|e| CliError::bad_input(anyhow!("{}: {e}", path.display())))?;
        let vehicle: VehicleConfig = cfg.vehicle.clone();
        let named =
            |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", path.display()));
        let fence = cfg.fence().map_err(|e| named(&e))?;
        let rally = dhole::mission::fence::rally_points(&cfg.rally, None).map_err(|e| named(&e))?;
        return Ok(Context {
            fence,
            rally,
            max_agl: cfg.max_agl(),
            terrain: world.ground,
            start: cfg.start,
            home: cfg.home.map(|h| RawHome {
                lat: h.lat,
                lon: h.lon,
                alt_amsl: h.alt_amsl,
            }),
            rules: Rules {
                h_safe: cfg.planner.h_safe,
                d_min: vehicle.spacing(cfg.planner.d_min),
                vehicle,
            },
            source: path.display().to_string(),
        });
    }
    if MissionFormat::from_path(&args.file) == Some(MissionFormat::PlanJson) {
        let plan = read_plan_file(&args.file)?;
        return from_plan(&plan, args.file.display().to_string());
    }
    let beside = args
        .file
        .parent()
        .unwrap_or(Path::new("."))
        .join("plan.json");
    if beside.is_file() {
        let plan = read_plan_file(&beside)?;
        return from_plan(&plan, beside.display().to_string());
    }
    Err(CliError::bad_input(anyhow!(
        "{}: no terrain to check against: pass --mission MISSION.toml (or keep the plan.json that `dhole plan` wrote beside it)",
        args.file.display()
    )))
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let raw = read_raw_mission(&args.file).map_err(CliError::bad_input)?;
    if MissionFormat::from_path(&args.file) == Some(MissionFormat::PlanJson) {
        // A plan.json is judged only when it is a valid plan as a whole,
        // whatever the terrain is taken from.
        read_plan_file(&args.file)?;
    }
    // What an upload of the file's lists to its firmware would refuse,
    // check refuses too (exit 2).
    let lists = read_lists(&args.file)?;
    firmware_limits(
        &lists.fence,
        &lists.rally,
        raw.firmware,
        &args.file.display().to_string(),
    )?;
    let ctx = context(&args)?;
    let params = vehicle_params::load(args.params.as_deref(), raw.firmware)?;
    let Judgment {
        verdict,
        fence,
        rally,
    } = judge(&args.file, &raw, &ctx, Some(&params))?;
    let v = &ctx.rules.vehicle;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "checking {} ({} items) against {}: h_safe {} m, d_min {} m, cruise {} m/s, climb {} m/s, descent {} m/s",
        args.file.display(),
        raw.items.len(),
        ctx.source,
        ctx.rules.h_safe,
        ctx.rules.d_min,
        v.cruise_speed,
        v.max_climb_rate,
        v.max_descent_rate
    );
    let _ = print_track(&mut out, &raw, v.cruise_speed);
    if let Some(flight_time) = &verdict.flight_time {
        let _ = vehicle_params::print_flight_time(
            &mut out,
            flight_time,
            &params,
            args.params.as_deref(),
        );
    }
    if let Some(f) = &fence {
        let _ = writeln!(out, "{}", fence_line(f, rally.len()));
    }
    for v in &verdict.fenced {
        let _ = writeln!(out, "{v}");
    }
    let _ = print_report(&mut out, &verdict.report, verdict.fenced.len());
    Ok(if verdict.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
