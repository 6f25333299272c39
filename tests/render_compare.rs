//! `dhole render` on a `dhole compare` output folder: every algorithm's best
//! path and convergence overlaid, one colour each, each in the legend.
//!
//! The folder is built here (best/ALGO.plan.json from `dhole plan`, a
//! convergence.csv and results.csv in the compare layout) so the renderer is
//! tested on its own.

use crate::common::render as render_common;

use render_common::{dhole, paper_plan, read_png, run_ok};
use serde_json::Value;
use std::ffi::OsStr;
use std::fmt::Write as _;
use std::path::Path;

/// Series colours of the first two algorithms (src/render/mod.rs).
const BLUE: [u8; 3] = [0, 90, 220];
const ORANGE: [u8; 3] = [230, 110, 0];

fn compare_folder(dir: &Path) {
    let best = dir.join("best");
    std::fs::create_dir_all(&best).unwrap();
    let mut conv = String::from("algorithm,evaluations,mean_best,std_best,min_best,max_best\n");
    let mut results = String::from(
        "algorithm,terrain_seed,seed,evaluations,fitness_total,path_length_m,mean_curvature,min_clearance_m,collision_free,margin_ok,runtime_s\n",
    );
    for algo in ["idoa", "doa"] {
        let plan = paper_plan(algo);
        std::fs::copy(&plan, best.join(format!("{algo}.plan.json"))).unwrap();
        let p: Value = serde_json::from_slice(&std::fs::read(&plan).unwrap()).unwrap();
        let trace: Vec<f64> = p["convergence"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let evals = p["evaluations"].as_f64().unwrap();
        for (i, v) in trace.iter().enumerate() {
            let e = evals * (i + 1) as f64 / trace.len() as f64;
            writeln!(
                conv,
                "{algo},{e:.0},{v},{},{},{}",
                v * 0.05,
                v * 0.95,
                v * 1.1
            )
            .unwrap();
        }
        let m = &p["metrics"];
        writeln!(
            results,
            "{algo},1,1,{evals},{},{},{},{},{},{},{}",
            p["fitness"]["total"],
            m["path_length_m"],
            m["mean_curvature"],
            m["min_clearance_m"],
            m["collision_free"],
            m["margin_ok"],
            p["runtime_s"]
        )
        .unwrap();
    }
    std::fs::write(dir.join("convergence.csv"), conv).unwrap();
    std::fs::write(dir.join("results.csv"), results).unwrap();
    std::fs::write(dir.join("summary.json"), "{}").unwrap();
}

fn render(input: &Path, out: &Path, view: &str) {
    let args: Vec<&OsStr> = vec![
        "render".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--view".as_ref(),
        view.as_ref(),
    ];
    run_ok(&args);
}

#[test]
fn every_view_of_a_compare_folder_lists_every_algorithm() {
    let dir = tempfile::tempdir().unwrap();
    compare_folder(dir.path());
    let legends: [(&str, &[&str]); 6] = [
        ("3d", &[">\nIDOA\n</text>", ">\nDOA\n</text>"]),
        ("top", &[">\nIDOA\n</text>", ">\nDOA\n</text>"]),
        (
            "profile",
            &["IDOA (min ", "DOA (min ", "height above terrain (m)"],
        ),
        ("curvature", &["IDOA (mean ", "DOA (mean "]),
        (
            "convergence",
            &[
                "IDOA (final ",
                "DOA (final ",
                "mean ± std",
                "mean best fitness over runs",
            ],
        ),
        ("overview", &["IDOA vs DOA", "best fitness: IDOA "]),
    ];
    for (view, words) in legends {
        let out = dir.path().join(format!("{view}.svg"));
        render(dir.path(), &out, view);
        let svg = std::fs::read_to_string(&out).unwrap();
        for w in words {
            assert!(svg.contains(w), "{view}: SVG lacks `{w}`");
        }
    }
}

#[test]
fn a_compare_folder_overlays_each_path_in_its_own_colour() {
    let dir = tempfile::tempdir().unwrap();
    compare_folder(dir.path());
    for view in ["top", "3d", "overview"] {
        let out = dir.path().join(format!("{view}.png"));
        render(dir.path(), &out, view);
        let pic = read_png(&out);
        let count = |c: [u8; 3]| {
            (0..pic.height)
                .flat_map(|y| (0..pic.width).map(move |x| (x, y)))
                .filter(|&(x, y)| pic.rgb(x, y) == c)
                .count()
        };
        // Far more than a legend swatch: the whole path is drawn.
        assert!(count(BLUE) > 400, "{view}: IDOA path");
        assert!(count(ORANGE) > 400, "{view}: DOA path");
    }
}

#[test]
fn a_folder_without_best_plans_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("best")).unwrap();
    let out = dir.path().join("x.png");
    let o = dhole(&[
        "render".as_ref(),
        dir.path().as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("best") && err.contains("compare"), "{err}");
}

/// `dhole compare` draws convergence.png and paths.png into its folder
/// unless `--no-render`.
#[test]
fn compare_writes_convergence_and_paths_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let mission = render_common::paper_mission();
    let run = |out: &Path, extra: &[&str]| {
        let mut args: Vec<&OsStr> = vec![
            "compare".as_ref(),
            mission.as_os_str(),
            "--algos".as_ref(),
            "idoa,doa".as_ref(),
            "--runs".as_ref(),
            "2".as_ref(),
            "--budget".as_ref(),
            "600".as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
            "--quiet".as_ref(),
        ];
        args.extend(extra.iter().map(|s| OsStr::new(*s)));
        run_ok(&args);
    };
    let out = dir.path().join("cmp");
    run(&out, &[]);
    for (name, size) in [("convergence.png", (1200, 900)), ("paths.png", (1200, 900))] {
        let pic = read_png(&out.join(name));
        assert_eq!((pic.width, pic.height), size, "{name}");
        assert!(pic.distinct_colours() > 50, "{name}");
    }
    let paths = read_png(&out.join("paths.png"));
    let has =
        |c: [u8; 3]| (0..paths.height).any(|y| (0..paths.width).any(|x| paths.rgb(x, y) == c));
    assert!(has(BLUE) && has(ORANGE), "both best paths drawn");

    let bare = dir.path().join("bare");
    run(&bare, &["--no-render"]);
    assert!(bare.join("results.csv").exists());
    assert!(!bare.join("convergence.png").exists());
    assert!(!bare.join("paths.png").exists());
}
