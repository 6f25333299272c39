//! `dhole track FILE.tlog --plan plan.json [-o track.png]`: judge what a
//! vehicle flew, from its own GLOBAL_POSITION_INT reports in a MAVLink
//! telemetry log, against the plan's exact ground (the DEM for a DEM
//! mission), obstacles, fence and legs, and draw the flown track over the
//! planned one. Exit 0 when every judged line passes, 1 when one fails, 2
//! when the log or the plan cannot be read (nothing is drawn then).

use super::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::link::gcs::tlog::read_tlog;
use dhole::mission::read_bounded_text;
use dhole::plan::pipeline::anchor_for;
use dhole::plan::{validate_plan_record, PlanRecord};
use dhole::render::{self, RenderError, Scene, View};
use dhole::track::{judge, Criteria, PlannedFlight};
use std::path::PathBuf;
use std::process::ExitCode;

/// Judge a flown track (.tlog) against its plan.json.
#[derive(ClapArgs)]
pub struct Args {
    /// MAVLink telemetry log (.tlog) of the flight.
    pub file: PathBuf,
    /// The plan.json the mission was made from.
    #[arg(long)]
    pub plan: PathBuf,
    /// Draw the flown track over the planned one: FILE.png or FILE.svg
    /// gets the top view, with the profile beside it as FILE-profile.png.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Radius of the take-off and landing columns, and how far from the
    /// goal touchdown may be, metres.
    #[arg(long, default_value_t = 3.0)]
    pub land_radius: f64,
    /// Largest distance allowed from the planned legs, metres.
    #[arg(long, default_value_t = 5.0)]
    pub max_deviation: f64,
    /// Largest difference of the flown time from the plan's estimate, percent.
    #[arg(long, default_value_t = 10.0)]
    pub time_tolerance: f64,
    /// Slack on the clearance and ground rules, metres.
    #[arg(long, default_value_t = 0.0)]
    pub tolerance: f64,
    /// The log comes from a simulator whose ground is flat at home
    /// altitude (ArduPilot SITL): what the track does after it reaches
    /// the plan's ground at the goal is not judged.
    #[arg(long)]
    pub flat_ground_sim: bool,
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let bad = |e: anyhow::Error| CliError::bad_input(e);
    let bad_of = |e: RenderError| CliError::bad_input(e);
    for (name, v, max) in [
        ("--land-radius", args.land_radius, 1000.0),
        ("--max-deviation", args.max_deviation, 10_000.0),
        ("--time-tolerance", args.time_tolerance, 1000.0),
        ("--tolerance", args.tolerance, 100.0),
    ] {
        if !(v.is_finite() && (0.0..=max).contains(&v)) {
            return Err(bad(anyhow!("{name} must be in [0, {max}], got {v}")));
        }
    }
    if let Some(out) = &args.output {
        render::Format::of(out).map_err(bad_of)?;
    }
    let plan_path = args.plan.display().to_string();
    let text = read_bounded_text(&args.plan).map_err(CliError::bad_input)?;
    let plan: PlanRecord = serde_json::from_str(&text).map_err(|e| {
        bad(anyhow!(
            "{plan_path}: line {}, column {}: {e}",
            e.line(),
            e.column()
        ))
    })?;
    validate_plan_record(&plan).map_err(|e| bad(anyhow!("{plan_path}: {e}")))?;
    // The estimate is read by key so that a plan.json without it, or from
    // a dhole that names it differently, is still judged.
    let raw: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(anyhow!("{plan_path}: {e}")))?;
    let estimate_s = raw
        .pointer("/mission_check/flight_time_s")
        .and_then(serde_json::Value::as_f64)
        .filter(|t| t.is_finite() && *t > 0.0);
    let home = plan.home.ok_or_else(|| {
        bad(anyhow!(
            "{plan_path}: key `home`: missing; a track is placed on the map by the plan's home"
        ))
    })?;
    let waypoints = plan.waypoints.clone().ok_or_else(|| {
        bad(anyhow!(
            "{plan_path}: key `waypoints`: missing; this plan.json holds no mission"
        ))
    })?;
    let ground = plan
        .ground()
        .map_err(|e| bad(anyhow!("{plan_path}: {e}")))?;
    let anchor = anchor_for(plan.start, &ground, home)
        .map_err(|e| bad(anyhow!("{plan_path}: key `home`: {e}")))?;

    let file = std::fs::File::open(&args.file)
        .map_err(|e| bad(anyhow!("{}: cannot read: {e}", args.file.display())))?;
    let log = read_tlog(std::io::BufReader::new(file))
        .map_err(|e| bad(anyhow!("{}: {e}", args.file.display())))?;
    let samples = log.samples();
    let criteria = Criteria {
        h_safe: plan.settings.h_safe,
        tolerance_m: args.tolerance,
        land_radius_m: args.land_radius,
        max_deviation_m: args.max_deviation,
        time_tolerance: args.time_tolerance / 100.0,
        flat_ground_sim: args.flat_ground_sim,
    };
    // Terrain-frame legs are judged as the vehicle flies them.
    let flown = flown_legs_of(&plan, &waypoints, &ground, home)
        .map_err(|e| bad(anyhow!("{plan_path}: {e}")))?;
    let planned = PlannedFlight {
        ground: &ground,
        anchor: &anchor,
        waypoints: &waypoints,
        fence: plan.fence.as_ref(),
        estimate_s,
        flown: &flown,
    };
    let verdict = judge(&samples, &planned, &criteria, log.ends_disarmed())
        .map_err(|e| bad(anyhow!("{}: {e}", args.file.display())))?;

    println!(
        "track {}: {} records ({} skipped), {} position reports of system {}",
        args.file.display(),
        log.records,
        log.skipped,
        samples.len(),
        log.vehicle.map_or("?".to_string(), |v| v.0.to_string())
    );
    if let (Some(a), Some(b)) = (log.positions.first(), log.positions.last()) {
        let vehicle_s = f64::from(b.time_boot_ms.saturating_sub(a.time_boot_ms)) * 1e-3;
        let log_s = b.log_time_us.saturating_sub(a.log_time_us) as f64 * 1e-6;
        if log_s > 0.0 {
            // A simulator's speed-up shows here; a real flight gives 1.
            println!(
                "clock {vehicle_s:.1} s of vehicle time over {log_s:.1} s of log time ({:.2}x)",
                vehicle_s / log_s
            );
        }
    }
    println!(
        "plan  {plan_path}: h_safe {} m over {}",
        criteria.h_safe,
        if plan.terrain.dem.is_some() {
            "the DEM"
        } else {
            "the Gaussian terrain"
        }
    );
    for line in verdict.lines() {
        let mark = match line.passed {
            Some(true) => "ok  ",
            Some(false) => "FAIL",
            None => "--  ",
        };
        println!("{mark} {:<12} {}", line.name, line.text);
    }

    if let Some(out) = &args.output {
        let mut scene = Scene::of_plan(&args.plan, plan.clone());
        scene.flown = drawn_points(&samples, &anchor);
        let profile = sibling(out, "-profile");
        let format = render::Format::of(out).map_err(bad_of)?;
        let mut drawn = Vec::new();
        for view in [View::Top, View::Profile] {
            drawn.push(
                render::render(&scene, view, format, view.default_size()).map_err(|e| match e {
                    RenderError::Draw { .. } => CliError::failed(e),
                    other => bad_of(other),
                })?,
            );
        }
        dhole::output::write_all_atomic(&[
            (out.as_path(), &drawn[0]),
            (profile.as_path(), &drawn[1]),
        ])
        .map_err(|e| CliError::failed(anyhow!("{}: {e}", out.display())))?;
    }
    let passed = verdict.passed();
    println!(
        "{}",
        if passed {
            "track passed"
        } else {
            "track FAILED"
        }
    );
    Ok(if passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// At most this many track points are drawn (a long flight reports
/// thousands of positions; the picture cannot show more).
const MAX_DRAWN: usize = 4000;

fn drawn_points(
    samples: &[dhole::track::Sample],
    anchor: &dhole::mission::model::Anchor,
) -> Vec<[f64; 3]> {
    let every = samples.len().div_ceil(MAX_DRAWN).max(1);
    samples
        .iter()
        .step_by(every)
        .map(|s| {
            anchor
                .to_map(dhole::frames::Geodetic {
                    lat_deg: s.lat_deg,
                    lon_deg: s.lon_deg,
                    height_m: s.alt_amsl_m,
                })
                .to_array()
        })
        .collect()
}

/// `dir/name-profile.png` beside `dir/name.png`.
fn sibling(path: &std::path::Path, suffix: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let ext = path
        .extension()
        .map_or_else(String::new, |e| e.to_string_lossy().into_owned());
    path.with_file_name(format!("{stem}{suffix}.{ext}"))
}

/// The plan's terrain-frame legs as the vehicle flies them (none for a
/// mission in another frame), over the vehicle's grid at the plan's
/// `vehicle.terrain_spacing` and `vehicle.terrain_placement` (ArduPilot's
/// defaults for a plan without `vehicle`).
fn flown_legs_of(
    plan: &PlanRecord,
    waypoints: &[dhole::mission::formats::plan_json::WaypointRecord],
    ground: &dhole::terrain::Ground,
    home: dhole::mission::raw::RawHome,
) -> Result<Vec<Vec<dhole::mission::model::MapPoint>>, String> {
    let items = waypoints
        .iter()
        .map(|w| w.to_raw())
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| format!("key `waypoints`: {e}"))?;
    let raw = dhole::mission::raw::RawMission {
        firmware: plan
            .firmware
            .unwrap_or(dhole::mission::raw::Firmware::ArduPilot),
        home: Some(home),
        items,
    };
    let mission =
        dhole::plan::pipeline::recorded_mission(plan, &raw, home).map_err(|e| e.to_string())?;
    let vehicle = plan.vehicle.clone().unwrap_or_default();
    dhole::apterrain::flown::flown_polylines(
        &mission,
        &raw,
        ground,
        vehicle.terrain_spacing,
        vehicle.terrain_placement,
    )
    .map_err(|e| format!("the terrain-frame legs cannot be placed as flown: {e}"))
}
