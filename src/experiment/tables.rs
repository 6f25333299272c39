//! The files an experiment writes, as text: results.csv, convergence.csv,
//! summary.md for `dhole compare`, and the Table 2 markdown for `dhole
//! benchfn`. Column names are a contract with `dhole render`, which reads
//! these files: change them only together.
//!
//! CSV floats use Rust's shortest round-trip form, so a reader parsing
//! results.csv gets back exactly the numbers the summary was computed from.

use super::benchfn::{BenchRow, BenchSummary};
use super::compare::{CompareSummary, RunRecord};
use super::ConvergenceRow;
use std::fmt::Write as _;

/// Header of results.csv.
pub(crate) const RESULTS_HEADER: &str = "algorithm,terrain_seed,seed,evaluations,fitness_total,\
fitness_length,fitness_safety,fitness_smoothness,fitness_loop_penalty,path_length_m,\
mean_curvature,min_clearance_m,collision_free,margin_ok,straight_line_m,mission_passed,\
mission_max_lift_m,turnbacks_cut,runtime_s";

/// Header of every convergence CSV.
pub(crate) const CONVERGENCE_HEADER: &str =
    "algorithm,evaluations,mean_best,std_best,min_best,max_best";

/// results.csv: one row per run.
pub fn results_csv(runs: &[RunRecord]) -> String {
    let mut s = String::with_capacity(200 * (runs.len() + 1));
    s.push_str(RESULTS_HEADER);
    s.push('\n');
    for r in runs {
        let p = &r.plan;
        let (f, m) = (&p.fitness, &p.metrics);
        let mc = p.mission_check.as_ref();
        // Writing into a String cannot fail.
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            p.algorithm,
            p.terrain_seed,
            p.seed,
            p.evaluations,
            f.total,
            f.length,
            f.safety,
            f.smoothness,
            f.loop_penalty,
            m.path_length_m,
            m.mean_curvature,
            m.min_clearance_m,
            m.collision_free,
            m.margin_ok,
            m.straight_line_m,
            mc.map_or(String::new(), |c| c.passed.to_string()),
            mc.map_or(String::new(), |c| c.max_lift_m.to_string()),
            mc.map_or(String::new(), |c| c.turnbacks_cut.to_string()),
            p.runtime_s,
        );
    }
    s
}

/// A convergence CSV.
pub fn convergence_csv(rows: &[ConvergenceRow]) -> String {
    let mut s = String::with_capacity(60 * (rows.len() + 1));
    s.push_str(CONVERGENCE_HEADER);
    s.push('\n');
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            r.algorithm, r.evaluations, r.mean_best, r.std_best, r.min_best, r.max_best
        );
    }
    s
}

/// `1-5,7,9-10` for a list of integers (in the given order).
pub fn ranges(v: &[u64]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        parts.push(if j > i {
            format!("{}-{}", v[i], v[j])
        } else {
            v[i].to_string()
        });
        i = j + 1;
    }
    parts.join(",")
}

fn pct(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.2} %")
    } else {
        "-".into()
    }
}

fn num(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".into()
    }
}

fn sci(x: f64) -> String {
    if x.is_finite() {
        format!("{x:.3e}")
    } else {
        "-".into()
    }
}

/// summary.md.
pub fn summary_md(s: &CompareSummary) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Comparison on mission `{}`\n\nBudget {} fitness evaluations per run; terrain seeds {}; \
         run seeds {} ({} runs per algorithm).\n",
        s.mission,
        s.budget,
        ranges(&s.terrain_seeds),
        ranges(&s.seeds),
        s.terrain_seeds.len() * s.seeds.len()
    );
    o.push_str(
        "| algorithm | runs | best | mean | std | median | worst | mean length (m) | \
         mean curvature (1/m) | collision free | margin ok | median length / straight line | \
         clean missions | mean runtime (s) | p vs IDOA |\n",
    );
    o.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for a in &s.algorithms {
        let f = &a.fitness;
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            a.algorithm,
            a.runs,
            num(f.best, 3),
            num(f.mean, 3),
            num(f.std, 3),
            num(f.median, 3),
            num(f.worst, 3),
            num(a.mean_path_length_m, 2),
            num(a.mean_curvature, 4),
            pct(100.0 * a.collision_free_rate),
            pct(100.0 * a.margin_ok_rate),
            num(a.median_length_ratio, 4),
            a.clean_mission_rate
                .map_or("-".to_string(), |r| pct(100.0 * r)),
            num(a.mean_runtime_s, 3),
            a.vs_idoa.map_or("-".to_string(), |t| sci(t.p)),
        );
    }
    o.push_str(
        "\nFitness is F of Eq. 2 under the paper profile and the flight objective under the \
         flight profile (lower is better). Collision free and margin ok are judged on the whole \
         curve. Clean missions: the mission made from the plan needed at most 1 m of lift and \
         no cut turn-back. p vs IDOA: two-sided Wilcoxon rank-sum \
         test of the fitness against IDOA's (normal approximation with tie and continuity \
         corrections).\n",
    );
    if let Some(d) = &s.idoa_vs_doa {
        let _ = writeln!(
            o,
            "\n## IDOA against DOA\n\nReduction (DOA - IDOA) / DOA; positive means IDOA is lower.\n\n\
             | measure | ours | paper |\n|---|---:|---:|\n\
             | best fitness | {} | {} |\n\
             | mean fitness | {} | - |\n\
             | median fitness | {} | - |\n\
             | path length of the best runs | {} | {} |\n\
             | mean path length | {} | - |\n\
             | mean curvature of the best runs | {} | {} |\n\
             | mean curvature, mean over runs | {} | - |",
            pct(d.fitness_best_pct),
            pct(d.paper_pct[0]),
            pct(d.fitness_mean_pct),
            pct(d.fitness_median_pct),
            pct(d.length_best_run_pct),
            pct(d.paper_pct[1]),
            pct(d.length_mean_pct),
            pct(d.curvature_best_run_pct),
            pct(d.paper_pct[2]),
            pct(d.curvature_mean_pct),
        );
    }
    if !s.best_runs.is_empty() {
        let _ = writeln!(
            o,
            "\n## Best runs (terrain seed {}; files best/ALGO.plan.json)\n\n\
             | algorithm | seed | fitness | path length (m) | mean curvature (1/m) | f_safe |\n\
             |---|---:|---:|---:|---:|---:|",
            s.terrain_seeds[0]
        );
        for b in &s.best_runs {
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} | {} | {} |",
                b.algorithm,
                b.seed,
                num(b.fitness, 3),
                num(b.path_length_m, 2),
                num(b.mean_curvature, 4),
                num(b.safety, 3)
            );
        }
    }
    o
}

/// benchfn.md (also printed on stdout): f - f* per function and algorithm.
pub fn benchfn_md(s: &BenchSummary) -> String {
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Benchmark functions (paper Table 2)\n\nN = {}, T = {}: budget {} evaluations per run, \
         {} runs per (function, algorithm). Values are f - f* of the best point found \
         (f* = Schwefel 2.26's rounding floor {:.4e} per dimension, Schaffer N.4's 0.292579, \
         Rastrigin's 0). Shifted forms: f(x - o), offsets in `dhole::optim::testfns`.\n",
        s.population,
        s.iterations,
        s.budget,
        s.runs,
        crate::optim::testfns::Family::Schwefel.minimum(1),
    );
    o.push_str(
        "| function | algorithm | best | mean | std | median | worst | p vs IDOA |\n\
         |---|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for r in &s.rows {
        o.push_str(&bench_line(r));
    }
    o
}

fn bench_line(r: &BenchRow) -> String {
    let e = &r.error;
    format!(
        "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
        r.function,
        r.algorithm,
        sci(e.best),
        sci(e.mean),
        sci(e.std),
        sci(e.median),
        sci(e.worst),
        r.vs_idoa.map_or("-".to_string(), |t| sci(t.p)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_lists_compress_to_ranges() {
        assert_eq!(ranges(&[1, 2, 3, 5, 7, 8]), "1-3,5,7-8");
        assert_eq!(ranges(&[4]), "4");
        assert_eq!(ranges(&[]), "");
    }
}
