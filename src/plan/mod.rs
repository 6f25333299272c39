//! Planning a mission end to end in memory: terrain, problem, optimizer run,
//! metrics, and the `plan.json` record that lets anyone recompute the result.
//!
//! Planning a mission file as `dhole plan` does, without the files:
//!
//! ```
//! use dhole::config::{self, Profile};
//! use dhole::plan::{self, Site};
//!
//! let cfg = config::load(std::path::Path::new("missions/paper.toml"))?;
//! // The terrain, its grids and the obstacles, built once per terrain.
//! let site = Site::new(&cfg)?;
//! let profile = Profile::Flight;
//! let algo = cfg.planner.algorithm_for(profile);
//! let seed = cfg.planner.seed;
//! let planned = plan::plan_run(&site, &cfg, profile, algo, seed, &mut |_, _, _| {});
//! // The verdicts and measures that go into plan.json.
//! let record = plan::record(&site, &cfg, algo.name(), seed, &planned, 0.0);
//! assert!(record.metrics.collision_free && record.metrics.margin_ok);
//! assert!(record.metrics.path_length_m < 1.1 * record.metrics.straight_line_m);
//! let plan_json = serde_json::to_string_pretty(&record)?;
//! assert!(plan_json.contains("\"control_points\""));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::config::{Algorithm, MissionConfig, Profile, TerrainModel};
use crate::fitness::PathProblem;
use crate::flight::{self, lift::Lift, FlightParams, FlightProblem, FlightTerms};
use crate::optim::{self, doa, idoa, Observer, Optimizer, RunResult};
use crate::terrain::{self, Cylinder, Grid, Ground, Surface, Terrain, TerrainError};

pub mod pipeline;
mod record;
mod validate;
pub mod verdict;

pub use record::{
    metrics, record, FitnessSettings, Metrics, PlanRecord, SampledVerdicts, TerrainRecord,
    VERDICT_SPACING_M,
};
pub use validate::{
    validate_plan_record, PlanRecordError, PLAN_CONTROL_POINTS, PLAN_PATH_TOLERANCE_M, PLAN_SAMPLES,
};

/// A planning failure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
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
    /// Start or goal is higher above the terrain than `planner.max_agl`.
    #[error(
        "key `{key}`: {agl:.2} m above the terrain is above planner.max_agl ({max_agl} m); lower it or raise planner.max_agl"
    )]
    AboveCeiling {
        /// `start` or `goal`.
        key: &'static str,
        /// Its height above the terrain, metres.
        agl: f64,
        /// The ceiling, metres.
        max_agl: f64,
    },
}

/// A mission's site: its terrain, the grids the objectives read and the
/// obstacles, built once per terrain and shared by every run over it.
pub struct Site {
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
        let (grid, ground, cylinders) = match &cfg.geo {
            Some(geo) => (
                geo.grid.clone(),
                Ground::Dem(Box::new(geo.world.clone())),
                // A no-fly zone reaches above every altitude a path may take.
                geo.world
                    .fitness_cylinders(cfg.map.z_max + cfg.planner.h_safe + 100.0),
            ),
            None => {
                let (terrain, grid) = terrain::generate_with_grid(&cfg.scenario())?;
                let cylinders = terrain.obstacles().to_vec();
                let grid = grid.unwrap_or_else(|| terrain.grid(cfg.map.grid_step));
                (grid, Ground::Peaks(terrain), cylinders)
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
            if let Some(max_agl) = cfg.max_agl().filter(|&h| p[2] - ground > h) {
                return Err(PlanError::AboveCeiling {
                    key,
                    agl: p[2] - ground,
                    max_agl,
                });
            }
        }
        let dilated = grid.dilated(cfg.vehicle.chord_tolerance);
        Ok(Site {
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
            // Eq. 1 exactly; over a DEM, whose only surface the optimizer
            // reads is its grid, the grid.
            TerrainModel::Analytic => match self.ground.peaks() {
                Some(t) => AnySurface::Analytic(t),
                None => AnySurface::Grid(&self.grid),
            },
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
    ///
    /// Its decision variables lie along the guide of [`Site::guide`]; with
    /// no corridor (which `dhole plan` refuses first) along the straight
    /// line.
    pub fn flight_problem(&self, cfg: &MissionConfig) -> FlightProblem<&Grid> {
        let surface = &self.dilated;
        let guide = self
            .guide(cfg)
            .unwrap_or_else(|_| flight::guide::Guide::straight(cfg.start, cfg.goal));
        let params = flight_params(cfg);
        let z_bounds = [cfg.map.z_min, cfg.map.z_max];
        let along = |n: usize| {
            flight::Encoding::along(
                &guide.points,
                cfg.start,
                cfg.goal,
                n,
                [cfg.map.size_x, cfg.map.size_y],
                z_bounds,
            )
        };
        // Enough control points for the curve to follow every turn of the
        // corridor, within what a plan record may hold.
        let to_follow = guide
            .control_points_to_follow()
            .min(*PLAN_CONTROL_POINTS.end());
        let enc = match self.band_profile(cfg, &guide.points) {
            // Under a band the vertical variables are measured from the
            // terrain-following profile, and reach the band's width
            // either side of it.
            Some(prof) => {
                let n = band_control_points(&prof, surface, cfg, &params).max(to_follow);
                let reach = params.max_agl;
                along(n).with_reference(&prof.reference(n), reach, z_bounds)
            }
            None => along(cfg.planner.control_points.max(to_follow)),
        };
        FlightProblem::new(surface, &self.cylinders, enc, params)
            .with_band_ground(&self.grid, self.dilated.max_rise_over(&self.grid))
            .with_fence(cfg.fence_penalty().map(|f| {
                // The same 0.1 m over the chord tolerance as the terrain
                // buffer: the mission's legs stray from the curve by up to
                // the tolerance, and a little more at sharp corners.
                let margin = f.margin() + FENCE_BUFFER_M;
                crate::mission::fence::penalty::FencePenalty::new(f.fence().clone(), margin)
            }))
    }
}

impl Site {
    /// The AGL band along `guide` over the grid the flight objective
    /// reads, when the mission has one.
    pub fn band_profile(
        &self,
        cfg: &MissionConfig,
        guide: &[[f64; 2]],
    ) -> Option<flight::band::Profile> {
        let params = flight_params(cfg);
        params
            .max_agl
            .is_finite()
            .then(|| flight::band::Profile::along(&self.dilated, &self.grid, guide, &params))
    }

    /// Where the AGL band cannot be kept along the corridor's guide within
    /// the vehicle's climb and descent limits, if anywhere (map metres).
    pub fn band_break(&self, cfg: &MissionConfig) -> Option<flight::band::Break> {
        let guide = self
            .guide(cfg)
            .unwrap_or_else(|_| flight::guide::Guide::straight(cfg.start, cfg.goal));
        let max_agl = cfg.max_agl()?;
        self.band_profile(cfg, &guide.points)?.first_break(max_agl)
    }
}

/// Free control points under an AGL band: the mission's count, or more
/// where the terrain's detail along the guide needs them for the curve to
/// follow the band ([`flight::band::control_points`], to within a fifth
/// of the band's room, the rest left to the optimizer and the lift), at
/// most what a plan may hold.
pub(crate) fn band_control_points(
    prof: &flight::band::Profile,
    surface: &dyn Surface,
    cfg: &MissionConfig,
    params: &FlightParams,
) -> usize {
    let room = params.max_agl - params.h_safe;
    flight::band::control_points(
        prof,
        surface,
        cfg.start,
        cfg.goal,
        params,
        cfg.planner.control_points,
        *PLAN_CONTROL_POINTS.end(),
        0.2 * room,
    )
}

impl Site {
    /// The corridor from start to goal through the free plane (terrain
    /// under `map.z_max` with h_safe to spare, the too-tall cylinders, the
    /// fence and its no-fly zones), as [`flight::guide::corridor`] finds
    /// it over the grid the flight objective reads; or which limits close
    /// the way.
    pub fn guide(
        &self,
        cfg: &MissionConfig,
    ) -> Result<flight::guide::Guide, flight::guide::NoCorridor> {
        let fence = cfg.fence_penalty();
        let p = flight_params(cfg);
        let spec = flight::guide::CorridorSpec {
            start: cfg.start,
            goal: cfg.goal,
            size: [cfg.map.size_x, cfg.map.size_y],
            z_max: cfg.map.z_max,
            h_safe: cfg.planner.h_safe,
            slack: GUIDE_SLACK_M + p.buffer,
            fence: fence.as_ref().map(|f| f.fence()),
            cylinders: &self.cylinders,
        };
        flight::guide::corridor(&spec, &self.dilated)
    }
}

/// Room the guide keeps from every limit where it can, on top of the
/// objective's buffer, metres: space for the spline to round the guide's
/// corners (tuned on the scenarios of benches/nofly-scenarios.py).
pub(crate) const GUIDE_SLACK_M: f64 = 2.0;

/// What the flight objective's fence margin adds to the fence's margin
/// plus the chord tolerance, metres.
pub(crate) const FENCE_BUFFER_M: f64 = 0.1;

/// The flight objective's settings for a mission: spacing from the map
/// (see [`flight::spacing_for`]); the buffer above h_safe covers the
/// mission's straight legs between waypoints (at most the vehicle's chord
/// tolerance from the curve) and the terrain grid's interpolation.
pub(crate) fn flight_params(cfg: &MissionConfig) -> FlightParams {
    FlightParams {
        h_safe: cfg.planner.h_safe,
        buffer: cfg.vehicle.chord_tolerance + 0.1,
        spacing: flight::spacing_for(cfg.map.grid_step, cfg.planner.h_safe),
        size: [cfg.map.size_x, cfg.map.size_y],
        max_climb_slope: cfg.vehicle.max_climb_angle_deg.to_radians().tan(),
        max_descent_slope: cfg.vehicle.max_descent_angle_deg.to_radians().tan(),
        max_agl: cfg.max_agl().unwrap_or(f64::INFINITY),
    }
}

/// Plan under `profile` with `algo`: the optimizer run with the profile's
/// budget and, for the flight profile, the local polish and the lift of
/// the curve to full clearance. Each optimizer run is on one thread (the
/// flight profile's independent restarts each on its own, merged in
/// order), and the same arguments give the same plan, bit for bit.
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
            let [dx, dy, dz] = [0, 1, 2].map(|k| cfg.goal[k] - cfg.start[k]);
            let distance = (dx * dx + dy * dy + dz * dz).sqrt();
            let swarm = problem.coarse(flight::swarm_spacing(problem.params().spacing, distance));
            let restarts = cfg.planner.restarts() as u64;
            let share = |r: u64| {
                budget / restarts
                    + if r + 1 == restarts {
                        budget % restarts
                    } else {
                        0
                    }
            };
            // The runs are independent (each further one from its own
            // stream of the seed), so the further ones go to threads of
            // their own while the first runs here and reports the
            // progress of all; merged in order, the result is that of
            // running them one after another, bit for bit.
            let others = RestartProgress::default();
            let run = std::thread::scope(|scope| {
                let further: Vec<_> = (1..restarts)
                    .map(|r| {
                        let (swarm, others) = (&swarm, &others);
                        scope.spawn(move || {
                            let mut rng = optim::rng(seed ^ r.wrapping_mul(0x9E37_79B9_7F4A_7C15));
                            let mut opt = optimizer(algo, cfg);
                            let mut counted = 0;
                            let mut report = |_: usize, evals: u64, best: f64| {
                                others.add(evals - counted, best);
                                counted = evals;
                            };
                            optim::run(opt.as_mut(), swarm, share(r), &mut rng, &mut report)
                        })
                    })
                    .collect();
                let mut report = |t: usize, evals: u64, best: f64| {
                    let (more, theirs) = others.get();
                    observer.observe(t, evals + more, best.min(theirs))
                };
                let mut run = optim::run(opt.as_mut(), &swarm, share(0), &mut rng, &mut report);
                for h in further {
                    let more = h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
                    run = merge_runs(run, more);
                }
                run
            });
            let polished = polish_flight(&problem, &swarm, &run.best_x);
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
                p.max_agl,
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

/// The flight profile's local polish of the swarm's best point `x`. Where
/// the swarm searched on a coarser sampling of the curve (a long route),
/// the polish runs there first, at half the price of an evaluation, and
/// then refines at the full spacing for [`FLIGHT_POLISH_FINE`] more
/// evaluations; otherwise it runs at the full spacing alone.
fn polish_flight<S: Surface>(
    problem: &FlightProblem<S>,
    swarm: &flight::Coarse<'_, S>,
    x: &[f64],
) -> optim::polish::Polished {
    use crate::config::FLIGHT_POLISH;
    let step = 0.02;
    if swarm.spacing() <= problem.params().spacing {
        return optim::polish::nelder_mead(problem, x, problem.terms(x).total, FLIGHT_POLISH, step);
    }
    let coarse = optim::polish::nelder_mead(
        swarm,
        x,
        optim::Problem::cost(swarm, x),
        FLIGHT_POLISH,
        step,
    );
    let fine = optim::polish::nelder_mead(
        problem,
        &coarse.x,
        problem.terms(&coarse.x).total,
        FLIGHT_POLISH_FINE,
        step,
    );
    optim::polish::Polished {
        evals: coarse.evals + fine.evals,
        ..fine
    }
}

/// Evaluations of the flight polish's last stage at the full spacing,
/// after the polish at the swarm's coarser spacing on a long route
/// (tuned on benches/agl-band.py routes: with 4 000 coarse and 1 000 fine
/// the objective came out lower on four of six routes of 10-33 km than
/// with 4 000 fine, in three quarters of the time).
pub(crate) const FLIGHT_POLISH_FINE: u64 = 1_000;

/// What the flight profile's further optimizer runs have done so far, for
/// the first run's progress reports: evaluations, and the best cost.
#[derive(Default)]
struct RestartProgress {
    evals: std::sync::atomic::AtomicU64,
    best: std::sync::Mutex<Option<f64>>,
}

impl RestartProgress {
    fn add(&self, evals: u64, best: f64) {
        self.evals
            .fetch_add(evals, std::sync::atomic::Ordering::Relaxed);
        let mut b = self.best.lock().unwrap_or_else(|e| e.into_inner());
        *b = Some(b.map_or(best, |b| b.min(best)));
    }

    fn get(&self) -> (u64, f64) {
        let evals = self.evals.load(std::sync::atomic::Ordering::Relaxed);
        let best = self.best.lock().unwrap_or_else(|e| e.into_inner());
        (evals, best.unwrap_or(f64::INFINITY))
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
