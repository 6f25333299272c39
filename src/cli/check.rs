//! `dhole check FILE [--mission MISSION.toml]`: judge a mission file
//! (plan.json, .plan or .waypoints) against the terrain and the vehicle's
//! limits. Exit 0 when every rule holds, 1 with a line per violation, 2 when
//! the input cannot be read.
//!
//! The terrain, home, h_safe and vehicle limits come from `--mission`, or
//! from the plan.json itself, or (for a .plan / .waypoints) from the
//! plan.json that `dhole plan` wrote beside it.

use super::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::config;
use dhole::frames::Geodetic;
use dhole::mission::check::{check, check_firmware, CheckReport, Rules};
use dhole::mission::check_shapes::check_shapes;
use dhole::mission::geodesy::{geodesic_legs, track_length};
use dhole::mission::limits::VehicleConfig;
use dhole::mission::model::MapPoint;
use dhole::mission::model::Mission;
use dhole::mission::pipeline::{anchor_for, rules_for, world_of};
use dhole::mission::raw::{RawHome, RawMission};
use dhole::mission::validate::{validate_home, validate_home_on_terrain, validate_plan_record};
use dhole::mission::{read_bounded_text, read_raw_mission, MissionFormat};
use dhole::plan::{PlanFile, World};
use dhole::terrain::{Ground, Surface};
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
}

/// What a mission is judged against.
struct Context {
    terrain: Ground,
    start: [f64; 3],
    home: Option<RawHome>,
    rules: Rules,
    source: String,
}

/// Read a plan.json as the planner's record.
/// Read a plan.json as the planner's record; a file that is not a valid
/// plan (see [`validate_plan_record`]) is bad input.
pub(super) fn read_plan_file(path: &Path) -> Result<PlanFile, CliError> {
    let text = read_bounded_text(path).map_err(CliError::bad_input)?;
    let plan: PlanFile = serde_json::from_str(&text).map_err(|e| {
        CliError::bad_input(anyhow!(
            "{}: line {}, column {}: {e}",
            path.display(),
            e.line(),
            e.column()
        ))
    })?;
    validate_plan_record(&plan)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", path.display())))?;
    Ok(plan)
}

fn from_plan(plan: &PlanFile, source: String) -> Result<Context, CliError> {
    let vehicle = plan.vehicle.clone().unwrap_or_default();
    let terrain = plan
        .ground()
        .map_err(|e| CliError::bad_input(anyhow!("{source}: {e}")))?;
    Ok(Context {
        terrain,
        start: plan.start,
        home: plan.home,
        rules: rules_for(plan, &vehicle),
        source,
    })
}

fn context(args: &Args) -> Result<Context, CliError> {
    if let Some(path) = &args.mission {
        let cfg = config::load(path).map_err(CliError::bad_input)?;
        let world = World::new(&cfg)
            .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", path.display())))?;
        let vehicle: VehicleConfig = cfg.vehicle.clone();
        return Ok(Context {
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

/// The track line: horizontal length on the ellipsoid and the time it
/// takes at cruise speed.
pub(super) fn print_track(
    out: &mut dyn Write,
    raw: &RawMission,
    cruise_speed: f64,
) -> std::io::Result<()> {
    let legs = geodesic_legs(raw);
    let length = track_length(raw);
    writeln!(
        out,
        "track            {:.1} m over {} legs from home (geodesic), {:.1} min at {} m/s",
        length,
        legs.len(),
        length / cruise_speed / 60.0,
        cruise_speed
    )
}

/// Print the report: a line per violation, the notes, the summary.
pub(super) fn print_report(out: &mut dyn Write, report: &CheckReport) -> std::io::Result<()> {
    for v in &report.violations {
        writeln!(out, "{v}")?;
    }
    for n in &report.notes {
        writeln!(out, "note: {n}")?;
    }
    writeln!(out, "{}", report.summary())
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let raw = read_raw_mission(&args.file).map_err(CliError::bad_input)?;
    if MissionFormat::from_path(&args.file) == Some(MissionFormat::PlanJson) {
        // A plan.json is judged only when it is a valid plan as a whole,
        // whatever the terrain is taken from.
        read_plan_file(&args.file)?;
    }
    let ctx = context(&args)?;
    let home = ctx.home.or(raw.home).ok_or_else(|| {
        CliError::bad_input(anyhow!(
            "{}: no home position (the file has none and {} gives none)",
            args.file.display(),
            ctx.source
        ))
    })?;
    validate_home(&home).map_err(|e| CliError::bad_input(anyhow!("{}: {e}", ctx.source)))?;
    let anchor = anchor_for(ctx.start, &ctx.terrain, home)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", ctx.source)))?;
    // The file's own home is what its relative altitudes count from; it
    // must stand on this terrain, or every clearance is off by the gap.
    if let Some(h) = raw.home {
        let at = anchor.to_map(Geodetic {
            lat_deg: h.lat,
            lon_deg: h.lon,
            height_m: h.alt_amsl,
        });
        let ground = anchor.to_geodetic(MapPoint {
            z: ctx.terrain.height(at.x, at.y),
            ..at
        });
        validate_home_on_terrain(&h, ground.height_m).map_err(|e| {
            CliError::bad_input(anyhow!(
                "{}: {e} (terrain from {})",
                args.file.display(),
                ctx.source
            ))
        })?;
    }
    let ground = |x: f64, y: f64| ctx.terrain.height(x, y);
    let mission = Mission::from_raw(&raw, anchor, &ground)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", args.file.display())))?;
    let mut report = check(&mission, &world_of(&ctx.terrain), &ctx.rules);
    report.violations.extend(check_shapes(
        &mission,
        ctx.terrain.shapes(),
        ctx.rules.h_safe,
    ));
    report.violations.extend(check_firmware(&raw));
    report.violations.sort_by_key(|v| v.item);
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
    let _ = print_report(&mut out, &report);
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
