//! `dhole plan`: optimise a path for a mission file and write plan.json.

use super::shared::judge::firmware_limits;
use super::shared::mission_files::plan_options;
use super::shared::progress::progress_bar;
use super::shared::report::{fence_line, print_report, print_track};
use super::shared::vehicle_params;
use super::CliError;
use anyhow::anyhow;
use clap::Args as ClapArgs;
use dhole::config::{self, Algorithm, MissionConfig, Profile};
use dhole::mission::fence::raw::{RawFence, RawRally};
use dhole::mission::raw::RawHome;
use dhole::mission::validate::validate_mission;
use dhole::output::write_output_set;
use dhole::plan::pipeline::{anchor_for, geo_of, PlannedMission};
use dhole::plan::{self, PlanRecord, Site};
use dhole::render::{self, View};
use dhole::terrain::Surface;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Plan a path for MISSION and write DIR/plan.json.
#[derive(ClapArgs)]
pub struct Args {
    /// Mission file (TOML), e.g. missions/paper.toml.
    pub mission: PathBuf,
    /// Planner profile: `flight` (default) plans for flying, judged on the
    /// whole curve; `paper` is the paper's method exactly (default: the
    /// mission's planner.profile, else flight).
    #[arg(long, value_enum)]
    pub profile: Option<Profile>,
    /// Optimizer (default: the mission's planner.algorithm, else the
    /// profile's: flight -> the measured best, paper -> idoa).
    #[arg(long, value_enum)]
    pub algo: Option<Algorithm>,
    /// Optimizer seed (default: the mission's planner.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Evaluation budget of the optimizer (default: the mission's
    /// planner.budget, else the profile's: flight 20 000, paper N x T).
    #[arg(long)]
    pub budget: Option<u64>,
    /// Terrain seed (default: the mission's terrain.seed).
    #[arg(long)]
    pub terrain_seed: Option<u64>,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
    /// No progress bar and no summary table.
    #[arg(long, short)]
    pub quiet: bool,
    /// Autopilot parameter file (Mission Planner / MAVProxy `.param` or
    /// QGC `.params`): the flight time is estimated at these parameters
    /// (default: the firmware's defaults), and the mission is judged at
    /// them as `dhole upload` judges it at the vehicle's (fence, terrain,
    /// climb and speed limits). A rule upload would refuse the mission by
    /// fails the plan: exit 1, no mission written.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Do not render overview.png.
    #[arg(long)]
    pub no_render: bool,
    /// Accepted so that scripts written for earlier versions keep
    /// working: planning always runs on one thread.
    #[arg(long, hide = true)]
    pub single_thread: bool,
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let mut cfg = config::load(&args.mission).map_err(CliError::bad_input)?;
    for w in cfg.geo.iter().flat_map(|g| &g.warnings) {
        eprintln!("warning: {w}");
    }
    if let Some(s) = args.terrain_seed {
        cfg.terrain.seed = s;
    }
    if let Some(b) = args.budget {
        if !(1..=config::MAX_BUDGET).contains(&b) {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "--budget must be in 1..={}, got {b}",
                config::MAX_BUDGET
            )));
        }
        cfg.planner.budget = b;
    }
    let profile = args
        .profile
        .or(cfg.planner.profile)
        .unwrap_or(Profile::Flight);
    let algo = args.algo.unwrap_or(cfg.planner.algorithm_for(profile));
    let seed = args.seed.unwrap_or(cfg.planner.seed);
    let params = vehicle_params::load(args.params.as_deref(), cfg.vehicle.firmware)?;
    let world = Site::new(&cfg)
        .map_err(|e| CliError::bad_input(anyhow::anyhow!("{}: {e}", args.mission.display())))?;
    check_rally(&cfg, &world.ground, &args.mission)?;
    check_firmware_limits(&cfg, &world.ground, &args.mission)?;

    if profile == Profile::Flight {
        // No corridor, no plan: exit 1 naming what closes the way. An
        // earlier run's outputs in the same folder go too, so no stale
        // mission is left to be uploaded in this one's place.
        if let Err(e) = world.guide(&cfg) {
            remove_stale_outputs(&args.out)?;
            eprintln!(
                "error: {}: {e}; no mission was written",
                args.mission.display()
            );
            return Ok(ExitCode::from(1));
        }
    }
    if profile == Profile::Flight {
        // A band the climb and descent limits cannot keep: exit 1 naming
        // the place, with no outputs left behind, as for no corridor.
        if let Some(b) = world.band_break(&cfg) {
            remove_stale_outputs(&args.out)?;
            eprintln!(
                "error: {}: the AGL band cannot be kept at {}: the vehicle's climb \
                 and descent limits force {:.1} m above the ground there, above planner.max_agl = {} m; \
                 raise planner.max_agl or the vehicle's climb and descent rates, or move the route; \
                 no mission was written",
                args.mission.display(),
                place_of(&world, b.at[0], b.at[1]),
                b.agl,
                b.max_agl,
            );
            return Ok(ExitCode::from(1));
        }
    }
    let bar = progress_bar(
        args.quiet,
        cfg.planner.budget_for(profile),
        "{spinner} evaluations {pos}/{len} {wide_bar} {msg}",
    );
    let mut observe = |_t: usize, evals: u64, best: f64| {
        bar.set_position(evals);
        bar.set_message(format!("best {best:.3}"));
    };
    let started = Instant::now();
    let planned = plan::plan_run(&world, &cfg, profile, algo, seed, &mut observe);
    let runtime = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let mut record = plan::record(&world, &cfg, algo.name(), seed, &planned, runtime);
    if profile == Profile::Flight && !record.metrics.margin_ok {
        // Nothing is written: a mission that cannot keep the margin is not
        // one to fly. The paper profile keeps its soft verdicts (it
        // reproduces a study, and says so in plan.json).
        remove_stale_outputs(&args.out)?;
        let m = &record.metrics;
        // The curve every metre: its own samples are too far apart to
        // find a dip of centimetres.
        let mut poly = vec![record.start];
        poly.extend_from_slice(&record.control_points);
        poly.push(record.goal);
        let dense = dhole::flight::curve::sample(&poly, 1.0);
        let lowest = dense.iter().min_by(|a, b| {
            let above = |p: &[f64; 3]| p[2] - world.ground.height(p[0], p[1]);
            above(a).total_cmp(&above(b))
        });
        let place = lowest
            .map(|p| {
                format!(
                    "; it comes closest to the ground at {}",
                    place_of(&world, p[0], p[1])
                )
            })
            .unwrap_or_default();
        eprintln!(
            "error: {}: no path keeps h_safe = {} m along the whole curve within the altitude bounds \
             [{:.1}, {:.1}] m (best found: least clearance {:.2} m, collision free: {}{place}); \
             raise map.z_max or lower planner.h_safe, or see the curve with --profile paper; \
             no mission was written",
            args.mission.display(),
            cfg.planner.h_safe,
            cfg.map.z_min,
            cfg.map.z_max,
            m.min_clearance_m,
            m.collision_free,
        );
        return Ok(ExitCode::from(1));
    }
    // Waypoints from the spline, margin repair, the check, mission.plan
    // and mission.waypoints; recorded in plan.json.
    let curve_only = record.clone();
    let mission = mission_for_plan(
        &cfg,
        &mut record,
        &args.out,
        &params,
        args.params.as_deref(),
    )?;
    if let Some(m) = mission.as_ref().filter(|m| !m.passed()) {
        return refuse_mission(&args, m, curve_only);
    }
    // Above the firmware's usual room, and the vehicle's own not given:
    // planned, with a warning (a given room that is too small is one of
    // the check's violations, refused above).
    if let Some(w) = mission
        .as_ref()
        .and_then(|m| dhole::mission::capacity::capacity_warning(&m.planned.raw, &cfg.vehicle))
    {
        eprintln!("warning: {w}");
    }
    let path = args.out.join("plan.json");
    let json =
        serde_json::to_vec_pretty(&record).map_err(|e| CliError::failed(anyhow::Error::new(e)))?;
    // Written together, plan.json last: it never describes mission files
    // that are not there.
    let mut files: Vec<(&std::path::Path, &[u8])> = Vec::new();
    if let Some(m) = &mission {
        files.extend(m.files.iter().map(|(p, b)| (p.as_path(), b.as_slice())));
    }
    files.push((&path, &json));
    // The old overview.png belongs to the old set: it goes with it.
    write_output_set(&files, &[args.out.join("overview.png")]).map_err(CliError::bad_input)?;
    let picture = if args.no_render {
        None
    } else {
        Some(render_overview(&record, &path, &args.out)?)
    };
    if !args.quiet {
        print_summary(&record, &path);
        if let Some(p) = picture {
            println!("wrote            {}", p.display());
        }
    }
    if let Some(m) = &mission {
        if !args.quiet {
            let _ = m.print(&mut std::io::stdout().lock());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// DIR/overview.png from the plan just written (`dhole plan` draws its
/// result unless `--no-render`).
/// Remove an earlier run's outputs from `out`, so a refused plan leaves no
/// stale mission to be uploaded in its place.
fn remove_stale_outputs(out: &std::path::Path) -> Result<(), CliError> {
    let stale: Vec<PathBuf> = [
        "plan.json",
        "mission.plan",
        "mission.waypoints",
        "overview.png",
    ]
    .iter()
    .map(|f| out.join(f))
    .collect();
    write_output_set(&[], &stale).map_err(CliError::bad_input)
}

/// Map point (x, y) as a refusal names it: over a DEM its latitude and
/// longitude first, then the map metres.
fn place_of(world: &Site, x: f64, y: f64) -> String {
    let map = format!("map ({x:.1}, {y:.1}) m");
    match &world.ground {
        dhole::terrain::Ground::Dem(w) => {
            let g = w.ground.geodetic_exact([x, y, world.ground.height(x, y)]);
            format!("lat {:.6}, lon {:.6}, {map}", g.lat_deg, g.lon_deg)
        }
        _ => map,
    }
}

fn render_overview(
    record: &PlanRecord,
    plan_json: &std::path::Path,
    dir: &std::path::Path,
) -> Result<PathBuf, CliError> {
    let out = dir.join("overview.png");
    let scene = render::Scene::of_plan(plan_json, record.clone());
    render::render_to_file(&scene, View::Overview, &out, View::Overview.default_size())
        .map_err(CliError::failed)?;
    Ok(out)
}

fn print_summary(r: &PlanRecord, path: &std::path::Path) {
    // A closed pipe (`dhole plan ... | head`) is not an error worth a panic.
    let _ = write_summary(&mut std::io::stdout().lock(), r, path);
}

fn write_summary(
    out: &mut impl Write,
    r: &PlanRecord,
    path: &std::path::Path,
) -> std::io::Result<()> {
    let m = &r.metrics;
    let f = &r.fitness;
    writeln!(
        out,
        "algorithm        {} (profile {}, seed {}, terrain seed {})",
        r.algorithm,
        r.profile.unwrap_or(Profile::Paper).name(),
        r.seed,
        r.terrain_seed
    )?;
    if let Some(o) = &r.objective {
        writeln!(
            out,
            "objective        {:.4}  (length {:.3} m, shortfall {:.4}, bending {:.4}, {} samples)",
            o.total, o.length, o.safety, o.smoothness, o.samples
        )?;
    }
    writeln!(
        out,
        "{}{:.4}  (length {:.3}, safety {:.3}, smoothness {:.3}, loop {:.1})",
        if r.objective.is_some() {
            "paper's fitness  "
        } else {
            "fitness          "
        },
        f.total,
        f.length,
        f.safety,
        f.smoothness,
        f.loop_penalty
    )?;
    writeln!(
        out,
        "path length      {:.2} m (straight line {:.2} m)",
        m.path_length_m, m.straight_line_m
    )?;
    writeln!(out, "mean curvature   {:.5} 1/m", m.mean_curvature)?;
    writeln!(
        out,
        "min clearance    {:.2} m (h_safe {:.1} m)",
        m.min_clearance_m, r.settings.h_safe
    )?;
    writeln!(out, "collision free   {} (whole curve)", m.collision_free)?;
    writeln!(out, "margin ok        {} (whole curve)", m.margin_ok)?;
    if let Some(l) = r.curve_lift_m.filter(|l| *l > 0.0) {
        writeln!(out, "curve lifted     {l:.2} m to full clearance")?;
    }
    writeln!(
        out,
        "evaluations      {} in {:.3} s ({:.0} evals/s)",
        r.evaluations, r.runtime_s, r.evals_per_s
    )?;
    writeln!(out, "wrote            {}", path.display())?;
    Ok(())
}

/// A planned mission that fails its check leaves no mission behind: exit
/// 1, every broken rule on standard error, and no mission.plan or
/// mission.waypoints in DIR (those of an earlier run are removed with the
/// rest of the old set, so a script cannot pick them up). What is written
/// is the curve, so that the user can see why: plan.json without a
/// mission (no home, waypoints or mission check, so no command takes it
/// for one to fly) and, unless `--no-render`, overview.png.
fn refuse_mission(
    args: &Args,
    mission: &PlanMission,
    mut curve: PlanRecord,
) -> Result<ExitCode, CliError> {
    curve.home = None;
    curve.firmware = None;
    curve.waypoints = None;
    curve.mission_check = None;
    let path = args.out.join("plan.json");
    let json =
        serde_json::to_vec_pretty(&curve).map_err(|e| CliError::failed(anyhow::Error::new(e)))?;
    let stale: Vec<PathBuf> = mission
        .files
        .iter()
        .map(|(p, _)| p.clone())
        .chain([args.out.join("overview.png")])
        .collect();
    write_output_set(&[(&path, &json)], &stale).map_err(CliError::bad_input)?;
    let picture = if args.no_render {
        None
    } else {
        Some(render_overview(&curve, &path, &args.out)?)
    };
    if !args.quiet {
        let _ = mission.print(&mut std::io::stdout().lock());
    }
    let failures = mission.failures();
    eprintln!(
        "error: {}: the planned mission fails its check ({} broken rule(s)); no mission was written:",
        args.mission.display(),
        failures.len()
    );
    for f in &failures {
        eprintln!("  {f}");
    }
    let curve_files = match &picture {
        Some(p) => format!("{} and {}", path.display(), p.display()),
        None => path.display().to_string(),
    };
    eprintln!("the curve (no mission) is in {curve_files}");
    Ok(ExitCode::from(1))
}

/// Refuse (exit 2), before planning, a mission file whose fence or rally
/// points its firmware (`vehicle.firmware`) would refuse at upload.
fn check_firmware_limits(
    cfg: &MissionConfig,
    terrain: &dyn Surface,
    file: &Path,
) -> Result<(), CliError> {
    let Some(h) = cfg.home else {
        // No home, no mission: nothing is written for a vehicle.
        return Ok(());
    };
    let named = |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", file.display()));
    let home = RawHome {
        lat: h.lat,
        lon: h.lon,
        alt_amsl: h.alt_amsl,
    };
    let anchor = anchor_for(cfg.start, terrain, home).map_err(|e| named(&e))?;
    let fence = cfg
        .fence()
        .map_err(|e| named(&e))?
        .map(|f| RawFence::from_fence(&f, &anchor))
        .unwrap_or_default();
    let rally: Vec<RawRally> = dhole::mission::fence::rally_points(&cfg.rally, None)
        .map_err(|e| named(&e))?
        .iter()
        .map(|r| RawRally::from_point(r, &anchor))
        .collect();
    firmware_limits(
        &fence,
        &rally,
        cfg.vehicle.firmware,
        &file.display().to_string(),
    )
}

/// Refuse a mission file whose rally points sit less than h_safe above
/// the ground (the exact ground, DEM or Gaussian: it exists only once the
/// world is made).
fn check_rally(cfg: &MissionConfig, terrain: &dyn Surface, file: &Path) -> Result<(), CliError> {
    let rally = dhole::mission::fence::rally_points(&cfg.rally, None)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", file.display())))?;
    let ground = |x: f64, y: f64| terrain.height(x, y);
    dhole::mission::fence::check_rally_clearance(&rally, &ground, cfg.planner.h_safe)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", file.display())))
}

/// What the mission step of `dhole plan` produced.
struct PlanMission {
    planned: PlannedMission,
    /// The fence it was held to.
    fence: Option<dhole::mission::fence::Fence>,
    /// Rally points.
    rally: usize,
    /// mission.plan and mission.waypoints, for the caller to write.
    files: Vec<(PathBuf, Vec<u8>)>,
    cruise_speed: f64,
    params: dhole::mission::vehicle_params::FlightParams,
    /// The parameter file `params` came from, for messages.
    params_file: Option<PathBuf>,
}

/// The mission step of `dhole plan`: when the mission file has a home,
/// make the mission from the optimised spline, record it in `record`
/// (plan.json) with its verdict (fence and rally points included), and
/// give mission.plan and mission.waypoints for `out`. `params` were read
/// from `params_file`, or are the firmware's defaults.
fn mission_for_plan(
    cfg: &MissionConfig,
    record: &mut PlanRecord,
    out: &Path,
    params: &dhole::mission::vehicle_params::FlightParams,
    params_file: Option<&Path>,
) -> Result<Option<PlanMission>, CliError> {
    let Some(h) = cfg.home else { return Ok(None) };
    let home = RawHome {
        lat: h.lat,
        lon: h.lon,
        alt_amsl: h.alt_amsl,
    };
    let v = &cfg.vehicle;
    let planned =
        dhole::plan::pipeline::plan_mission_with(record, home, v, v.firmware, v.alt_ref, params)
            .map_err(CliError::bad_input)?;
    // The planner's own items pass the same gate as a file's.
    validate_mission(&planned.raw).map_err(|e| {
        CliError::bad_input(anyhow!("the planned mission for {}: {e}", out.display()))
    })?;
    planned.record_in(record, v);
    let plan_path = out.join("mission.plan");
    let mut plan_bytes = Vec::new();
    let (fence, rally) = geo_of(record, &planned.mission.anchor);
    dhole::mission::formats::qgc_plan::write_plan_with(
        &mut plan_bytes,
        &planned.raw,
        &plan_options(v.cruise_speed),
        &fence,
        &rally,
    )
    .map_err(|e| CliError::failed(anyhow!("{}: {e}", plan_path.display())))?;
    let wpl_path = out.join("mission.waypoints");
    let mut wpl_bytes = Vec::new();
    dhole::mission::formats::wpl::write_wpl(&mut wpl_bytes, &planned.raw)
        .map_err(|e| CliError::failed(anyhow!("{}: {e}", wpl_path.display())))?;
    Ok(Some(PlanMission {
        fence: record.fence.clone(),
        rally: record.rally.len(),
        planned,
        files: vec![(plan_path, plan_bytes), (wpl_path, wpl_bytes)],
        cruise_speed: v.cruise_speed,
        params: params.clone(),
        params_file: params_file.map(Path::to_path_buf),
    }))
}

impl PlanMission {
    /// Whether the mission as written passes the check.
    fn passed(&self) -> bool {
        self.planned.verdict.passed()
    }

    /// Every rule the mission as written breaks, one line each: the
    /// check's violations, then the fence and rally ones.
    fn failures(&self) -> Vec<String> {
        self.planned.verdict.failures()
    }

    /// The mission lines of `dhole plan`'s summary.
    fn print(&self, out: &mut dyn Write) -> std::io::Result<()> {
        let p = &self.planned;
        let waypoints = p.sampled.points.len();
        writeln!(
            out,
            "mission          {} items, {} waypoints from start to goal, chord error <= {:.2} m, lift {:.2} m max ({:.2} m total)",
            p.raw.items.len(),
            waypoints,
            p.sampled.max_chord_error,
            p.repair.max_lift(),
            p.repair.total_lift()
        )?;
        if p.sampled.cut > 0 {
            writeln!(
                out,
                "turn-backs       {} waypoint(s) cut where the path turned by more than the turn limit",
                p.sampled.cut
            )?;
        }
        if let Some(slowest) = p.slowed.iter().map(|s| s.1).reduce(f64::min) {
            writeln!(
                out,
                "steep legs       {} flown below cruise speed (DO_CHANGE_SPEED, slowest {:.1} m/s)",
                p.slowed.len(),
                slowest
            )?;
        }
        for u in &p.repair.unresolved {
            writeln!(out, "repair failed    {u}")?;
        }
        print_track(out, &p.raw, self.cruise_speed)?;
        if let Some(t) = &p.verdict.flight_time {
            vehicle_params::print_flight_time(out, t, &self.params, self.params_file.as_deref())?;
        }
        if let Some(f) = &self.fence {
            writeln!(out, "{}", fence_line(f, self.rally))?;
        }
        for v in &p.verdict.fenced {
            writeln!(out, "{v}")?;
        }
        print_report(out, &p.verdict.report, p.verdict.fenced.len())?;
        let names: Vec<String> = self
            .files
            .iter()
            .map(|(f, _)| f.display().to_string())
            .collect();
        writeln!(out, "wrote            {}", names.join(", "))
    }
}
