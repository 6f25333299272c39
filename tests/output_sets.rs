//! `dhole plan` replaces its output set (plan.json, mission.plan,
//! mission.waypoints) whole or not at all: a failed write of any one file,
//! a directory in the way, or SIGINT/SIGTERM at any moment leaves either
//! the complete old set or the complete new one, and never a staging or
//! temporary file. The write failures are injected with the documented
//! test hooks DHOLE_FAULT_WRITE / DHOLE_FAULT_RENAME (see src/atomic.rs).

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

const SET: [&str; 3] = ["mission.plan", "mission.waypoints", "plan.json"];

const MISSION: &str = r#"
name = "output-sets"
start = [10.0, 10.0, 10.0]
goal = [90.0, 90.0, 30.0]

[home]
lat = -35.363262
lon = 149.165237
alt_amsl = 584.0

[planner]
population = 20
iterations = 40
"#;

fn plan(mission: &Path, out: &Path, seed: u64, env: &[(&str, &str)]) -> Output {
    let mut cmd = crate::common::dhole();
    cmd.args([
        "plan",
        mission.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .args(["--seed", &seed.to_string(), "--no-render", "-q"]);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("run dhole plan")
}

/// Every entry of `dir`: name -> bytes (directories as empty).
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            let bytes = if e.path().is_dir() {
                Vec::new()
            } else {
                fs::read(e.path()).unwrap()
            };
            (name, bytes)
        })
        .collect()
}

/// The seed plan.json records (which run the set came from).
fn seed_of(plan_json: &[u8]) -> u64 {
    let v: serde_json::Value = serde_json::from_slice(plan_json).expect("plan.json parses");
    v["seed"].as_u64().expect("seed")
}

/// The mission files of a clean run with `seed`, and its time.
fn reference(mission: &Path, seed: u64) -> (BTreeMap<String, Vec<u8>>, Duration) {
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    let out = plan(mission, dir.path(), seed, &[]);
    let took = t.elapsed();
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    (contents(dir.path()), took)
}

/// `got` is exactly `want`'s set: the same names, the same mission files,
/// a plan.json of the same seed (its timings differ run to run).
fn is_set(got: &BTreeMap<String, Vec<u8>>, want: &BTreeMap<String, Vec<u8>>) -> bool {
    got.keys().eq(want.keys())
        && got.iter().all(|(k, v)| {
            if k == "plan.json" {
                seed_of(v) == seed_of(&want[k])
            } else {
                *v == want[k]
            }
        })
}

fn setup() -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let mission = dir.path().join("m.toml");
    fs::write(&mission, MISSION).unwrap();
    (dir, mission)
}

#[test]
fn a_failed_write_of_any_one_file_leaves_the_old_set() {
    let (dir, mission) = setup();
    let out = dir.path().join("out");
    assert_eq!(plan(&mission, &out, 1, &[]).status.code(), Some(0));
    let old = contents(&out);
    assert_eq!(old.keys().collect::<Vec<_>>(), SET);
    for hook in ["DHOLE_FAULT_WRITE", "DHOLE_FAULT_RENAME"] {
        for name in SET {
            let o = plan(&mission, &out, 2, &[(hook, name)]);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{hook}={name}: {err}");
            assert!(err.contains(name) && err.contains("injected"), "{err}");
            assert_eq!(contents(&out), old, "{hook}={name} changed the set");
        }
    }
    // The same run without a fault replaces the whole set.
    assert_eq!(plan(&mission, &out, 2, &[]).status.code(), Some(0));
    let new = contents(&out);
    assert_eq!(seed_of(&new["plan.json"]), 2);
    assert_ne!(new["mission.plan"], old["mission.plan"]);
}

#[test]
fn a_directory_in_the_way_of_any_file_leaves_the_rest_alone() {
    let (dir, mission) = setup();
    for name in SET {
        let out = dir.path().join(format!("out-{name}"));
        assert_eq!(plan(&mission, &out, 1, &[]).status.code(), Some(0));
        fs::remove_file(out.join(name)).unwrap();
        fs::create_dir(out.join(name)).unwrap();
        let before = contents(&out);
        let o = plan(&mission, &out, 2, &[]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(name) && err.contains("directory"), "{err}");
        assert_eq!(contents(&out), before, "{name}: the other files changed");
    }
}

/// A small deterministic generator for the signal times (SplitMix64).
fn next(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(unix)]
#[test]
fn sigint_or_sigterm_at_50_random_moments_never_leaves_a_mixed_set() {
    let (dir, mission) = setup();
    let (new, took) = reference(&mission, 2);
    let out = dir.path().join("out");
    assert_eq!(plan(&mission, &out, 1, &[]).status.code(), Some(0));
    let old = contents(&out);
    // Half the moments anywhere in the run, half in its last fifth and
    // just past it, where the files are written.
    let us = took.as_micros() as u64;
    let mut rng = 27;
    let (mut kept_old, mut got_new) = (0, 0);
    for i in 0..50u32 {
        let r = next(&mut rng);
        let at = Duration::from_micros(if i < 25 {
            r % (us * 12 / 10 + 1)
        } else {
            us * 8 / 10 + r % (us * 3 / 10 + 1)
        });
        let sig = if i.is_multiple_of(2) {
            libc::SIGINT
        } else {
            libc::SIGTERM
        };
        let mut child = crate::common::dhole()
            .args([
                "plan",
                mission.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--seed", "2", "--no-render", "-q"])
            .spawn()
            .unwrap();
        std::thread::sleep(at);
        // SAFETY: kill(2) on our own child's pid.
        unsafe {
            libc::kill(child.id() as libc::pid_t, sig);
        }
        child.wait().unwrap();
        let got = contents(&out);
        if is_set(&got, &old) {
            kept_old += 1;
        } else if is_set(&got, &new) {
            got_new += 1;
            // Back to the old set for the next round.
            assert_eq!(plan(&mission, &out, 1, &[]).status.code(), Some(0));
        } else {
            panic!(
                "signal {sig} after {at:?}: neither the old nor the new set: {:?}",
                got.keys().collect::<Vec<_>>()
            );
        }
    }
    eprintln!("{kept_old} runs kept the old set, {got_new} completed the new one");
}

#[test]
fn compare_and_export_leave_the_old_outputs_when_a_write_fails() {
    let (dir, mission) = setup();
    let out = dir.path().join("cmp");
    let compare = |seed: &str, env: &[(&str, &str)]| {
        let mut cmd = crate::common::dhole();
        cmd.args([
            "compare",
            mission.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--algos", "idoa,pso", "--runs", "1", "--budget", "200"])
        .args(["--seed", seed, "--no-render", "-q"]);
        for (k, v) in env {
            cmd.env(k, v);
        }
        cmd.output().unwrap()
    };
    assert_eq!(compare("1", &[]).status.code(), Some(0));
    let old = contents(&out);
    for name in ["results.csv", "summary.md", "idoa.plan.json"] {
        let o = compare("5", &[("DHOLE_FAULT_RENAME", name)]);
        assert_eq!(o.status.code(), Some(2), "{name}: {o:?}");
        assert_eq!(contents(&out), old, "{name}: compare changed its outputs");
    }
    // export: one file, the old one kept.
    let p = dir.path().join("p");
    assert_eq!(plan(&mission, &p, 1, &[]).status.code(), Some(0));
    let target = dir.path().join("x.geojson");
    fs::write(&target, "old").unwrap();
    let o = crate::common::dhole()
        .args(["export", p.join("plan.json").to_str().unwrap(), "-o"])
        .arg(&target)
        .env("DHOLE_FAULT_WRITE", "x.geojson")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{o:?}");
    assert_eq!(fs::read(&target).unwrap(), b"old");
    assert_eq!(
        contents(dir.path()).len(),
        4,
        "{:?}",
        contents(dir.path()).keys()
    );
}
