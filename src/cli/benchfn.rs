//! `dhole benchfn`: the paper's Table 2 study (N = 80, T = 1000) on the
//! benchmark functions, unshifted and shifted; prints the table and writes
//! DIR/benchfn.md, DIR/benchfn.json and DIR/convergence/FUNCTION.csv.

use super::shared::files::{to_json, write};
use super::shared::limits;
use super::CliError;
use clap::Args as ClapArgs;
use dhole::config::Algorithm;
use dhole::experiment::benchfn::{self, BenchSpec};
use dhole::experiment::tables;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::PathBuf;
use std::process::ExitCode;

/// Run the benchmark-function study and write its tables to DIR.
#[derive(ClapArgs)]
pub struct Args {
    /// Runs per (function, algorithm); run r uses seed `--seed + r`.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// First run seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Algorithms, comma-separated, in report order.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "idoa,doa,pso,ga,aco"
    )]
    pub algos: Vec<Algorithm>,
    /// Population size N (the paper: 80).
    #[arg(long, default_value_t = 80)]
    pub population: usize,
    /// Iterations T; the budget is N * T evaluations (the paper: 1000).
    #[arg(long, default_value_t = 1000)]
    pub iterations: usize,
    /// Only the functions whose label contains this text (e.g. `rastrigin`,
    /// `30D`, `shifted`).
    #[arg(long)]
    pub only: Option<String>,
    /// Worker threads (0: one per core; at most the core count unless
    /// --force-jobs).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Allow --jobs above the core count (up to 256).
    #[arg(long)]
    pub force_jobs: bool,
    /// Output directory.
    #[arg(long, default_value = "out/benchfn")]
    pub out: PathBuf,
    /// No progress bar and no table on stdout.
    #[arg(long, short)]
    pub quiet: bool,
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let bad = |m: String| CliError::bad_input(anyhow::anyhow!(m));
    if args.runs == 0 || args.population < 2 || args.iterations == 0 {
        return Err(bad(
            "--runs and --iterations must be at least 1, --population at least 2".into(),
        ));
    }
    limits::jobs(args.jobs, args.force_jobs)?;
    let budget = (args.population as u64).saturating_mul(args.iterations as u64);
    if budget > limits::MAX_BUDGET {
        return Err(bad(format!(
            "--population {} x --iterations {}: {budget} evaluations per run; at most {}",
            args.population,
            args.iterations,
            limits::MAX_BUDGET
        )));
    }
    let mut spec = BenchSpec::paper(args.algos.clone());
    spec.runs = args.runs;
    spec.first_seed = args.seed;
    spec.population = args.population;
    spec.iterations = args.iterations;
    spec.jobs = args.jobs;
    if let Some(only) = &args.only {
        let needle = only.to_lowercase();
        spec.functions
            .retain(|f| f.label().to_lowercase().contains(&needle));
        if spec.functions.is_empty() {
            return Err(bad(format!("--only {only}: no function label contains it")));
        }
    }
    limits::runs(args.runs, spec.functions.len() * spec.algorithms.len())?;
    let total = (spec.functions.len() * spec.algorithms.len() * spec.runs) as u64;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("{spinner} run {pos}/{len} {wide_bar} {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    };
    let outcome = benchfn::benchfn(&spec, &|| bar.inc(1)).map_err(|e| match e {
        dhole::experiment::ExperimentError::Pool { .. } => CliError::failed(e),
        _ => CliError::bad_input(e),
    })?;
    bar.finish_and_clear();

    let md = tables::benchfn_md(&outcome.summary);
    write(&args.out.join("benchfn.md"), md.as_bytes())?;
    write(&args.out.join("benchfn.json"), &to_json(&outcome.summary)?)?;
    for (stem, rows) in &outcome.convergence {
        write(
            &args.out.join("convergence").join(format!("{stem}.csv")),
            tables::convergence_csv(rows).as_bytes(),
        )?;
    }
    if !args.quiet {
        println!("{md}");
        println!("wrote {}", args.out.display());
    }
    Ok(ExitCode::SUCCESS)
}
