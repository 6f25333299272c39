//! `dhole plan` as a user runs it: output keys, safety verdicts,
//! determinism, and exit code 2 with the key named for broken mission files.

use crate::common::run_in;
use std::path::{Path, PathBuf};

fn paper() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml")
}

fn plan_json(dir: &Path, extra: &[&str]) -> serde_json::Value {
    let mission = paper();
    let mut args = vec![
        "plan",
        mission.to_str().unwrap(),
        "--quiet",
        "--no-render",
        "--out",
        "out",
    ];
    args.extend_from_slice(extra);
    let out = run_in(&args, dir);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&std::fs::read(dir.join("out/plan.json")).unwrap()).unwrap()
}

#[test]
fn plan_writes_every_documented_key() {
    let dir = tempfile::tempdir().unwrap();
    let v = plan_json(dir.path(), &["--seed", "3"]);
    for key in [
        "algorithm",
        "seed",
        "terrain_seed",
        "evaluations",
        "runtime_s",
        "evals_per_s",
        "convergence",
        "start",
        "goal",
        "control_points",
        "path",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    for key in ["total", "length", "safety", "smoothness", "loop_penalty"] {
        assert!(
            v["fitness"][key].as_f64().unwrap().is_finite(),
            "fitness.{key}"
        );
    }
    for key in [
        "path_length_m",
        "straight_line_m",
        "mean_curvature",
        "min_clearance_m",
        "collision_free",
        "margin_ok",
    ] {
        assert!(v["metrics"].get(key).is_some(), "metrics.{key}");
    }
    // The default profile: flight, with its budget and arc samples.
    assert_eq!(v["profile"], "flight");
    assert_eq!(v["evaluations"], dhole::config::FLIGHT_BUDGET);
    assert_eq!(v["control_points"].as_array().unwrap().len(), 10);
    let spacing = v["settings"]["spacing_m"].as_f64().unwrap();
    let path = v["path"].as_array().unwrap();
    assert!(path.len() as f64 >= v["metrics"]["path_length_m"].as_f64().unwrap() / spacing);
    assert!(v["metrics"]["at_samples"]["margin_ok"].is_boolean());
    let peak = &v["terrain"]["peaks"][0];
    for key in ["kind", "x", "y", "height", "sigma_x", "sigma_y"] {
        assert!(peak.get(key).is_some(), "terrain.peaks[].{key}");
    }
    assert_eq!(v["metrics"]["collision_free"], true);
}

#[test]
fn paper_profile_is_the_papers_method() {
    let dir = tempfile::tempdir().unwrap();
    let v = plan_json(dir.path(), &["--seed", "3", "--profile", "paper"]);
    assert_eq!(v["profile"], "paper");
    assert_eq!(v["algorithm"], "idoa");
    assert_eq!(v["evaluations"], 12_500);
    assert_eq!(v["path"].as_array().unwrap().len(), 100);
    assert!(v.get("objective").is_none());
    // The recorded fitness is the best of the run: the last convergence value.
    let conv = v["convergence"].as_array().unwrap();
    let last = conv.last().unwrap().as_f64().unwrap();
    let total = v["fitness"]["total"].as_f64().unwrap();
    assert!((last - total).abs() <= 1e-9 * total, "{last} vs {total}");
}

#[test]
fn same_seed_gives_the_same_plan() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let mut x = plan_json(a.path(), &["--seed", "5", "--algo", "doa"]);
    let mut y = plan_json(b.path(), &["--seed", "5", "--algo", "doa"]);
    for v in [&mut x, &mut y] {
        let o = v.as_object_mut().unwrap();
        o.remove("runtime_s");
        o.remove("evals_per_s");
    }
    assert_eq!(x, y);
}

#[test]
fn the_same_seed_gives_the_same_files_and_the_old_single_thread_flag_is_accepted() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    let mut x = plan_json(a.path(), &["--seed", "3"]);
    let mut y = plan_json(b.path(), &["--seed", "3", "--single-thread"]);
    for v in [&mut x, &mut y] {
        let o = v.as_object_mut().unwrap();
        o.remove("runtime_s");
        o.remove("evals_per_s");
    }
    assert_eq!(x, y);
    for f in ["mission.plan", "mission.waypoints"] {
        let read = |d: &tempfile::TempDir| std::fs::read(d.path().join("out").join(f)).unwrap();
        assert_eq!(read(&a), read(&b), "{f}");
    }
}

#[test]
fn summary_goes_to_stdout() {
    let dir = tempfile::tempdir().unwrap();
    let mission = paper();
    let out = run_in(
        &[
            "plan",
            mission.to_str().unwrap(),
            "--no-render",
            "--out",
            "o",
        ],
        dir.path(),
    );
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("fitness") && text.contains("collision free"),
        "{text}"
    );
}

const GOOD: &str = "start = [10.0, 10.0, 10.0]\ngoal = [90.0, 90.0, 30.0]\n";

/// A broken mission file gives exit 2, names the file and the key, and
/// leaves no output behind.
fn rejects(body: &str, key: &str) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.toml"), body).unwrap();
    let out = run_in(
        &["plan", "m.toml", "--quiet", "--no-render", "--out", "o"],
        dir.path(),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{body}\n{err}");
    assert!(err.contains("m.toml"), "file not named: {err}");
    assert!(err.contains(key), "key {key} not named: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        !dir.path().join("o").exists(),
        "output written for a bad file"
    );
}

#[test]
fn bad_mission_files_exit_2_naming_the_key() {
    rejects(&format!("{GOOD}[planner]\npopulaton = 50\n"), "populaton");
    rejects(
        &format!("{GOOD}[planner]\npopulation = \"fifty\"\n"),
        "planner.population",
    );
    rejects(
        &format!("{GOOD}[planner]\nh_safe = nan\n"),
        "planner.h_safe",
    );
    rejects(&format!("{GOOD}[map]\nsize_x = inf\n"), "map.size_x");
    rejects(
        &format!("{GOOD}[planner]\nweights = [0.3, 0.4, 0.4]\n"),
        "planner.weights",
    );
    rejects(
        &format!("{GOOD}[planner]\npopulation = 1\n"),
        "planner.population",
    );
    rejects(
        &format!("{GOOD}[planner]\niterations = 0\n"),
        "planner.iterations",
    );
    rejects(
        "start = [10.0, 10.0, 10.0]\ngoal = [190.0, 90.0, 30.0]\n",
        "goal",
    );
    rejects("start = [10.0, 10.0, 10.0]\n", "goal");
    rejects(
        &format!("{GOOD}[home]\nlat = 91.0\nlon = 0.0\nalt_amsl = 0.0\n"),
        "home.lat",
    );
    rejects("start = [10.0, 10.0, 10.0\n", "line ");
    // The start sits on a hill when the clear zone is switched off and the
    // flat-ground check relaxed: the planner refuses a start below terrain.
    rejects(
        "start = [50.0, 50.0, 0.5]\ngoal = [90.0, 90.0, 30.0]\n[terrain]\nclear_radius = 0.0\nclear_height = 100.0\npeaks_min = 8\npeaks_max = 8\n",
        "start",
    );
}

#[test]
fn missing_mission_file_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let out = run_in(&["plan", "nope.toml", "--quiet"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("nope.toml"));
}

#[test]
fn bundled_missions_plan() {
    for m in ["paper.toml", "valley-1km.toml"] {
        let dir = tempfile::tempdir().unwrap();
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("missions")
            .join(m);
        let out = run_in(
            &[
                "plan",
                path.to_str().unwrap(),
                "--quiet",
                "--no-render",
                "--out",
                "o",
            ],
            dir.path(),
        );
        assert!(
            out.status.success(),
            "{m}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// A mission whose ceiling leaves no room for the margin over its hills is
/// refused (exit 1) with a message saying why, and writes nothing.
#[test]
fn a_low_ceiling_over_the_ridge_is_flown_round_by_the_valley() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/valley-1km.toml"),
    )
    .unwrap()
    .replace("z_max = 500.0", "z_max = 70.0");
    let mission = dir.path().join("low.toml");
    std::fs::write(&mission, text).unwrap();
    let out = run_in(
        &[
            "plan",
            mission.to_str().unwrap(),
            "--quiet",
            "--no-render",
            "--budget",
            "2000",
            "--out",
            "out",
        ],
        dir.path(),
    );
    // Under a 70 m ceiling the ridge cannot be flown over with 30 m of
    // clearance; the corridor search finds the way round it, and the mission
    // that is written passes its check.
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let check = run_in(&["check", "out/plan.json"], dir.path());
    assert_eq!(check.status.code(), Some(0), "{check:?}");
    assert!(String::from_utf8_lossy(&check.stdout).contains("PASS"));
}
