//! Helpers shared by the integration tests: the mock and peer vehicles
//! (`link`), ArduCopter SITL (`sitl`), picture checks (`render`) and DEM
//! files made on the fly (`dem`); and [`dhole`], the one way a test runs
//! the dhole binary.

pub mod dem;
pub mod link;
pub mod render;
pub mod sitl;

use std::process::Command;

/// Path of the dhole binary under test (for a script or wrapper that runs
/// it itself; a test that runs it builds [`dhole`]).
pub const DHOLE: &str = env!("CARGO_BIN_EXE_dhole");

/// A command running the dhole binary under test, with the environment
/// every test runs it in: no colour, and no fault injection
/// (`DHOLE_FAULT_WRITE`) inherited from the caller (a test that wants a
/// fault sets it on the command).
pub fn dhole() -> Command {
    dhole_at(DHOLE)
}

/// [`dhole`] for another build of it at `bin` (a soak test's copy).
pub fn dhole_at(bin: &str) -> Command {
    let mut cmd = Command::new(bin);
    cmd.env("NO_COLOR", "1").env_remove("DHOLE_FAULT_WRITE");
    cmd
}

/// [`dhole`] with `args`, run in `dir`, to completion.
pub fn run_in(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    dhole()
        .args(args)
        .current_dir(dir)
        .output()
        .expect("run dhole")
}

/// `cmd` run to completion with its standard output and error captured,
/// killed after `limit`: a run that hangs (a link that never answers)
/// fails the test instead of holding it up.
pub fn output_within(cmd: &mut Command, limit: std::time::Duration) -> std::process::Output {
    use std::process::Stdio;
    let what = format!("{cmd:?}");
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("run {what}: {e}"));
    let start = std::time::Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("{what} did not finish within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.wait_with_output().expect("output")
}

/// [`run_in`], killed after `limit` ([`output_within`]).
pub fn run_limited(
    args: &[&str],
    dir: &std::path::Path,
    limit: std::time::Duration,
) -> std::process::Output {
    output_within(dhole().args(args).current_dir(dir), limit)
}

/// A finished command's standard output then standard error, as text.
pub fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// missions/paper.toml with a small budget (60 iterations) and the keys of
/// `extra` (TOML) added to its `[vehicle]` table, written to `dir/name`.
pub fn paper_with_vehicle(dir: &std::path::Path, name: &str, extra: &str) -> std::path::PathBuf {
    let repo = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let paper = std::fs::read_to_string(repo.join("missions/paper.toml")).unwrap();
    let mut doc: toml::Table = toml::from_str(&paper).unwrap();
    doc["planner"]
        .as_table_mut()
        .unwrap()
        .insert("iterations".into(), toml::Value::Integer(60));
    let more: toml::Table = toml::from_str(extra).unwrap();
    doc["vehicle"].as_table_mut().unwrap().extend(more);
    let path = dir.join(name);
    std::fs::write(&path, toml::to_string(&doc).unwrap()).unwrap();
    path
}
