//! Limits on command-line numbers, checked before any work starts: a value
//! past one is refused with exit 2 and a message naming the option and the
//! limit, instead of an allocation failure or a thousand threads later.

use crate::cli::CliError;

/// Most fitness evaluations per run (`--budget`), the mission file's
/// `planner.budget` cap too: about 8 minutes of one core at the paper's
/// settings, and what the convergence trace can hold.
pub const MAX_BUDGET: u64 = 100_000_000;

/// Most runs per (algorithm, terrain seed) (`--runs`).
pub const MAX_RUNS: usize = 10_000;

/// Most runs one `dhole compare` or `dhole benchfn` may make in all
/// (algorithms x terrain seeds x runs): each keeps its result in memory.
pub const MAX_TOTAL_RUNS: usize = 100_000;

/// Most worker threads even with `--force-jobs`.
pub const MAX_FORCED_JOBS: usize = 256;

fn bad(msg: String) -> CliError {
    CliError::bad_input(anyhow::anyhow!(msg))
}

/// `--budget N`: 1..=[`MAX_BUDGET`].
pub fn budget(b: u64) -> Result<u64, CliError> {
    if b == 0 || b > MAX_BUDGET {
        return Err(bad(format!(
            "--budget {b}: must be in 1..={MAX_BUDGET} evaluations"
        )));
    }
    Ok(b)
}

/// `--runs N`: 1..=[`MAX_RUNS`], and at most [`MAX_TOTAL_RUNS`] in all
/// with `per_run` runs made for each.
pub fn runs(runs: usize, per_run: usize) -> Result<usize, CliError> {
    if runs == 0 || runs > MAX_RUNS {
        return Err(bad(format!("--runs {runs}: must be in 1..={MAX_RUNS}")));
    }
    let total = runs.saturating_mul(per_run.max(1));
    if total > MAX_TOTAL_RUNS {
        return Err(bad(format!(
            "--runs {runs}: {total} runs in all ({per_run} per run seed); at most {MAX_TOTAL_RUNS}"
        )));
    }
    Ok(runs)
}

/// The cores this process may use (1 when unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `--jobs N`: 0 (one per core) or at most the core count; more only with
/// `--force-jobs`, and never more than [`MAX_FORCED_JOBS`].
pub fn jobs(jobs: usize, force: bool) -> Result<usize, CliError> {
    let cores = cores();
    if jobs > MAX_FORCED_JOBS {
        return Err(bad(format!(
            "--jobs {jobs}: at most {MAX_FORCED_JOBS}, even with --force-jobs"
        )));
    }
    if jobs > cores && !force {
        return Err(bad(format!(
            "--jobs {jobs}: at most {cores} (the cores here); pass --force-jobs to allow up to {MAX_FORCED_JOBS}"
        )));
    }
    Ok(jobs)
}
