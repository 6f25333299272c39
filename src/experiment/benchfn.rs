//! The benchmark study of the paper's Table 2 (section 3.2.4): N = 80,
//! T = 1000 (budget 80 000 evaluations), 20 runs, on Schwefel 2.26 (1D,
//! 3D), Schaffer N.4 (2D) and Rastrigin (6D, 30D, 50D), each also shifted,
//! for every optimizer. Reported as f - f* of the best point found.
//!
//! The optimizers are built by [`crate::plan::optimizer`], the same
//! constructor `dhole plan` and `dhole compare` use, from the paper's
//! settings with N = 80 and lambda = 0.96 (Table 1, which belongs to this
//! study; the planning study's Table 3 says 0.98).

use super::{checkpoints, convergence_rows, sample_trace, stats, ConvergenceRow, ExperimentError};
use crate::config::{Algorithm, MissionConfig};
use crate::optim::testfns::Function;
use crate::optim::{self, Problem};
use rayon::prelude::*;
use serde::Serialize;

/// What to run.
#[derive(Debug, Clone)]
pub struct BenchSpec {
    /// Algorithms, in report order.
    pub algorithms: Vec<Algorithm>,
    /// Function instances, in report order.
    pub functions: Vec<Function>,
    /// Population size N.
    pub population: usize,
    /// Iterations T (budget N * T unless `budget` is set).
    pub iterations: usize,
    /// Evaluation budget override (0: N * T).
    pub budget: u64,
    /// Runs per (function, algorithm); run r uses seed `first_seed + r`.
    pub runs: usize,
    /// Seed of the first run.
    pub first_seed: u64,
    /// Worker threads (0 = one per core).
    pub jobs: usize,
    /// IDOA's lambda (Table 1: 0.96).
    pub(crate) lambda: f64,
}

impl BenchSpec {
    /// The paper's study: every algorithm given, Table 2's functions (both
    /// forms), N = 80, T = 1000, 20 runs, lambda = 0.96.
    pub fn paper(algorithms: Vec<Algorithm>) -> BenchSpec {
        BenchSpec {
            algorithms,
            functions: optim::testfns::table2(),
            population: 80,
            iterations: 1000,
            budget: 0,
            runs: 20,
            first_seed: 1,
            jobs: 0,
            lambda: 0.96,
        }
    }

    /// The evaluation budget per run.
    pub fn budget(&self) -> u64 {
        if self.budget > 0 {
            self.budget
        } else {
            (self.population * self.iterations) as u64
        }
    }

    /// The optimizer settings, as a mission whose planner section holds N,
    /// T and lambda (the scenario parts are unused).
    fn settings(&self) -> MissionConfig {
        // Parsed from a constant rather than written as a struct literal, so
        // that new mission sections take their defaults here too; the text
        // is fixed, so a failure is a bug caught by every test of this module.
        let mut cfg = crate::config::parse(
            "name = \"benchfn\"\nstart = [10.0, 10.0, 10.0]\ngoal = [90.0, 90.0, 30.0]\n",
            std::path::Path::new("<benchfn settings>"),
        )
        .expect("the built-in benchfn settings parse");
        cfg.planner.population = self.population;
        cfg.planner.iterations = self.iterations;
        cfg.planner.budget = self.budget();
        cfg.planner.lambda = self.lambda;
        cfg
    }
}

/// Statistics of one (function, algorithm) pair.
#[derive(Debug, Clone, Serialize)]
pub struct BenchRow {
    /// Function label, e.g. `rastrigin 30D shifted`.
    pub function: String,
    /// File stem of its convergence CSV.
    pub stem: String,
    /// Dimension.
    pub dim: usize,
    /// Shifted form or not.
    pub shifted: bool,
    /// f* of the instance.
    pub(crate) f_star: f64,
    /// Optimizer name.
    pub algorithm: String,
    /// f - f* over the runs.
    pub error: stats::Summary,
    /// Wilcoxon rank-sum test against IDOA on the same function.
    pub vs_idoa: Option<stats::RankSum>,
}

/// benchfn.json.
#[derive(Debug, Clone, Serialize)]
pub struct BenchSummary {
    /// N.
    pub population: usize,
    /// T.
    pub iterations: usize,
    /// Evaluations per run.
    pub budget: u64,
    /// Runs per (function, algorithm).
    pub runs: usize,
    /// Seeds used: first_seed .. first_seed + runs - 1.
    pub first_seed: u64,
    /// IDOA's lambda.
    pub(crate) lambda: f64,
    /// Rows, function by function, algorithm by algorithm.
    pub rows: Vec<BenchRow>,
}

/// Everything the study produced.
#[derive(Debug, Clone)]
pub struct BenchOutcome {
    /// The table.
    pub summary: BenchSummary,
    /// Per function (file stem): convergence rows of f - f*.
    pub convergence: Vec<(String, Vec<ConvergenceRow>)>,
}

/// Run the study; `done` is called (from worker threads) after each run.
pub fn benchfn(
    spec: &BenchSpec,
    done: &(dyn Fn() + Sync),
) -> Result<BenchOutcome, ExperimentError> {
    if spec.algorithms.is_empty() || spec.functions.is_empty() || spec.runs == 0 {
        return Err(ExperimentError::Empty(
            "need at least one algorithm, function and run",
        ));
    }
    let pool = super::pool(spec.jobs)?;
    let budget = spec.budget();
    let at = checkpoints(budget);
    let settings = spec.settings();
    let mut jobs = Vec::new();
    for f in 0..spec.functions.len() {
        for a in 0..spec.algorithms.len() {
            for r in 0..spec.runs {
                jobs.push((f, a, spec.first_seed + r as u64));
            }
        }
    }
    // (f - f*, sampled f - f* trace) per job, in job order.
    let results: Vec<(f64, Vec<f64>)> = pool.install(|| {
        jobs.par_iter()
            .map(|&(f, a, seed)| {
                let func = &spec.functions[f];
                let mut opt = crate::plan::optimizer(spec.algorithms[a], &settings);
                let r = optim::run(
                    opt.as_mut(),
                    func as &dyn Problem,
                    budget,
                    &mut optim::rng(seed),
                    &mut |_, _, _| {},
                );
                let f_star = func.minimum();
                // f* is exact to ~1e-13; rounding below it is reported as 0.
                let err = |v: f64| (v - f_star).max(0.0);
                let trace = sample_trace(&r.trace, &at).into_iter().map(err).collect();
                done();
                (err(r.best), trace)
            })
            .collect()
    });

    let mut rows = Vec::new();
    let mut convergence = Vec::new();
    let per = spec.runs;
    let block = |f: usize, a: usize| {
        let start = (f * spec.algorithms.len() + a) * per;
        &results[start..start + per]
    };
    let idoa = spec.algorithms.iter().position(|a| *a == Algorithm::Idoa);
    for (fi, func) in spec.functions.iter().enumerate() {
        let mut conv = Vec::new();
        let idoa_err: Option<Vec<f64>> = idoa.map(|i| block(fi, i).iter().map(|r| r.0).collect());
        for (ai, algo) in spec.algorithms.iter().enumerate() {
            let b = block(fi, ai);
            let errs: Vec<f64> = b.iter().map(|r| r.0).collect();
            let traces: Vec<&[f64]> = b.iter().map(|r| r.1.as_slice()).collect();
            conv.extend(convergence_rows(algo.name(), &at, &traces));
            rows.push(BenchRow {
                function: func.label(),
                stem: func.stem(),
                dim: func.dim,
                shifted: func.shifted,
                f_star: func.minimum(),
                algorithm: algo.name().to_string(),
                error: stats::Summary::of(&errs),
                vs_idoa: match &idoa_err {
                    Some(reference) if *algo != Algorithm::Idoa => {
                        Some(stats::rank_sum(&errs, reference))
                    }
                    _ => None,
                },
            });
        }
        convergence.push((func.stem(), conv));
    }
    Ok(BenchOutcome {
        summary: BenchSummary {
            population: spec.population,
            iterations: spec.iterations,
            budget,
            runs: spec.runs,
            first_seed: spec.first_seed,
            lambda: spec.lambda,
            rows,
        },
        convergence,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testfns::{Family, Function};

    #[test]
    fn tiny_study_is_deterministic_across_thread_counts() {
        let mut spec = BenchSpec::paper(vec![Algorithm::Pso, Algorithm::Idoa]);
        spec.functions = vec![
            Function::new(Family::Rastrigin, 2, false),
            Function::new(Family::Rastrigin, 2, true),
        ];
        spec.population = 10;
        spec.iterations = 20;
        spec.runs = 3;
        spec.jobs = 1;
        let one = benchfn(&spec, &|| {}).unwrap();
        spec.jobs = 2;
        let two = benchfn(&spec, &|| {}).unwrap();
        let key = |o: &BenchOutcome| serde_json::to_string(&o.summary).unwrap();
        assert_eq!(key(&one), key(&two));
        assert_eq!(one.summary.rows.len(), 4);
        assert_eq!(one.summary.budget, 200);
        assert!(one.summary.rows[0].vs_idoa.is_some());
        assert!(one.summary.rows[1].vs_idoa.is_none());
        // Convergence is monotone and ends at the reported mean.
        let (_, rows) = &one.convergence[0];
        let pso: Vec<_> = rows.iter().filter(|r| r.algorithm == "pso").collect();
        assert!(pso.windows(2).all(|w| w[1].mean_best <= w[0].mean_best));
        assert_eq!(pso.last().unwrap().evaluations, 200);
        let mean = one.summary.rows[0].error.mean;
        assert!((pso.last().unwrap().mean_best - mean).abs() < 1e-12);
    }
}
