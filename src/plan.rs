//! Planning a mission end to end in memory: terrain, problem, optimizer run,
//! metrics, and the `plan.json` record that lets anyone recompute the result.

use crate::config::{Algorithm, MissionConfig, TerrainModel};
use crate::fitness::{FitnessParams, FitnessTerms, PathProblem};
use crate::optim::{self, doa, idoa, Observer, Optimizer, RunResult};
use crate::path::BSpline;
use crate::terrain::{self, Cylinder, Grid, Peak, Surface, Terrain, TerrainError};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Safety verdicts and path measures of a plan.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Length of the sampled path, metres.
    pub path_length_m: f64,
    /// Straight-line distance start -> goal, metres.
    pub straight_line_m: f64,
    /// Mean of kappa = |P' x P''| / |P'|^3 over the samples, 1/metres.
    pub mean_curvature: f64,
    /// Least height above the analytic terrain over the samples strictly
    /// between start and goal, metres.
    pub min_clearance_m: f64,
    /// No interior sample below the terrain or inside an obstacle cylinder below its top.
    pub collision_free: bool,
    /// Every interior sample >= h_safe above the terrain and outside every
    /// cylinder below its top + h_safe.
    pub margin_ok: bool,
}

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
}

/// The contents of plan.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanFile {
    /// Format version of this file.
    pub format: u32,
    /// Mission name.
    pub mission: String,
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
    /// Fitness of the result.
    pub fitness: FitnessTerms,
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
    /// The m path samples, metres.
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
    /// The analytic terrain the plan was made over.
    pub fn terrain(&self) -> Terrain {
        Terrain::from_peaks(self.terrain.size, self.terrain.peaks.clone())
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

/// The terrain of a mission and the surface the fitness reads.
pub struct World {
    /// Analytic terrain.
    pub terrain: Terrain,
    /// Its grid, for the grid model.
    pub grid: Grid,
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

impl World {
    /// Generate the terrain and check start and goal against it.
    pub fn new(cfg: &MissionConfig) -> Result<World, PlanError> {
        let (terrain, grid) = terrain::generate_with_grid(cfg)?;
        for (key, p) in [("start", cfg.start), ("goal", cfg.goal)] {
            let ground = terrain.height(p[0], p[1]);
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
        Ok(World { terrain, grid })
    }

    /// The path problem over this world with the mission's surface model.
    pub fn problem(&self, cfg: &MissionConfig) -> PathProblem<AnySurface<'_>> {
        let surface = match cfg.terrain.model {
            TerrainModel::Grid => AnySurface::Grid(&self.grid),
            TerrainModel::Analytic => AnySurface::Analytic(&self.terrain),
        };
        PathProblem::from_config(cfg, surface, self.terrain.obstacles())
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

/// Run one optimizer on a world; `seed` seeds the optimizer.
pub fn optimize(
    world: &World,
    cfg: &MissionConfig,
    opt: &mut dyn Optimizer,
    seed: u64,
    observer: &mut dyn Observer,
) -> RunResult {
    optimize_by(optim::run, world, cfg, opt, seed, observer)
}

/// [`optimize`] with a helper thread (see [`optim::run_with_helper`]): the
/// same result, sooner on a machine with a core to spare.
pub fn optimize_with_helper(
    world: &World,
    cfg: &MissionConfig,
    opt: &mut dyn Optimizer,
    seed: u64,
    observer: &mut dyn Observer,
) -> RunResult {
    optimize_by(optim::run_with_helper, world, cfg, opt, seed, observer)
}

fn optimize_by(
    run: optim::RunFn,
    world: &World,
    cfg: &MissionConfig,
    opt: &mut dyn Optimizer,
    seed: u64,
    observer: &mut dyn Observer,
) -> RunResult {
    let problem = world.problem(cfg);
    let mut rng = optim::rng(seed);
    run(opt, &problem, cfg.planner.budget(), &mut rng, observer)
}

/// Measures and verdicts of the path for decision vector x, judged against
/// the analytic terrain.
pub fn metrics(world: &World, cfg: &MissionConfig, x: &[f64]) -> Metrics {
    let exact = PathProblem::from_config(
        cfg,
        AnySurface::Analytic(&world.terrain),
        world.terrain.obstacles(),
    );
    let samples = exact.samples(x);
    let spline = BSpline::new(
        &exact
            .polygon(x)
            .into_iter()
            .map(Vector3::from)
            .collect::<Vec<_>>(),
    );
    let curv = spline.curvatures(samples.len());
    let length: f64 = samples
        .windows(2)
        .map(|w| (Vector3::from(w[1]) - Vector3::from(w[0])).norm())
        .sum();
    let interior = &samples[1..samples.len() - 1];
    judge(
        interior,
        &world.terrain,
        cfg.planner.h_safe,
        length,
        cfg.straight_line(),
        curv.iter().sum::<f64>() / curv.len() as f64,
    )
}

fn judge(
    points: &[[f64; 3]],
    terrain: &Terrain,
    h_safe: f64,
    length: f64,
    straight: f64,
    mean_curvature: f64,
) -> Metrics {
    let mut min_clearance = f64::INFINITY;
    let mut collision_free = true;
    let mut margin_ok = true;
    for &[x, y, z] in points {
        let clearance = z - terrain.height(x, y);
        min_clearance = min_clearance.min(clearance);
        collision_free &= clearance >= 0.0;
        margin_ok &= clearance >= h_safe;
        for o in terrain.obstacles() {
            if inside(o, x, y) {
                collision_free &= z >= o.height;
                margin_ok &= z >= o.height + h_safe;
            }
        }
    }
    Metrics {
        path_length_m: length,
        straight_line_m: straight,
        mean_curvature,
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
    world: &World,
    cfg: &MissionConfig,
    algorithm: &str,
    seed: u64,
    run: &RunResult,
    runtime_s: f64,
) -> PlanFile {
    let problem = world.problem(cfg);
    let x = &run.best_x;
    let p = &cfg.planner;
    let params = FitnessParams::from_config(cfg);
    PlanFile {
        format: 1,
        mission: cfg.name.clone(),
        algorithm: algorithm.to_string(),
        seed,
        terrain_seed: cfg.terrain.seed,
        evaluations: run.evals,
        iterations: run.iterations,
        runtime_s,
        evals_per_s: if runtime_s > 0.0 {
            run.evals as f64 / runtime_s
        } else {
            0.0
        },
        fitness: problem.terms(x),
        settings: FitnessSettings {
            weights: params.weights,
            h_safe: params.h_safe,
            d_min: params.d_min,
            r_max: params.r_max,
            obstacle_band: params.band,
            samples: p.samples,
            z_bounds: [cfg.map.z_min, cfg.map.z_max],
        },
        metrics: metrics(world, cfg, x),
        convergence: run.convergence.clone(),
        start: cfg.start,
        goal: cfg.goal,
        control_points: x.chunks(3).map(|c| [c[0], c[1], c[2]]).collect(),
        path: problem.samples(x),
        terrain: TerrainRecord {
            size: world.terrain.size(),
            model: cfg.terrain.model,
            grid_step: cfg.map.grid_step,
            peaks: world.terrain.peaks().to_vec(),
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
