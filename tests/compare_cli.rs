//! `dhole compare` and `dhole benchfn` end to end: the files other tools
//! read (results.csv, summary.json, convergence.csv, best/*.plan.json,
//! benchfn tables) exist with their columns, the summary agrees with the
//! per-run rows, and the thread count does not change the numbers.
//!
//! The comparison runs with `--budget 2000` instead of the mission's 12 500
//! evaluations to keep the debug-build test short; the files are the same.

use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

const ALGOS: [&str; 5] = ["idoa", "doa", "ga", "aco", "pso"];
const BUDGET: u64 = 2000;

fn dhole(args: &[&str]) -> std::process::Output {
    let out = crate::common::dhole()
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run dhole");
    assert!(
        out.status.success(),
        "dhole {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn compare(dir: &Path, jobs: &str) {
    dhole(&[
        "compare",
        "missions/paper.toml",
        "--runs",
        "2",
        "--terrain-seeds",
        "1",
        "--budget",
        &BUDGET.to_string(),
        "--jobs",
        jobs,
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
}

/// results.csv as header + rows of named fields.
fn read_csv(path: &Path) -> (Vec<String>, Vec<BTreeMap<String, String>>) {
    let text = std::fs::read_to_string(path).expect("read csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "row {l}");
            header
                .iter()
                .cloned()
                .zip(cells.into_iter().map(String::from))
                .collect()
        })
        .collect();
    (header, rows)
}

fn f(row: &BTreeMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|_| panic!("{key} = {}", row[key]))
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

#[test]
fn compare_writes_every_file_and_the_summary_matches_the_rows() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("out");
    compare(&dir, "2");

    let (header, rows) = read_csv(&dir.join("results.csv"));
    assert_eq!(
        header.join(","),
        "algorithm,terrain_seed,seed,evaluations,fitness_total,fitness_length,fitness_safety,\
         fitness_smoothness,fitness_loop_penalty,path_length_m,mean_curvature,min_clearance_m,\
         collision_free,margin_ok,straight_line_m,mission_passed,mission_max_lift_m,turnbacks_cut,\
         runtime_s"
    );
    assert_eq!(rows.len(), 10);
    // Sorted by (algorithm in --algos order, terrain seed, seed).
    let keys: Vec<(String, String)> = rows
        .iter()
        .map(|r| (r["algorithm"].clone(), r["seed"].clone()))
        .collect();
    let want: Vec<(String, String)> = ALGOS
        .iter()
        .flat_map(|a| [(a.to_string(), "1".into()), (a.to_string(), "2".into())])
        .collect();
    assert_eq!(keys, want);
    for r in &rows {
        assert_eq!(r["evaluations"], BUDGET.to_string());
        assert_eq!(r["terrain_seed"], "1");
        assert!(["true", "false"].contains(&r["collision_free"].as_str()));
    }

    let summary: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["budget"], BUDGET);
    let algos = summary["algorithms"].as_array().unwrap();
    assert_eq!(algos.len(), 5);
    for (a, s) in ALGOS.iter().zip(algos) {
        assert_eq!(s["algorithm"], *a);
        let mine: Vec<_> = rows.iter().filter(|r| r["algorithm"] == *a).collect();
        let fit: Vec<f64> = mine.iter().map(|r| f(r, "fitness_total")).collect();
        let mean = (fit[0] + fit[1]) / 2.0;
        let std = (fit[0] - fit[1]).abs() / 2f64.sqrt();
        let fs = &s["fitness"];
        assert_eq!(fs["n"], 2);
        assert!(close(fs["mean"].as_f64().unwrap(), mean), "{a} mean");
        assert!(close(fs["median"].as_f64().unwrap(), mean), "{a} median");
        assert!(close(fs["std"].as_f64().unwrap(), std), "{a} std");
        assert!(close(fs["best"].as_f64().unwrap(), fit[0].min(fit[1])));
        assert!(close(fs["worst"].as_f64().unwrap(), fit[0].max(fit[1])));
        let len = mine.iter().map(|r| f(r, "path_length_m")).sum::<f64>() / 2.0;
        assert!(close(s["mean_path_length_m"].as_f64().unwrap(), len));
        let curv = mine.iter().map(|r| f(r, "mean_curvature")).sum::<f64>() / 2.0;
        assert!(close(s["mean_curvature"].as_f64().unwrap(), curv));
        let cf = mine
            .iter()
            .filter(|r| r["collision_free"] == "true")
            .count() as f64
            / 2.0;
        assert!(close(s["collision_free_rate"].as_f64().unwrap(), cf));
        let mo = mine.iter().filter(|r| r["margin_ok"] == "true").count() as f64 / 2.0;
        assert!(close(s["margin_ok_rate"].as_f64().unwrap(), mo));
        let rt = mine.iter().map(|r| f(r, "runtime_s")).sum::<f64>() / 2.0;
        assert!(close(s["mean_runtime_s"].as_f64().unwrap(), rt));
        if *a == "idoa" {
            assert!(s["vs_idoa"].is_null());
        } else {
            let p = s["vs_idoa"]["p"].as_f64().unwrap();
            assert!(p > 0.0 && p <= 1.0);
        }

        // The best plan is the run with the lowest fitness, as a full plan.json.
        let best: Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("best").join(format!("{a}.plan.json"))).unwrap(),
        )
        .unwrap();
        assert_eq!(best["algorithm"], *a);
        assert!(close(
            best["fitness"]["total"].as_f64().unwrap(),
            fit[0].min(fit[1])
        ));
        assert_eq!(best["control_points"].as_array().unwrap().len(), 10);
        assert_eq!(best["path"].as_array().unwrap().len(), 100);
    }
    let d = &summary["idoa_vs_doa"];
    let fit_of = |a: &str| -> Vec<f64> {
        rows.iter()
            .filter(|r| r["algorithm"] == a)
            .map(|r| f(r, "fitness_total"))
            .collect()
    };
    let (i, o) = (fit_of("idoa"), fit_of("doa"));
    let (bi, bd) = (i[0].min(i[1]), o[0].min(o[1]));
    assert!(close(
        d["fitness_best_pct"].as_f64().unwrap(),
        (bd - bi) / bd * 100.0
    ));
    assert_eq!(d["paper_pct"][0], 12.34);

    // Convergence: every budget/250 evaluations per algorithm, ending at the
    // budget with the mean of the runs' final fitness.
    let (header, conv) = read_csv(&dir.join("convergence.csv"));
    assert_eq!(
        header.join(","),
        "algorithm,evaluations,mean_best,std_best,min_best,max_best"
    );
    assert_eq!(conv.len(), 5 * 250);
    for (a, s) in ALGOS.iter().zip(algos) {
        let mine: Vec<_> = conv.iter().filter(|r| r["algorithm"] == *a).collect();
        assert_eq!(mine.len(), 250);
        assert_eq!(mine[0]["evaluations"], (BUDGET / 250).to_string());
        let last = mine.last().unwrap();
        assert_eq!(last["evaluations"], BUDGET.to_string());
        assert!(close(
            f(last, "mean_best"),
            s["fitness"]["mean"].as_f64().unwrap()
        ));
        assert!(mine
            .windows(2)
            .all(|w| f(w[1], "mean_best") <= f(w[0], "mean_best")));
    }

    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    for a in ALGOS {
        assert!(md.contains(&format!("| {a} |")), "summary.md lists {a}");
    }
    assert!(md.contains("12.34 %") && md.contains("10.58 %") && md.contains("45.28 %"));

    // One thread gives the same numbers (runtimes aside).
    let dir1 = tmp.path().join("out1");
    compare(&dir1, "1");
    let strip = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| l.rsplit_once(',').map_or(l, |(head, _)| head).to_string())
            .collect()
    };
    assert_eq!(
        strip(&dir.join("results.csv")),
        strip(&dir1.join("results.csv"))
    );
    assert_eq!(
        std::fs::read(dir.join("convergence.csv")).unwrap(),
        std::fs::read(dir1.join("convergence.csv")).unwrap()
    );
}

#[test]
fn compare_rejects_bad_seed_lists_with_exit_2() {
    let out = crate::common::dhole()
        .args([
            "compare",
            "missions/paper.toml",
            "--terrain-seeds",
            "5-1",
            "--out",
            "/nonexistent",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("5-1"));
}

#[test]
fn benchfn_prints_shifted_and_unshifted_rows_and_writes_its_files() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("bench");
    // Tiny settings: N = 10, T = 10 (100 evaluations), 2 runs.
    let out = dhole(&[
        "benchfn",
        "--runs",
        "2",
        "--population",
        "10",
        "--iterations",
        "10",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let labels = [
        "schwefel2.26 1D",
        "schaffer4 2D",
        "schwefel2.26 3D",
        "rastrigin 6D",
        "rastrigin 30D",
        "rastrigin 50D",
    ];
    for l in labels {
        for a in ["idoa", "doa", "pso", "ga", "aco"] {
            assert!(stdout.contains(&format!("| {l} | {a} |")), "{l} {a}");
            assert!(
                stdout.contains(&format!("| {l} shifted | {a} |")),
                "{l} shifted {a}"
            );
        }
    }
    let md = std::fs::read_to_string(dir.join("benchfn.md")).unwrap();
    assert!(stdout.contains(md.trim_end()));
    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("benchfn.json")).unwrap()).unwrap();
    assert_eq!(json["budget"], 100);
    let rows = json["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 60);
    for r in rows {
        let e = &r["error"];
        assert_eq!(e["n"], 2);
        let (b, m, w) = (
            e["best"].as_f64().unwrap(),
            e["mean"].as_f64().unwrap(),
            e["worst"].as_f64().unwrap(),
        );
        assert!(0.0 <= b && b <= m && m <= w, "{r}");
    }
    let conv = std::fs::read_dir(dir.join("convergence")).unwrap().count();
    assert_eq!(conv, 12);
    let (header, c) = read_csv(&dir.join("convergence").join("rastrigin_30d_shifted.csv"));
    assert_eq!(
        header.join(","),
        "algorithm,evaluations,mean_best,std_best,min_best,max_best"
    );
    // 100 evaluations: a checkpoint at each of them, for 5 algorithms.
    assert_eq!(c.len(), 500);
}
