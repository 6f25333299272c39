//! Experiments: many seeded runs of several optimizers, their statistics
//! and the tables and CSV files that report them (`dhole compare` on the
//! planning problem, `dhole benchfn` on the Table 2 functions).
//!
//! This is the one library layer that uses threads and clocks: runs are
//! spread over a local rayon pool and each run's wall-clock time is
//! reported. Every run is still a pure function of (algorithm, problem,
//! seed), and results are gathered in job order, so the numbers (all but the
//! runtimes) are the same whatever the thread count.

pub mod benchfn;
pub mod compare;
pub(crate) mod stats;
pub mod tables;

use serde::Serialize;

/// An experiment could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The terrain of one terrain seed could not be made.
    #[error("terrain seed {terrain_seed}: {source}")]
    Site {
        /// The failing terrain seed.
        terrain_seed: u64,
        /// Why.
        source: crate::plan::PlanError,
    },
    /// The thread pool could not be built.
    #[error("cannot start {jobs} worker threads: {reason}")]
    Pool {
        /// Requested threads.
        jobs: usize,
        /// rayon's message.
        reason: String,
    },
    /// Nothing to run.
    #[error("nothing to run: {0}")]
    Empty(&'static str),
}

/// A rayon pool of `jobs` threads (0 = one per core), local to the
/// experiment so that nothing depends on the global pool.
pub(crate) fn pool(jobs: usize) -> Result<rayon::ThreadPool, ExperimentError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| ExperimentError::Pool {
            jobs,
            reason: e.to_string(),
        })
}

/// Points of the convergence tables: every budget/250 evaluations (at
/// least every evaluation) and the last one.
pub(crate) fn checkpoints(budget: u64) -> Vec<u64> {
    let step = (budget / 250).max(1);
    let mut c: Vec<u64> = (1..=budget / step).map(|k| k * step).collect();
    if c.last() != Some(&budget) && budget > 0 {
        c.push(budget);
    }
    c
}

/// Best-so-far of a run's per-evaluation trace at each checkpoint (a run
/// that stopped early keeps its last value).
pub(crate) fn sample_trace(trace: &[f64], at: &[u64]) -> Vec<f64> {
    at.iter()
        .map(|&e| {
            let i = (e as usize).min(trace.len());
            if i == 0 {
                f64::INFINITY
            } else {
                trace[i - 1]
            }
        })
        .collect()
}

/// One line of a convergence CSV: statistics over all runs of an algorithm
/// of the best cost found within `evaluations` evaluations.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConvergenceRow {
    /// Optimizer name.
    pub algorithm: String,
    /// Evaluations spent.
    pub evaluations: u64,
    /// Mean best-so-far.
    pub mean_best: f64,
    /// Its sample standard deviation.
    pub std_best: f64,
    /// Smallest best-so-far.
    pub min_best: f64,
    /// Largest best-so-far.
    pub max_best: f64,
}

/// Convergence rows of one algorithm from its runs' sampled traces (each
/// as long as `at`).
pub(crate) fn convergence_rows(
    algorithm: &str,
    at: &[u64],
    runs: &[&[f64]],
) -> Vec<ConvergenceRow> {
    let mut column = Vec::with_capacity(runs.len());
    at.iter()
        .enumerate()
        .map(|(k, &e)| {
            column.clear();
            column.extend(runs.iter().map(|r| r[k]));
            ConvergenceRow {
                algorithm: algorithm.to_string(),
                evaluations: e,
                mean_best: stats::mean(&column),
                std_best: stats::std(&column),
                min_best: stats::min(&column),
                max_best: stats::max(&column),
            }
        })
        .collect()
}

/// Relative reduction of `ours` against `baseline`, percent: (baseline -
/// ours) / baseline * 100 (the paper's "x % lower than DOA").
pub(crate) fn reduction_pct(ours: f64, baseline: f64) -> f64 {
    (baseline - ours) / baseline * 100.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkpoints_every_250th_and_the_last() {
        let c = checkpoints(12_500);
        assert_eq!(c.len(), 250);
        assert_eq!((c[0], c[249]), (50, 12_500));
        let c = checkpoints(1001);
        assert_eq!((c[0], *c.last().unwrap(), c.len()), (4, 1001, 251));
        assert_eq!(checkpoints(3), vec![1, 2, 3]);
    }

    #[test]
    fn trace_sampling_and_rows() {
        let trace = [5.0, 4.0, 4.0, 1.0];
        assert_eq!(
            sample_trace(&trace, &[1, 2, 4, 6]),
            vec![5.0, 4.0, 1.0, 1.0]
        );
        let a = [3.0, 1.0];
        let b = [5.0, 1.0];
        let rows = convergence_rows("x", &[1, 2], &[&a, &b]);
        assert_eq!(rows[0].mean_best, 4.0);
        assert!((rows[0].std_best - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!((rows[0].min_best, rows[0].max_best), (3.0, 5.0));
        assert_eq!(rows[1].std_best, 0.0);
    }

    #[test]
    fn reduction_is_relative_to_the_baseline() {
        // The paper: 58.319 vs DOA 66.528 is a 12.34 % reduction.
        assert!((reduction_pct(58.319, 66.528) - 12.339).abs() < 1e-3);
    }
}
