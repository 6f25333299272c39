//! The `plan.json` record: what a plan is, how it was judged and what it
//! needs to be recomputed (terrain, fitness settings, control points), and
//! the verdicts on its continuous curve.

use super::{flight_params, Planned, Site};
use crate::config::{MissionConfig, Profile, TerrainModel};
use crate::fitness::{FitnessParams, FitnessTerms, PathProblem};
use crate::flight::{curve, FlightTerms};
use crate::path::BSpline;
use crate::terrain::{self, Cylinder, Ground, Peak, Surface, Terrain};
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
    pub(crate) model: TerrainModel,
    /// Grid spacing used by the grid model, metres.
    pub grid_step: f64,
    /// Every Gaussian term of Eq. 1.
    pub peaks: Vec<Peak>,
    /// The DEM the ground came from, when it came from one (then `peaks`
    /// is empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dem: Option<crate::terrain::dem::record::DemRecord>,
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
    pub(crate) r_max: f64,
    /// Eq. 9 proximity band, metres.
    pub obstacle_band: f64,
    /// Samples m.
    pub samples: usize,
    /// Altitude search bounds [z_min, z_max], metres.
    pub(crate) z_bounds: [f64; 2],
    /// Flight profile: arc spacing of the objective's samples, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing_m: Option<f64>,
    /// Flight profile: clearance asked for above h_safe, metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) buffer_m: Option<f64>,
    /// The ceiling above the ground the mission's legs keep to, metres
    /// (`planner.max_agl`; absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_agl_m: Option<f64>,
}

/// The contents of plan.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRecord {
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
    pub(crate) polish_evaluations: Option<u64>,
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
    pub waypoints: Option<Vec<crate::mission::formats::plan_json::WaypointRecord>>,
    /// Result of `dhole check` on the mission as written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mission_check: Option<crate::mission::formats::plan_json::CheckSummary>,
    /// The geofence the path was planned inside, map metres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fence: Option<crate::mission::fence::Fence>,
    /// Rally points, map metres.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rally: Vec<crate::mission::fence::RallyPoint>,
}

impl PlanRecord {
    /// The exact ground the plan was made over: its Eq. 1 terrain, or its
    /// DEM read again from the file it names, with the obstacles.
    pub fn ground(&self) -> Result<Ground, crate::terrain::dem::DemError> {
        match &self.terrain.dem {
            None => Ok(Ground::Peaks(Terrain::from_peaks(
                self.terrain.size,
                self.terrain.peaks.clone(),
            ))),
            Some(d) => d
                .ground(self.terrain.size)
                .map(|w| Ground::Dem(Box::new(w))),
        }
    }

    /// The heights dhole gives a vehicle for this plan (terrain server,
    /// .DAT files, the rally gate, the terrain frame): the ground it was
    /// made over as metres AMSL at WGS84 positions, its DEM read again from
    /// the file it names. Needs the plan's home to place the map.
    pub fn heights(
        &self,
    ) -> Result<crate::apterrain::ground::PlanHeights, crate::apterrain::ground::PlanHeightsError>
    {
        use crate::apterrain::ground::{PlanHeights, PlanHeightsError};
        let home = self.home.ok_or(PlanHeightsError::NoHome)?;
        let ground = self.ground()?;
        let anchor = super::pipeline::anchor_for(self.start, &ground, home)?;
        Ok(PlanHeights::of_ground(ground, anchor))
    }

    /// The spline through [start, control points, goal].
    pub fn spline(&self) -> BSpline {
        let mut c = vec![Vector3::from(self.start)];
        c.extend(self.control_points.iter().map(|p| Vector3::from(*p)));
        c.push(Vector3::from(self.goal));
        BSpline::new(&c)
    }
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
    let shapes = terrain::obstacle_index::ObstacleIndex::new(world.ground.shapes());
    if !shapes.obstacles().is_empty() {
        let pts = curve::sample(&poly, VERDICT_SPACING_M);
        for w in pts.windows(2) {
            for k in 0..shapes.obstacles().len() {
                match shapes.leg_clearance(k, w[0], w[1]) {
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
    // (Where the fitness samples the spline: the surface plays no part.)
    let exact = PathProblem::from_config(cfg, &world.ground, &world.cylinders);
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
        at_samples: Some(judge_samples(interior, &world.ground, &shapes, h_safe)),
    }
}

fn judge_samples(
    points: &[[f64; 3]],
    terrain: &Ground,
    shapes: &terrain::obstacle_index::ObstacleIndex<'_>,
    h_safe: f64,
) -> SampledVerdicts {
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
        collision_free &= shapes.shortfall([x, y, z], 0.0, z) == 0.0;
        margin_ok &= shapes.shortfall([x, y, z], h_safe, z) == 0.0;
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
) -> PlanRecord {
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
    PlanRecord {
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
            max_agl_m: cfg.max_agl(),
        },
        metrics: metrics(world, cfg, &planned.control_points),
        convergence: run.convergence.clone(),
        start: cfg.start,
        goal: cfg.goal,
        control_points: planned.control_points.clone(),
        path,
        terrain: TerrainRecord {
            size: world.ground.size(),
            model: cfg.terrain.model,
            grid_step: cfg.map.grid_step,
            peaks: world
                .ground
                .peaks()
                .map_or(Vec::new(), |t| t.peaks().to_vec()),
            dem: cfg.geo.as_ref().map(|g| g.record()),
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
