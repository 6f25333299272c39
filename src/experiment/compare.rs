//! The planning comparison of the paper's Table 4: every (algorithm,
//! terrain seed, run seed) on one mission at the same evaluation budget,
//! with the statistics the field reports and the claims of the paper
//! (IDOA against DOA: 12.34 % lower fitness, 10.58 % shorter, 45.28 % less
//! curvature) computed from our own runs.

use super::{
    checkpoints, convergence_rows, reduction_pct, sample_trace, stats, ConvergenceRow,
    ExperimentError,
};
use crate::config::{Algorithm, MissionConfig, Profile};
use crate::plan::{self, PlanRecord, Site};
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// The paper's claimed reductions of IDOA against DOA, percent (section
/// 4.2, computed from the best runs of Table 4).
pub(crate) const PAPER_FITNESS_PCT: f64 = 12.34;
/// Path length reduction claimed by the paper, percent.
pub(crate) const PAPER_LENGTH_PCT: f64 = 10.58;
/// Mean curvature reduction claimed by the paper, percent.
pub(crate) const PAPER_CURVATURE_PCT: f64 = 45.28;

/// The mission `dhole plan` would write for `plan`, recorded in it (its
/// check, lift and turn-backs), when the mission file gives a home.
fn attach_mission(cfg: &MissionConfig, plan: &mut PlanRecord) {
    let Some(h) = cfg.home else { return };
    let home = crate::mission::raw::RawHome {
        lat: h.lat,
        lon: h.lon,
        alt_amsl: h.alt_amsl,
    };
    let v = &cfg.vehicle;
    if let Ok(m) = crate::plan::pipeline::plan_mission(plan, home, v, v.firmware, v.alt_ref) {
        m.record_in(plan, v);
    }
}

/// Most lift a mission may need and still count as clean, metres.
pub(crate) const CLEAN_LIFT_M: f64 = 1.0;

/// What to run.
#[derive(Debug, Clone)]
pub struct CompareSpec {
    /// Algorithms, in report order (duplicates are ignored).
    pub algorithms: Vec<Algorithm>,
    /// Terrain seeds.
    pub terrain_seeds: Vec<u64>,
    /// Optimizer seeds, the same for every algorithm and terrain.
    pub seeds: Vec<u64>,
    /// Worker threads (0 = one per core).
    pub jobs: usize,
    /// Planner profile every run uses.
    pub profile: Profile,
}

/// One finished run: its row of results.csv and its plan.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// The full plan (fitness terms, metrics, runtime, path).
    pub plan: PlanRecord,
    /// Best-so-far at each of the comparison's checkpoints.
    pub(crate) checkpoints: Vec<f64>,
}

impl RunRecord {
    /// Optimizer name.
    pub fn algorithm(&self) -> &str {
        &self.plan.algorithm
    }
    /// Cost of the result: the paper's fitness (Eq. 2) under the paper
    /// profile, the flight objective under the flight profile.
    pub fn fitness(&self) -> f64 {
        match &self.plan.objective {
            Some(o) => o.total,
            None => self.plan.fitness.total,
        }
    }
}

/// Per-algorithm statistics (summary.json, summary.md).
#[derive(Debug, Clone, Serialize)]
pub struct AlgorithmSummary {
    /// Optimizer name.
    pub algorithm: String,
    /// Number of runs (all terrain seeds).
    pub runs: usize,
    /// Best / mean / std / median / worst fitness.
    pub fitness: stats::Summary,
    /// Mean path length, metres.
    pub mean_path_length_m: f64,
    /// Mean of the runs' mean curvature, 1/metres.
    pub mean_curvature: f64,
    /// Share of runs whose path is collision free, in [0, 1].
    pub collision_free_rate: f64,
    /// Share of runs whose path keeps the h_safe margin, in [0, 1].
    pub margin_ok_rate: f64,
    /// Median of path length / straight-line distance.
    pub(crate) median_length_ratio: f64,
    /// Share of runs whose mission needed at most [`CLEAN_LIFT_M`] of lift
    /// and no cut turn-back, in [0, 1] (absent without a home to build
    /// missions from).
    pub(crate) clean_mission_rate: Option<f64>,
    /// Mean optimizer wall-clock time per run, seconds.
    pub mean_runtime_s: f64,
    /// Mean evaluations per run.
    pub(crate) mean_evaluations: f64,
    /// Wilcoxon rank-sum test of this algorithm's fitness against IDOA's
    /// (absent for IDOA itself or when IDOA was not run).
    pub vs_idoa: Option<stats::RankSum>,
}

/// IDOA against DOA, as the paper reports it (positive = IDOA lower).
#[derive(Debug, Clone, Serialize)]
pub struct IdoaVsDoa {
    /// Reduction of the best fitness (the paper's "optimal fitness"), percent.
    pub fitness_best_pct: f64,
    /// Reduction of the mean fitness, percent.
    pub(crate) fitness_mean_pct: f64,
    /// Reduction of the median fitness, percent (robust to a few failed runs).
    pub(crate) fitness_median_pct: f64,
    /// Reduction of the best run's path length, percent.
    pub(crate) length_best_run_pct: f64,
    /// Reduction of the mean path length, percent.
    pub(crate) length_mean_pct: f64,
    /// Reduction of the best run's mean curvature, percent.
    pub(crate) curvature_best_run_pct: f64,
    /// Reduction of the mean of mean curvatures, percent.
    pub(crate) curvature_mean_pct: f64,
    /// The paper's claims [fitness, length, curvature], percent.
    pub paper_pct: [f64; 3],
}

/// The best run of one algorithm on the first terrain seed.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct BestRun {
    /// Optimizer name.
    pub algorithm: String,
    /// Terrain seed.
    pub terrain_seed: u64,
    /// Optimizer seed.
    pub seed: u64,
    /// Its fitness.
    pub fitness: f64,
    /// Its path length, metres.
    pub path_length_m: f64,
    /// Its mean curvature, 1/metres.
    pub mean_curvature: f64,
    /// Its f_safe term.
    pub safety: f64,
}

/// summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct CompareSummary {
    /// Mission name.
    pub mission: String,
    /// Evaluation budget per run.
    pub budget: u64,
    /// Terrain seeds.
    pub terrain_seeds: Vec<u64>,
    /// Optimizer seeds.
    pub seeds: Vec<u64>,
    /// Per-algorithm statistics, in the requested order.
    pub algorithms: Vec<AlgorithmSummary>,
    /// The best run of each algorithm on the first terrain seed (written
    /// as best/ALGO.plan.json).
    pub(crate) best_runs: Vec<BestRun>,
    /// IDOA against DOA, when both ran.
    pub idoa_vs_doa: Option<IdoaVsDoa>,
}

/// Everything a comparison produced.
#[derive(Debug, Clone)]
pub struct CompareOutcome {
    /// Runs sorted by (algorithm in requested order, terrain seed, seed).
    pub runs: Vec<RunRecord>,
    /// Convergence rows, algorithm by algorithm.
    pub convergence: Vec<ConvergenceRow>,
    /// The statistics.
    pub summary: CompareSummary,
    /// The best plan of each algorithm on the first terrain seed.
    pub best: Vec<PlanRecord>,
}

/// Run the comparison; `done` is called (from worker threads) after each run.
pub fn compare(
    cfg: &MissionConfig,
    spec: &CompareSpec,
    done: &(dyn Fn(&RunRecord) + Sync),
) -> Result<CompareOutcome, ExperimentError> {
    let mut algos: Vec<Algorithm> = Vec::new();
    for a in &spec.algorithms {
        if !algos.contains(a) {
            algos.push(*a);
        }
    }
    if algos.is_empty() || spec.terrain_seeds.is_empty() || spec.seeds.is_empty() {
        return Err(ExperimentError::Empty(
            "need at least one algorithm, terrain seed and run seed",
        ));
    }
    let pool = super::pool(spec.jobs)?;
    let budget = cfg.planner.budget_for(spec.profile);
    let at = checkpoints(budget);

    let worlds: Vec<(MissionConfig, Site)> = spec
        .terrain_seeds
        .iter()
        .map(|&ts| {
            let mut c = cfg.clone();
            c.terrain.seed = ts;
            Site::new(&c)
                .map(|w| (c, w))
                .map_err(|source| ExperimentError::Site {
                    terrain_seed: ts,
                    source,
                })
        })
        .collect::<Result<_, _>>()?;

    let mut jobs = Vec::new();
    for &a in &algos {
        for w in 0..worlds.len() {
            for &s in &spec.seeds {
                jobs.push((a, w, s));
            }
        }
    }
    // par_iter().collect() keeps job order: the result order (and so every
    // table) does not depend on the thread count.
    let runs: Vec<RunRecord> = pool.install(|| {
        jobs.par_iter()
            .map(|&(algo, w, seed)| {
                let (c, world) = &worlds[w];
                let started = Instant::now();
                let r = plan::plan_run(world, c, spec.profile, algo, seed, &mut |_, _, _| {});
                let runtime = started.elapsed().as_secs_f64();
                let mut plan = plan::record(world, c, algo.name(), seed, &r, runtime);
                attach_mission(c, &mut plan);
                let rec = RunRecord {
                    checkpoints: sample_trace(&r.run.trace, &at),
                    plan,
                };
                done(&rec);
                rec
            })
            .collect()
    });

    let mut convergence = Vec::new();
    for a in &algos {
        let traces: Vec<&[f64]> = runs
            .iter()
            .filter(|r| r.algorithm() == a.name())
            .map(|r| r.checkpoints.as_slice())
            .collect();
        convergence.extend(convergence_rows(a.name(), &at, &traces));
    }
    let first_terrain = spec.terrain_seeds[0];
    let best: Vec<PlanRecord> = algos
        .iter()
        .filter_map(|a| {
            runs.iter()
                .filter(|r| r.algorithm() == a.name() && r.plan.terrain_seed == first_terrain)
                // min_by keeps the first of equal fitnesses: the lowest seed.
                .min_by(|x, y| x.fitness().total_cmp(&y.fitness()))
                .map(|r| r.plan.clone())
        })
        .collect();
    let summary = summarize(cfg, spec, budget, &algos, &runs, &best);
    Ok(CompareOutcome {
        runs,
        convergence,
        summary,
        best,
    })
}

fn summarize(
    cfg: &MissionConfig,
    spec: &CompareSpec,
    budget: u64,
    algos: &[Algorithm],
    runs: &[RunRecord],
    best: &[PlanRecord],
) -> CompareSummary {
    let of =
        |name: &str| -> Vec<&RunRecord> { runs.iter().filter(|r| r.algorithm() == name).collect() };
    let fit = |rs: &[&RunRecord]| -> Vec<f64> { rs.iter().map(|r| r.fitness()).collect() };
    let idoa_fit = algos
        .contains(&Algorithm::Idoa)
        .then(|| fit(&of(Algorithm::Idoa.name())));
    let mean_of = |rs: &[&RunRecord], f: &dyn Fn(&PlanRecord) -> f64| -> f64 {
        stats::mean(&rs.iter().map(|r| f(&r.plan)).collect::<Vec<_>>())
    };
    let summaries: Vec<AlgorithmSummary> = algos
        .iter()
        .map(|a| {
            let rs = of(a.name());
            let f = fit(&rs);
            AlgorithmSummary {
                algorithm: a.name().to_string(),
                runs: rs.len(),
                fitness: stats::Summary::of(&f),
                mean_path_length_m: mean_of(&rs, &|p| p.metrics.path_length_m),
                mean_curvature: mean_of(&rs, &|p| p.metrics.mean_curvature),
                collision_free_rate: mean_of(&rs, &|p| {
                    f64::from(u8::from(p.metrics.collision_free))
                }),
                margin_ok_rate: mean_of(&rs, &|p| f64::from(u8::from(p.metrics.margin_ok))),
                median_length_ratio: stats::Summary::of(
                    &rs.iter()
                        .map(|r| r.plan.metrics.path_length_m / r.plan.metrics.straight_line_m)
                        .collect::<Vec<_>>(),
                )
                .median,
                clean_mission_rate: rs.iter().all(|r| r.plan.mission_check.is_some()).then(|| {
                    mean_of(&rs, &|p| {
                        let c = p.mission_check.as_ref().expect("checked above");
                        f64::from(u8::from(
                            c.max_lift_m <= CLEAN_LIFT_M && c.turnbacks_cut == 0,
                        ))
                    })
                }),
                mean_runtime_s: mean_of(&rs, &|p| p.runtime_s),
                mean_evaluations: mean_of(&rs, &|p| p.evaluations as f64),
                vs_idoa: match &idoa_fit {
                    Some(ref_fit) if *a != Algorithm::Idoa => Some(stats::rank_sum(&f, ref_fit)),
                    _ => None,
                },
            }
        })
        .collect();
    let best_runs: Vec<BestRun> = best
        .iter()
        .map(|p| BestRun {
            algorithm: p.algorithm.clone(),
            terrain_seed: p.terrain_seed,
            seed: p.seed,
            fitness: p.fitness.total,
            path_length_m: p.metrics.path_length_m,
            mean_curvature: p.metrics.mean_curvature,
            safety: p.fitness.safety,
        })
        .collect();
    let find = |name: &str| summaries.iter().find(|s| s.algorithm == name);
    let find_best = |name: &str| best_runs.iter().find(|b| b.algorithm == name);
    let idoa_vs_doa = match (
        find("idoa"),
        find("doa"),
        find_best("idoa"),
        find_best("doa"),
    ) {
        (Some(i), Some(d), Some(bi), Some(bd)) => Some(IdoaVsDoa {
            fitness_best_pct: reduction_pct(i.fitness.best, d.fitness.best),
            fitness_mean_pct: reduction_pct(i.fitness.mean, d.fitness.mean),
            fitness_median_pct: reduction_pct(i.fitness.median, d.fitness.median),
            length_best_run_pct: reduction_pct(bi.path_length_m, bd.path_length_m),
            length_mean_pct: reduction_pct(i.mean_path_length_m, d.mean_path_length_m),
            curvature_best_run_pct: reduction_pct(bi.mean_curvature, bd.mean_curvature),
            curvature_mean_pct: reduction_pct(i.mean_curvature, d.mean_curvature),
            paper_pct: [PAPER_FITNESS_PCT, PAPER_LENGTH_PCT, PAPER_CURVATURE_PCT],
        }),
        _ => None,
    };
    CompareSummary {
        mission: cfg.name.clone(),
        budget,
        terrain_seeds: spec.terrain_seeds.clone(),
        seeds: spec.seeds.clone(),
        algorithms: summaries,
        best_runs,
        idoa_vs_doa,
    }
}
