//! `dhole compare`: every algorithm on one mission over several terrain and
//! run seeds at the same evaluation budget; writes results.csv,
//! summary.json, summary.md, convergence.csv and best/ALGO.plan.json.

use super::shared::files::to_json;
use super::shared::limits;
use super::shared::progress::progress_bar;
use super::CliError;
use clap::Args as ClapArgs;
use dhole::config::{self, Algorithm, Profile};
use dhole::experiment::compare::{self, CompareSpec};
use dhole::experiment::tables;
use dhole::output::OutputSet;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Compare optimizers on MISSION and write the result tables to DIR.
#[derive(ClapArgs)]
pub struct Args {
    /// Mission file (TOML), e.g. missions/paper.toml.
    pub mission: PathBuf,
    /// Algorithms, comma-separated, in report order.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "idoa,doa,ga,aco,pso"
    )]
    pub algos: Vec<Algorithm>,
    /// Planner profile: `paper` (default) reproduces the paper's study;
    /// `flight` measures the planner `dhole plan` uses.
    #[arg(long, value_enum, default_value = "paper")]
    pub profile: Profile,
    /// Runs per (algorithm, terrain seed); run r uses seed `--seed + r`.
    #[arg(long, default_value_t = 30)]
    pub runs: usize,
    /// First run seed (default: the mission's planner.seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Terrain seeds: a range `1-10`, a list `1,3,5` or both `1-3,7`
    /// (default: the mission's terrain.seed).
    #[arg(long, value_parser = parse_seeds)]
    pub terrain_seeds: Option<SeedList>,
    /// Worker threads (0: one per core; at most the core count unless
    /// --force-jobs).
    #[arg(long, default_value_t = 0)]
    pub jobs: usize,
    /// Allow --jobs above the core count (up to 256).
    #[arg(long)]
    pub force_jobs: bool,
    /// Evaluation budget per run, overriding the mission's N * T (for quick
    /// checks; the paper's comparison uses the mission's budget).
    #[arg(long)]
    pub budget: Option<u64>,
    /// Output directory.
    #[arg(long, default_value = "out/compare")]
    pub out: PathBuf,
    /// No progress bar and no table on stdout.
    #[arg(long, short)]
    pub quiet: bool,
    /// Do not render convergence.png and paths.png.
    #[arg(long)]
    pub no_render: bool,
}

/// A parsed `--terrain-seeds` value.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedList(pub Vec<u64>);

/// Parse `1-10`, `1,3,5` or `1-3,7` (ranges inclusive, order kept,
/// repeats dropped).
pub fn parse_seeds(s: &str) -> Result<SeedList, String> {
    let mut out: Vec<u64> = Vec::new();
    for part in s.split(',').map(str::trim) {
        let num = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| format!("`{t}` is not a seed (a non-negative integer)"))
        };
        let (lo, hi) = match part.split_once('-') {
            Some((a, b)) => (num(a)?, num(b)?),
            None => {
                let v = num(part)?;
                (v, v)
            }
        };
        if hi < lo {
            return Err(format!("range `{part}` is empty (end below start)"));
        }
        if hi - lo >= 100_000 {
            return Err(format!("range `{part}` has more than 100000 seeds"));
        }
        for v in lo..=hi {
            if !out.contains(&v) {
                out.push(v);
            }
        }
    }
    Ok(SeedList(out))
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let mut cfg = config::load(&args.mission).map_err(CliError::bad_input)?;
    limits::jobs(args.jobs, args.force_jobs)?;
    let per_seed = args.algos.len() * args.terrain_seeds.as_ref().map_or(1, |s| s.0.len());
    limits::runs(args.runs, per_seed)?;
    if let Some(b) = args.budget {
        cfg.planner.budget = limits::budget(b)?;
    }
    if args.runs == 0 {
        return Err(CliError::bad_input(anyhow::anyhow!(
            "--runs must be at least 1"
        )));
    }
    let first = args.seed.unwrap_or(cfg.planner.seed);
    let seeds: Vec<u64> = (0..args.runs as u64)
        .map(|r| first.checked_add(r))
        .collect::<Option<_>>()
        .ok_or_else(|| CliError::bad_input(anyhow::anyhow!("--seed {first} + --runs overflows")))?;
    let spec = CompareSpec {
        algorithms: args.algos.clone(),
        terrain_seeds: args
            .terrain_seeds
            .map_or_else(|| vec![cfg.terrain.seed], |s| s.0),
        seeds,
        jobs: args.jobs,
        profile: args.profile,
    };
    let total = (spec.algorithms.len() * spec.terrain_seeds.len() * spec.seeds.len()) as u64;
    let bar = progress_bar(
        args.quiet,
        total,
        "{spinner} run {pos}/{len} {wide_bar} {eta} {msg}",
    );
    let outcome = compare::compare(&cfg, &spec, &|r| {
        bar.inc(1);
        bar.set_message(format!("{} seed {}", r.algorithm(), r.plan.seed));
    })
    .map_err(|e| match e {
        dhole::experiment::ExperimentError::Pool { .. } => CliError::failed(e),
        _ => CliError::bad_input(anyhow::anyhow!("{}: {e}", args.mission.display())),
    })?;
    bar.finish_and_clear();

    let out = &args.out;
    // One output set: the old results or the new ones, never a mix; the
    // old pictures go with the old set and are drawn anew below.
    let mut set = OutputSet::new();
    set.add(
        out.join("results.csv"),
        tables::results_csv(&outcome.runs).into_bytes(),
    )
    .add(
        out.join("convergence.csv"),
        tables::convergence_csv(&outcome.convergence).into_bytes(),
    )
    .add(out.join("summary.json"), to_json(&outcome.summary)?)
    .remove(out.join("convergence.png"))
    .remove(out.join("paths.png"));
    let md = tables::summary_md(&outcome.summary);
    set.add(out.join("summary.md"), md.clone().into_bytes());
    for p in &outcome.best {
        let name = format!("{}.plan.json", p.algorithm);
        set.add(out.join("best").join(name), to_json(p)?);
    }
    set.commit().map_err(CliError::bad_input)?;
    if !args.no_render {
        render_pictures(out)?;
    }
    if !args.quiet {
        println!("{md}");
        println!("wrote {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// DIR/convergence.png (mean and spread per algorithm) and DIR/paths.png
/// (every algorithm's best path on the map), drawn from the files just
/// written, exactly as `dhole render DIR` would.
fn render_pictures(dir: &Path) -> Result<(), CliError> {
    use dhole::render::{self, View};
    let scene = render::load(dir).map_err(CliError::failed)?;
    for (view, name) in [
        (View::Convergence, "convergence.png"),
        (View::Top, "paths.png"),
    ] {
        render::render_to_file(&scene, view, &dir.join(name), scene.default_size(view))
            .map_err(CliError::failed)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_lists() {
        assert_eq!(parse_seeds("1-4").unwrap().0, vec![1, 2, 3, 4]);
        assert_eq!(parse_seeds("1,3,5").unwrap().0, vec![1, 3, 5]);
        assert_eq!(parse_seeds("7, 1-2,2").unwrap().0, vec![7, 1, 2]);
        assert!(parse_seeds("3-1").is_err());
        assert!(parse_seeds("a").is_err());
        assert!(parse_seeds("1,").is_err());
        assert!(parse_seeds("-1").is_err());
    }
}
