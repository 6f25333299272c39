//! Planning a mission end to end in memory: terrain, problem, optimizer run,
//! metrics, and the `plan.json` record that lets anyone recompute the result.

use crate::config::{Algorithm, MissionConfig, Profile, TerrainModel};
use crate::fitness::{FitnessParams, FitnessTerms, PathProblem};
use crate::flight::{self, curve, lift::Lift, FlightParams, FlightProblem, FlightTerms};
use crate::optim::{self, doa, idoa, Observer, Optimizer, RunResult};
use crate::path::BSpline;
use crate::terrain::{self, Cylinder, Grid, Ground, Peak, Surface, Terrain, TerrainError};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Safety verdicts and path measures of a plan, judged on the continuous
/// curve (see [`crate::flight::curve::judge`]): terrain every
/// [`VERDICT_SPACING_M`] of arc against the analytic surface, cylinders on
/// every chord between those samples exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Arc length of the curve, metres.
    pub path_length_m: f64,
    /// Straight-line distance start -> goal, metres.
    pub straight_line_m: f64,
    /// Mean of kappa = |P' x P''| / |P'|^3 over 100 u-uniform parameters, 1/metres.
    pub mean_curvature: f64,
    /// Least height of the curve strictly between start and goal above the
    /// analytic terrain, or above the top of a cylinder it passes over or
    /// through, metres.
    pub min_clearance_m: f64,
    /// The curve never goes below the terrain or through a cylinder below its top.
    pub collision_free: bool,
    /// The curve keeps h_safe above the terrain and above the top of every
    /// cylinder it passes over, ramped from the endpoint's own clearance
    /// at one metre per metre of arc where start or goal sits lower.
    pub margin_ok: bool,
    /// The paper's verdicts, judged only at the fitness's samples (100
    /// u-uniform points): what the paper's reading certifies, kept for
    /// comparison. Absent in files written before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_samples: Option<SampledVerdicts>,
}

/// Verdicts at the fitness's u-uniform samples only (the paper's reading).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SampledVerdicts {
    /// Least height above the terrain over the interior samples, metres.
    pub min_clearance_m: f64,
    /// No interior sample below the terrain or inside a cylinder below its top.
    pub collision_free: bool,
    /// Every interior sample >= h_safe above the terrain and above every
    /// cylinder it is inside.
    pub margin_ok: bool,
}

/// Arc spacing of the continuous verdicts, metres: ten times finer than
/// the mission check's terrain step, so that a finer spacing changes the
/// least clearance by well under a centimetre on any terrain the paper's
/// generator makes.
pub const VERDICT_SPACING_M: f64 = 0.05;

/// Terrain as stored in plan.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TerrainRecord {
    /// Map extent [x, y], metres.
    pub size: [f64; 2],
    /// The surface the fitness read: "grid" or "analytic".
    pub model: TerrainModel,
    /// Grid spacing used by the grid model, metres.
    pub grid_step: f64,
    /// Every Gaussian term of Eq. 1.
    pub peaks: Vec<Peak>,
    /// The DEM the ground came from, when it came from one (then `peaks`
    /// is empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dem: Option<crate::terrain::dem_record::DemRecord>,
}

/// Everything needed to recompute the fitness from the file alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitnessSettings {
    /// w1, w2, w3.
    pub weights: [f64; 3],
    /// h_safe, metres.
    pub h_safe: f64,
    /// d_min, metres.
    pub d_min: f64,
    /// R_max.
    pub r_max: f64,
    /// Eq. 9 proximity band, metres.
    pub obstacle_band: f64,
    /// Samples m.
    pub samples: usize,
    /// Altitude search bounds [z_min, z_max], metres.
    pub z_bounds: [f64; 2],
    /// Flight profile: arc spacing of the objective's samples, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing_m: Option<f64>,
    /// Flight profile: clearance asked for above h_safe, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub buffer_m: Option<f64>,
}

/// The contents of plan.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanFile {
    /// Format version of this file.
    pub format: u32,
    /// Mission name.
    pub mission: String,
    /// Planner profile ("flight" or "paper"); absent in files written
    /// before profiles existed, which are all "paper".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub profile: Option<Profile>,
    /// Optimizer name.
    pub algorithm: String,
    /// Optimizer seed.
    pub seed: u64,
    /// Terrain seed.
    pub terrain_seed: u64,
    /// Fitness evaluations used.
    pub evaluations: u64,
    /// Iterations completed.
    pub iterations: usize,
    /// Wall-clock optimizer time, seconds.
    pub runtime_s: f64,
    /// Fitness evaluations per second of optimizer time.
    pub evals_per_s: f64,
    /// The paper's fitness (Eq. 2) of the result, under either profile.
    pub fitness: FitnessTerms,
    /// Flight profile: the terms of its own objective for the result
    /// (before the final lift).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<FlightTerms>,
    /// Flight profile: evaluations of the local polish after the optimizer
    /// (not in `evaluations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polish_evaluations: Option<u64>,
    /// Flight profile: largest raise of a control point by the final lift
    /// to full clearance, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve_lift_m: Option<f64>,
    /// Fitness settings.
    pub settings: FitnessSettings,
    /// Path measures and safety verdicts.
    pub metrics: Metrics,
    /// Best fitness after initialisation and after each iteration.
    pub convergence: Vec<f64>,
    /// Start [x, y, z], metres.
    pub start: [f64; 3],
    /// Goal [x, y, z], metres.
    pub goal: [f64; 3],
    /// The n_c free control points after d_min repair, metres.
    pub control_points: Vec<[f64; 3]>,
    /// The samples the fitness was computed on, metres: the paper's m
    /// u-uniform samples, or the flight objective's arc samples.
    pub path: Vec<[f64; 3]>,
    /// The terrain.
    pub terrain: TerrainRecord,
    /// Where the vehicle stands (the ground point below `start`), when the
    /// mission file gives one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub home: Option<crate::mission::raw::RawHome>,
    /// Firmware the `waypoints` were lowered for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub firmware: Option<crate::mission::raw::Firmware>,
    /// Vehicle limits the mission was built and checked with.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vehicle: Option<crate::mission::limits::VehicleConfig>,
    /// The mission items, each traced back to its map point and lift.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<crate::mission::plan_json::WaypointRecord>>,
    /// Result of `dhole check` on the mission as written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mission_check: Option<crate::mission::plan_json::CheckSummary>,
    /// The geofence the path was planned inside, map metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fence: Option<crate::mission::fence::Fence>,
    /// Rally points, map metres.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rally: Vec<crate::mission::fence::RallyPoint>,
}

impl PlanFile {
    /// The analytic terrain the plan was made over (no peaks when the
    /// ground is a DEM: see [`PlanFile::ground`]).
    pub fn terrain(&self) -> Terrain {
        Terrain::from_peaks(self.terrain.size, self.terrain.peaks.clone())
    }

    /// The exact ground the plan was made over: its Eq. 1 terrain, or its
    /// DEM read again from the file it names, with the obstacles.
    pub fn ground(&self) -> Result<Ground, crate::terrain::dem::DemError> {
        match &self.terrain.dem {
            None => Ok(Ground::Peaks(self.terrain())),
            Some(d) => d
                .ground(self.terrain.size)
                .map(|w| Ground::Dem(Box::new(w))),
        }
    }

    /// The spline through [start, control points, goal].
    pub fn spline(&self) -> BSpline {
        let mut c = vec![Vector3::from(self.start)];
        c.extend(self.control_points.iter().map(|p| Vector3::from(*p)));
        c.push(Vector3::from(self.goal));
        BSpline::new(&c)
    }
}

/// A planning failure.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// The terrain generator gave up.
    #[error(transparent)]
    Terrain(#[from] TerrainError),
    /// Start or goal is below (or at) the terrain.
    #[error(
        "key `{key}`: altitude {z:.2} m is not above the terrain ({ground:.2} m) at ({x}, {y})"
    )]
    BelowTerrain {
        /// `start` or `goal`.
        key: &'static str,
        /// Point x, metres.
        x: f64,
        /// Point y, metres.
        y: f64,
        /// Point altitude, metres.
        z: f64,
        /// Terrain height there, metres.
        ground: f64,
    },
}

/// A mission's site: its terrain, the grids the objectives read and the
/// obstacles, built once per terrain and shared by every run over it.
pub struct Site {
    /// Analytic terrain (no peaks when the ground is a DEM).
    pub terrain: Terrain,
    /// The grid of the ground, for the grid model.
    pub grid: Grid,
    /// The grid raised to its highest height within the vehicle's chord
    /// tolerance horizontally ([`Grid::dilated`]): what the flight
    /// objective keeps its clearance above, so the mission's straight legs,
    /// which stay within that tolerance of the curve, keep it too.
    pub dilated: Grid,
    /// The exact ground and its obstacles, whatever the source.
    pub ground: Ground,
    /// The obstacle cylinders the fitness penalises.
    pub cylinders: Vec<Cylinder>,
}

/// Which surface a problem reads from.
pub enum AnySurface<'a> {
    /// Bilinear grid.
    Grid(&'a Grid),
    /// Eq. 1 exactly.
    Analytic(&'a Terrain),
}

impl Surface for AnySurface<'_> {
    #[inline(always)]
    fn height(&self, x: f64, y: f64) -> f64 {
        match self {
            AnySurface::Grid(g) => g.height(x, y),
            AnySurface::Analytic(t) => t.height(x, y),
        }
    }

    #[inline(always)]
    fn heights(&self, xs: &[f64], ys: &[f64], out: &mut [f64]) {
        match self {
            AnySurface::Grid(g) => g.heights(xs, ys, out),
            AnySurface::Analytic(t) => t.heights(xs, ys, out),
        }
    }
}

impl Site {
    /// Generate the terrain and check start and goal against it.
    pub fn new(cfg: &MissionConfig) -> Result<Site, PlanError> {
        let (terrain, grid, ground, cylinders) = match &cfg.geo {
            Some(geo) => (
                Terrain::from_peaks([cfg.map.size_x, cfg.map.size_y], Vec::new()),
                Some(geo.grid.clone()),
                Ground::Dem(Box::new(geo.world.clone())),
                // A no-fly zone reaches above every altitude a path may take.
                geo.world
                    .fitness_cylinders(cfg.map.z_max + cfg.planner.h_safe + 100.0),
            ),
            None => {
                let (terrain, grid) = terrain::generate_with_grid(cfg)?;
                let cylinders = terrain.obstacles().to_vec();
                (terrain.clone(), grid, Ground::Peaks(terrain), cylinders)
            }
        };
        for (key, p) in [("start", cfg.start), ("goal", cfg.goal)] {
            let ground = ground.height(p[0], p[1]);
            if p[2] <= ground {
                return Err(PlanError::BelowTerrain {
                    key,
                    x: p[0],
                    y: p[1],
                    z: p[2],
                    ground,
                });
            }
        }
        let grid = grid.unwrap_or_else(|| terrain.grid(cfg.map.grid_step));
        let dilated = grid.dilated(cfg.vehicle.chord_tolerance);
        Ok(Site {
            terrain,
            grid,
            dilated,
            ground,
            cylinders,
        })
    }

    /// The path problem over this world with the mission's surface model.
    pub fn problem(&self, cfg: &MissionConfig) -> PathProblem<AnySurface<'_>> {
        let surface = match cfg.terrain.model {
            TerrainModel::Grid => AnySurface::Grid(&self.grid),
            TerrainModel::Analytic => AnySurface::Analytic(&self.terrain),
        };
        PathProblem::from_config(cfg, surface, &self.cylinders)
    }
}

/// The optimizer for an algorithm with the mission's settings.
pub fn optimizer(algo: Algorithm, cfg: &MissionConfig) -> Box<dyn Optimizer> {
    let p = &cfg.planner;
    match algo {
        Algorithm::Idoa => Box::new(idoa::Idoa::new(idoa::IdoaOptions {
            population: p.population,
            alpha0: p.alpha0,
            lambda: p.lambda,
            ..Default::default()
        })),
        Algorithm::Doa => Box::new(doa::Doa::new(p.population, doa::DoaOptions::default())),
        // Baselines: Table 1 parameters; ACO_R draws N samples per iteration
        // so that it spends the same N * T budget in about T iterations.
        Algorithm::Ga => Box::new(optim::ga::Ga::new(optim::ga::GaOptions {
            population: p.population,
            ..Default::default()
        })),
        Algorithm::Aco => Box::new(optim::aco::Aco::new(optim::aco::AcoOptions {
            samples: p.population,
            ..Default::default()
        })),
        Algorithm::Pso => Box::new(optim::pso::Pso::new(optim::pso::PsoOptions {
            population: p.population,
            ..Default::default()
        })),
    }
}

/// Run one optimizer on a world under the paper profile; `seed` seeds the
/// optimizer.
pub fn optimize(
    world: &Site,
    cfg: &MissionConfig,
    opt: &mut dyn Optimizer,
    seed: u64,
    observer: &mut dyn Observer,
) -> RunResult {
    let problem = world.problem(cfg);
    let mut rng = optim::rng(seed);
    optim::run(opt, &problem, cfg.planner.budget(), &mut rng, observer)
}

/// What one planning run produced, under either profile.
#[derive(Debug, Clone)]
pub struct Planned {
    /// The profile it ran under.
    pub profile: Profile,
    /// The optimizer's run (points in the profile's decision variables).
    pub run: RunResult,
    /// Evaluations of the local polish (flight profile; 0 for paper).
    pub polish_evals: u64,
    /// The flight objective's terms of the polished point.
    pub objective: Option<FlightTerms>,
    /// The n_c free control points, metres (local map frame), after the
    /// lift to full clearance under the flight profile.
    pub control_points: Vec<[f64; 3]>,
    /// What the final lift did (flight profile).
    pub lift: Option<Lift>,
}

impl Site {
    /// The flight-profile problem over this world with the mission's
    /// surface model.
    pub fn flight_problem(&self, cfg: &MissionConfig) -> FlightProblem<&Grid> {
        let surface = &self.dilated;
        let enc = flight::Encoding::new(
            cfg.start,
            cfg.goal,
            cfg.planner.control_points,
            [cfg.map.size_x, cfg.map.size_y],
            [cfg.map.z_min, cfg.map.z_max],
        );
        FlightProblem::new(surface, &self.cylinders, enc, flight_params(cfg))
            .with_fence(crate::mission::fence_penalty::for_config(cfg))
    }
}

/// The flight objective's settings for a mission: spacing from the map
/// (see [`flight::spacing_for`]); the buffer above h_safe covers the
/// mission's straight legs between waypoints (at most the vehicle's chord
/// tolerance from the curve) and the terrain grid's interpolation.
pub fn flight_params(cfg: &MissionConfig) -> FlightParams {
    FlightParams {
        h_safe: cfg.planner.h_safe,
        buffer: cfg.vehicle.chord_tolerance + 0.1,
        spacing: flight::spacing_for(cfg.map.grid_step, cfg.planner.h_safe),
        size: [cfg.map.size_x, cfg.map.size_y],
        max_climb_slope: cfg.vehicle.max_climb_angle_deg.to_radians().tan(),
        max_descent_slope: cfg.vehicle.max_descent_angle_deg.to_radians().tan(),
    }
}

/// Plan under `profile` with `algo`: the optimizer run with the profile's
/// budget and, for the flight profile, the local polish and the lift of
/// the curve to full clearance. It runs on the calling thread, and the
/// same arguments give the same plan, bit for bit.
pub fn plan_run(
    world: &Site,
    cfg: &MissionConfig,
    profile: Profile,
    algo: Algorithm,
    seed: u64,
    observer: &mut dyn Observer,
) -> Planned {
    let mut opt = optimizer(algo, cfg);
    let mut rng = optim::rng(seed);
    let budget = cfg.planner.budget_for(profile);
    match profile {
        Profile::Paper => {
            let problem = world.problem(cfg);
            let run = optim::run(opt.as_mut(), &problem, budget, &mut rng, observer);
            Planned {
                profile,
                control_points: to_points(&run.best_x),
                run,
                polish_evals: 0,
                objective: None,
                lift: None,
            }
        }
        Profile::Flight => {
            let problem = world.flight_problem(cfg);
            let restarts = cfg.planner.restarts() as u64;
            let mut run = optim::run(
                opt.as_mut(),
                &problem,
                budget / restarts,
                &mut rng,
                observer,
            );
            for r in 1..restarts {
                // Each further run starts from its own stream of the seed.
                let mut rng = optim::rng(seed ^ r.wrapping_mul(0x9E37_79B9_7F4A_7C15));
                let mut opt = optimizer(algo, cfg);
                let share = budget / restarts
                    + if r + 1 == restarts {
                        budget % restarts
                    } else {
                        0
                    };
                let done = run.evals;
                let mut report = |t: usize, evals: u64, best: f64| {
                    observer.observe(t, done + evals, best.min(run.best))
                };
                let more = optim::run(opt.as_mut(), &problem, share, &mut rng, &mut report);
                run = merge_runs(run, more);
            }
            let polished = optim::polish::nelder_mead(
                &problem,
                &run.best_x,
                run.best,
                crate::config::FLIGHT_POLISH,
                0.02,
            );
            let objective = problem.terms(&polished.x);
            let mut poly = problem.polygon(&polished.x);
            let p = problem.params();
            let lift = flight::lift::lift(
                &mut poly,
                &world.ground,
                world.ground.cylinders(),
                p.h_safe,
                p.buffer,
                cfg.map.z_max,
            );
            let n = poly.len();
            Planned {
                profile,
                control_points: poly[1..n - 1].to_vec(),
                run,
                polish_evals: polished.evals,
                objective: Some(objective),
                lift: Some(lift),
            }
        }
    }
}

/// Two runs as one: the better point, every evaluation, and the traces
/// one after the other as best-so-far.
fn merge_runs(a: RunResult, b: RunResult) -> RunResult {
    let best_a = a.best;
    let so_far = |v: &[f64]| -> Vec<f64> { v.iter().map(|f| f.min(best_a)).collect() };
    let mut convergence = a.convergence;
    convergence.extend(so_far(&b.convergence));
    let mut trace = a.trace;
    trace.extend(so_far(&b.trace));
    let (best, best_x) = if b.best < a.best {
        (b.best, b.best_x)
    } else {
        (a.best, a.best_x)
    };
    RunResult {
        best_x,
        best,
        evals: a.evals + b.evals,
        iterations: a.iterations + b.iterations,
        convergence,
        trace,
    }
}

fn to_points(x: &[f64]) -> Vec<[f64; 3]> {
    x.chunks(3).map(|c| [c[0], c[1], c[2]]).collect()
}

/// The control polygon [start, C1..Cn, goal].
fn polygon(cfg: &MissionConfig, control: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut poly = Vec::with_capacity(control.len() + 2);
    poly.push(cfg.start);
    poly.extend_from_slice(control);
    poly.push(cfg.goal);
    poly
}

/// Measures and verdicts of the curve through `control` (absolute free
/// control points), judged against the exact ground (Eq. 1 summed, or the
/// DEM), its cylinders, and its polygon and no-fly obstacles (each chord
/// between the verdict's samples judged exactly against each).
pub fn metrics(world: &Site, cfg: &MissionConfig, control: &[[f64; 3]]) -> Metrics {
    let poly = polygon(cfg, control);
    let h_safe = cfg.planner.h_safe;
    let mut v = curve::judge(
        &poly,
        &world.ground,
        world.ground.cylinders(),
        h_safe,
        VERDICT_SPACING_M,
    );
    let shapes = world.ground.shapes();
    if !shapes.is_empty() {
        let pts = curve::sample(&poly, VERDICT_SPACING_M);
        for w in pts.windows(2) {
            for o in shapes {
                match terrain::obstacles::leg_clearance(o, w[0], w[1]) {
                    terrain::obstacles::LegVerdict::Clear => {}
                    terrain::obstacles::LegVerdict::EntersNoFly { .. } => {
                        v.collision_free = false;
                        v.margin_ok = false;
                        v.min_clearance_m = f64::NEG_INFINITY;
                    }
                    terrain::obstacles::LegVerdict::Over { clearance, .. } => {
                        v.collision_free &= clearance >= 0.0;
                        v.margin_ok &= clearance >= h_safe;
                        v.min_clearance_m = v.min_clearance_m.min(clearance);
                    }
                }
            }
        }
    }
    let spline = BSpline::new(&poly.iter().map(|p| Vector3::from(*p)).collect::<Vec<_>>());
    let curv = spline.curvatures(100);
    // The paper's verdicts at its fitness's samples.
    let exact =
        PathProblem::from_config(cfg, AnySurface::Analytic(&world.terrain), &world.cylinders);
    let x: Vec<f64> = control.iter().flatten().copied().collect();
    let samples = exact.samples(&x);
    let interior = &samples[1..samples.len() - 1];
    Metrics {
        path_length_m: v.length_m,
        straight_line_m: cfg.straight_line(),
        mean_curvature: curv.iter().sum::<f64>() / curv.len() as f64,
        min_clearance_m: v.min_clearance_m,
        collision_free: v.collision_free,
        margin_ok: v.margin_ok,
        at_samples: Some(judge_samples(interior, &world.ground, h_safe)),
    }
}

fn judge_samples(points: &[[f64; 3]], terrain: &Ground, h_safe: f64) -> SampledVerdicts {
    let mut min_clearance = f64::INFINITY;
    let mut collision_free = true;
    let mut margin_ok = true;
    for &[x, y, z] in points {
        let clearance = z - terrain.height(x, y);
        min_clearance = min_clearance.min(clearance);
        collision_free &= clearance >= 0.0;
        margin_ok &= clearance >= h_safe;
        for o in terrain.cylinders() {
            if inside(o, x, y) {
                collision_free &= z >= o.height;
                margin_ok &= z >= o.height + h_safe;
            }
        }
        let shapes = terrain.shapes();
        collision_free &= terrain::obstacles::shortfall(shapes, [x, y, z], 0.0, z) == 0.0;
        margin_ok &= terrain::obstacles::shortfall(shapes, [x, y, z], h_safe, z) == 0.0;
    }
    SampledVerdicts {
        min_clearance_m: min_clearance,
        collision_free,
        margin_ok,
    }
}

fn inside(o: &Cylinder, x: f64, y: f64) -> bool {
    (x - o.x).powi(2) + (y - o.y).powi(2) < o.radius * o.radius
}

/// Assemble plan.json for a finished run.
pub fn record(
    world: &Site,
    cfg: &MissionConfig,
    algorithm: &str,
    seed: u64,
    planned: &Planned,
    runtime_s: f64,
) -> PlanFile {
    let paper = world.problem(cfg);
    let x: Vec<f64> = planned.control_points.iter().flatten().copied().collect();
    let p = &cfg.planner;
    let params = FitnessParams::from_config(cfg);
    let run = &planned.run;
    let flight = planned.profile == Profile::Flight;
    let fp = flight_params(cfg);
    let path = if flight {
        curve::sample(&polygon(cfg, &planned.control_points), fp.spacing)
    } else {
        paper.samples(&x)
    };
    PlanFile {
        format: 1,
        mission: cfg.name.clone(),
        profile: Some(planned.profile),
        algorithm: algorithm.to_string(),
        seed,
        terrain_seed: cfg.terrain.seed,
        evaluations: run.evals,
        iterations: run.iterations,
        runtime_s,
        evals_per_s: if runtime_s > 0.0 {
            (run.evals + planned.polish_evals) as f64 / runtime_s
        } else {
            0.0
        },
        fitness: paper.terms(&x),
        objective: planned.objective,
        polish_evaluations: flight.then_some(planned.polish_evals),
        curve_lift_m: planned.lift.map(|l| l.max_raise_m),
        settings: FitnessSettings {
            weights: params.weights,
            h_safe: params.h_safe,
            d_min: params.d_min,
            r_max: params.r_max,
            obstacle_band: params.band,
            samples: if flight { path.len() } else { p.samples },
            z_bounds: [cfg.map.z_min, cfg.map.z_max],
            spacing_m: flight.then_some(fp.spacing),
            buffer_m: flight.then_some(fp.buffer),
        },
        metrics: metrics(world, cfg, &planned.control_points),
        convergence: run.convergence.clone(),
        start: cfg.start,
        goal: cfg.goal,
        control_points: planned.control_points.clone(),
        path,
        terrain: TerrainRecord {
            size: world.terrain.size(),
            model: cfg.terrain.model,
            grid_step: cfg.map.grid_step,
            peaks: world.terrain.peaks().to_vec(),
            dem: cfg
                .geo
                .as_ref()
                .map(|g| crate::terrain::dem_record::DemRecord::of(g)),
        },
        home: None,
        firmware: None,
        vehicle: None,
        waypoints: None,
        mission_check: None,
        fence: cfg.fence().ok().flatten(),
        rally: crate::mission::fence::rally_points(&cfg.rally, None).unwrap_or_default(),
    }
}
