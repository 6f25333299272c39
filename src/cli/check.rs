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
use dhole::mission::fence::{Fence, RallyPoint, Shape, DEFAULT_MARGIN_M};
use dhole::mission::fence_check::{check_fence, check_rally, FenceViolation};
use dhole::mission::geodesy::{geodesic_legs, track_length};
use dhole::mission::limits::VehicleConfig;
use dhole::mission::model::{Anchor, MapPoint, Mission};
use dhole::mission::plan_file::read_plan_fence;
use dhole::mission::raw::{RawHome, RawMission};
use dhole::mission::validate::{validate_home, validate_home_on_terrain};
use dhole::mission::{read_bounded_text, read_raw_mission, MissionFormat};
use dhole::plan::pipeline::{anchor_for, rules_for, surroundings_of};
use dhole::plan::validate_plan_record;
use dhole::plan::{PlanFile, Site};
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
    /// Autopilot parameter file (Mission Planner / MAVProxy `.param` or
    /// QGC `.params`): the flight time, and `vehicle.endurance_s`, are
    /// judged at these parameters (default: the firmware's defaults).
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
}

/// What a mission is judged against.
struct Context {
    terrain: Ground,
    start: [f64; 3],
    home: Option<RawHome>,
    rules: Rules,
    source: String,
    /// The fence the mission is held to, map metres.
    fence: Option<Fence>,
    /// Rally points, map metres.
    rally: Vec<RallyPoint>,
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
        fence: plan.fence.clone(),
        rally: plan.rally.clone(),
    })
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

/// The fence and rally points a mission file is held to: a .plan's own
/// `geoFence` and `rallyPoints` (what would be uploaded with it), with the
/// margin of the plan or mission file; for other files, the plan's or
/// mission file's.
fn fence_of(
    file: &Path,
    ctx: &Context,
    anchor: &Anchor,
) -> Result<(Option<Fence>, Vec<RallyPoint>), CliError> {
    if MissionFormat::from_path(file) != Some(MissionFormat::Plan) {
        return Ok((ctx.fence.clone(), ctx.rally.clone()));
    }
    let named = |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", file.display()));
    let text = read_bounded_text(file).map_err(CliError::bad_input)?;
    let (raw_fence, raw_rally) = read_plan_fence(&text).map_err(|e| named(&e))?;
    raw_fence.validate().map_err(|e| named(&e))?;
    let margin = ctx.fence.as_ref().map_or(DEFAULT_MARGIN_M, |f| f.margin_m);
    let alt_max = ctx.fence.as_ref().and_then(|f| f.alt_max_m);
    let mut fence = (!raw_fence.is_empty()).then(|| raw_fence.to_fence(anchor, margin, alt_max));
    // A file carries no zone names: take the plan's for the zones it has.
    if let (Some(f), Some(named)) = (fence.as_mut(), ctx.fence.as_ref()) {
        for z in f.inclusion.iter_mut().chain(f.exclusion.iter_mut()) {
            if let Some(n) = named
                .zones()
                .map(|(n, _)| n)
                .find(|n| same_shape(&n.shape, &z.shape))
            {
                z.name = n.name.clone();
            }
        }
    }
    let rally = raw_rally
        .iter()
        .enumerate()
        .map(|(i, r)| r.to_point(anchor, format!("rally {}", i + 1)))
        .collect();
    Ok((fence, rally))
}

/// The fence line of a report: zones, margin, rally points and the
/// altitude ceiling (a parameter, FENCE_ALT_MAX on ArduPilot, that no
/// mission file carries).
pub(super) fn fence_line(f: &Fence, rally: usize) -> String {
    let ceiling = f.alt_max_m.map_or(String::new(), |a| {
        format!("; altitude ceiling {a} m above home (set FENCE_ALT_MAX = {a} on ArduPilot)")
    });
    format!(
        "fence            {} inclusion and {} no-fly zone(s), margin {} m; {rally} rally point(s){ceiling}",
        f.inclusion.len(),
        f.exclusion.len(),
        f.margin_m,
    )
}

/// Whether two zone shapes are the same to 5 cm (a file's degrees give
/// back the plan's metres to well under that).
fn same_shape(a: &Shape, b: &Shape) -> bool {
    let near = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 0.05;
    match (a, b) {
        (Shape::Polygon(p), Shape::Polygon(q)) => {
            p.len() == q.len() && p.iter().zip(q).all(|(p, q)| near(*p, *q))
        }
        (
            Shape::Circle {
                center: c,
                radius: r,
            },
            Shape::Circle {
                center: d,
                radius: s,
            },
        ) => near(*c, *d) && (r - s).abs() < 0.05,
        _ => false,
    }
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

/// The mission's flight time at `params`, and the endurance rule on it.
fn judge_flight_time(
    mission: &Mission,
    vehicle: &VehicleConfig,
    params: &dhole::mission::vehicle_params::FlightParams,
    report: &mut CheckReport,
) -> dhole::mission::flight_time::FlightTime {
    let time = dhole::mission::flight_time::estimate(mission, params);
    report
        .violations
        .extend(dhole::mission::flight_time::endurance_violation(
            &time,
            vehicle,
            mission.items.len(),
        ));
    time
}

/// Print the report: a line per violation, the notes, and one verdict
/// line counting these and the `fenced` fence or rally violations
/// printed before it.
pub(super) fn print_report(
    out: &mut dyn Write,
    report: &CheckReport,
    fenced: usize,
) -> std::io::Result<()> {
    for v in &report.violations {
        writeln!(out, "{v}")?;
    }
    for n in &report.notes {
        writeln!(out, "note: {n}")?;
    }
    writeln!(out, "{}", report.summary_with(fenced))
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
    let lists = super::lists::read_lists(&args.file)?;
    super::export::firmware_limits(
        &lists.fence,
        &lists.rally,
        raw.firmware,
        &args.file.display().to_string(),
    )?;
    let ctx = context(&args)?;
    let params = super::vehicle_params::load(args.params.as_deref(), raw.firmware)?;
    let Judgment {
        report,
        fenced,
        fence,
        rally,
        flight_time,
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
    if let Some(flight_time) = &flight_time {
        let _ = super::vehicle_params::print_flight_time(
            &mut out,
            flight_time,
            &params,
            args.params.as_deref(),
        );
    }
    if let Some(f) = &fence {
        let _ = writeln!(out, "{}", fence_line(f, rally.len()));
    }
    for v in &fenced {
        let _ = writeln!(out, "{v}");
    }
    let _ = print_report(&mut out, &report, fenced.len());
    Ok(if report.passed() && fenced.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// What `dhole upload` holds a file to before it opens a link: the rules
/// of `dhole check` against `plan_json` (its terrain, obstacles, fence,
/// h_safe and vehicle limits, with a .plan's own fence), each broken one
/// as a line, flagged `true` when it concerns a rally point only. The
/// same judgment as [`run`], kept beside it so the two stay one.
pub(super) fn judge_against_plan(
    file: &Path,
    raw: &RawMission,
    plan_json: &Path,
) -> Result<Vec<(bool, String)>, CliError> {
    let plan = read_plan_file(plan_json)?;
    let ctx = from_plan(&plan, plan_json.display().to_string())?;
    let Judgment { report, fenced, .. } = judge(file, raw, &ctx, None)?;
    let mut out: Vec<(bool, String)> = report
        .violations
        .iter()
        .map(|v| (false, v.to_string()))
        .collect();
    out.extend(fenced.iter().map(|v| (v.rally, v.to_string())));
    Ok(out)
}

/// Everything `dhole check` judges of one mission file.
struct Judgment {
    /// The mission's own rules: legs, shapes, firmware, flight time.
    report: CheckReport,
    /// Fence and rally violations.
    fenced: Vec<FenceViolation>,
    fence: Option<Fence>,
    rally: Vec<RallyPoint>,
    /// The estimate, when `judge` was given the vehicle's parameters.
    flight_time: Option<dhole::mission::flight_time::FlightTime>,
}

/// Judge `raw`, read from `file`, against `ctx`: home on the terrain, the
/// legs, shapes and firmware rules, the flight time and endurance when
/// `params` are given, and the fence and rally points. The one judgment
/// behind `dhole check` and upload's pre-flight gate.
fn judge(
    file: &Path,
    raw: &RawMission,
    ctx: &Context,
    params: Option<&dhole::mission::vehicle_params::FlightParams>,
) -> Result<Judgment, CliError> {
    let (mission, anchor) = mission_in(file, raw, ctx)?;
    let ground = |x: f64, y: f64| ctx.terrain.height(x, y);
    let mut report = check(&mission, &surroundings_of(&ctx.terrain), &ctx.rules);
    report.violations.extend(check_shapes(
        &mission,
        ctx.terrain.shapes(),
        ctx.rules.h_safe,
    ));
    report.violations.extend(check_firmware(raw));
    let flight_time =
        params.map(|p| judge_flight_time(&mission, &ctx.rules.vehicle, p, &mut report));
    if let Some(p) = params {
        let v = dhole::mission::vehicle_check::judge(raw, &mission, &ctx.rules.vehicle, p, true);
        report.violations.extend(v.violations);
        report.notes.extend(v.notes);
    }
    report.violations.sort_by_key(|v| v.item);
    let (fence, rally) = fence_of(file, ctx, &anchor)?;
    let mut fenced = fence
        .as_ref()
        .map(|f| check_fence(&mission, f))
        .unwrap_or_default();
    fenced.extend(check_rally(
        &rally,
        fence.as_ref(),
        &ground,
        ctx.rules.h_safe,
    ));
    Ok(Judgment {
        report,
        fenced,
        fence,
        rally,
        flight_time,
    })
}

/// What `dhole upload` holds a file to once it has read the vehicle's
/// parameters: the rules of [`dhole::mission::vehicle_check`] and the
/// endurance at those parameters, against `plan_json`'s terrain and
/// `[vehicle]`. Broken rules as lines, the notes, and the flight time.
pub(super) fn judge_params_against_plan(
    file: &Path,
    raw: &RawMission,
    plan_json: &Path,
    params: &dhole::mission::vehicle_params::FlightParams,
) -> Result<ParamsJudgment, CliError> {
    let plan = read_plan_file(plan_json)?;
    let ctx = from_plan(&plan, plan_json.display().to_string())?;
    let (mission, _) = mission_in(file, raw, &ctx)?;
    let mut report = CheckReport {
        violations: Vec::new(),
        min_clearance_m: f64::INFINITY,
        min_clearance_item: 0,
        legs: 0,
        samples: 0,
        notes: Vec::new(),
    };
    let time = judge_flight_time(&mission, &ctx.rules.vehicle, params, &mut report);
    let v = dhole::mission::vehicle_check::judge(raw, &mission, &ctx.rules.vehicle, params, true);
    report.violations.extend(v.violations);
    report.violations.sort_by_key(|v| v.item);
    Ok(ParamsJudgment {
        failures: report.violations.iter().map(|v| v.to_string()).collect(),
        notes: v.notes,
        flight_time: Some(time),
    })
}

/// The judgment on a mission at the vehicle's parameters.
pub(super) struct ParamsJudgment {
    /// Broken rules, one line each.
    pub failures: Vec<String>,
    /// Where the vehicle flies differently from what the file assumes.
    pub notes: Vec<String>,
    /// The estimate, when the terrain under the mission is known.
    pub flight_time: Option<dhole::mission::flight_time::FlightTime>,
}

/// `raw`, read from `file`, placed on `ctx`'s terrain: home checked (its
/// own and the file's on this terrain), the mission in map metres and
/// the anchor that places it.
fn mission_in(file: &Path, raw: &RawMission, ctx: &Context) -> Result<(Mission, Anchor), CliError> {
    let home = ctx.home.or(raw.home).ok_or_else(|| {
        CliError::bad_input(anyhow!(
            "{}: no home position (the file has none and {} gives none)",
            file.display(),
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
                file.display(),
                ctx.source
            ))
        })?;
    }
    let ground = |x: f64, y: f64| ctx.terrain.height(x, y);
    let mission = Mission::from_raw(raw, anchor, &ground)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", file.display())))?;
    Ok((mission, anchor))
}
