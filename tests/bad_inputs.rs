//! The bad-input corpus: every broken file in tests/bad_inputs/ is run
//! through the real binary, the way a user would meet it, and must be
//! refused with exit 2 and a message naming the file, the position
//! (line/column, key or item) and the reason, with no panic and nothing
//! left behind. tests/good_inputs/ holds the look-alikes that must be
//! accepted (CRLF line ends and a byte-order mark, as Windows tools write).
//!
//! Each `NAME.EXT` in tests/bad_inputs/ has a `NAME.expected` beside it:
//!
//! ```text
//! position: line 4, field 9 (LATITUDE)
//! reason: latitude 91
//! ```
//!
//! both substrings of stderr. The command follows from the extension:
//! `dhole plan FILE --out OUT` for a mission .toml, `dhole check FILE
//! --mission missions/paper.toml` for a .plan / .waypoints, `dhole export
//! FILE -o OUT/mission.plan` for a plan.json (.json); a `command: check`
//! line runs `dhole check` instead.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn dhole() -> Command {
    crate::common::dhole()
}

/// A corpus file and what its error must say.
struct Case {
    file: PathBuf,
    /// `check` to run `dhole check` whatever the extension.
    check: bool,
    position: String,
    reason: String,
}

fn cases() -> Vec<Case> {
    let dir = root().join("tests/bad_inputs");
    let mut out = Vec::new();
    let mut names: Vec<PathBuf> = fs::read_dir(&dir)
        .expect("tests/bad_inputs exists")
        .map(|e| e.expect("readable dir entry").path())
        .collect();
    names.sort();
    for file in names {
        if file.extension().and_then(|e| e.to_str()) == Some("expected") {
            let input_exists = fs::read_dir(&dir).unwrap().any(|e| {
                let p = e.unwrap().path();
                p != file && p.file_stem() == file.file_stem()
            });
            assert!(input_exists, "{} has no input file", file.display());
            continue;
        }
        let expected = file.with_extension("expected");
        let text =
            fs::read_to_string(&expected).unwrap_or_else(|e| panic!("{}: {e}", expected.display()));
        let field = |name: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(name))
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
                .unwrap_or_else(|| panic!("{}: no `{name}` line", expected.display()))
        };
        out.push(Case {
            check: text.lines().any(|l| l.trim() == "command: check"),
            position: field("position:"),
            reason: field("reason:"),
            file,
        });
    }
    out
}

/// Every path under `dir`, relative, sorted.
fn tree(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            if p.is_dir() {
                stack.push(p);
            }
        }
    }
    out.sort();
    out
}

/// Run the command a user would for `input` (already inside `work`), from
/// `work`, writing any output under `work/out`.
fn run_on(input: &Path, work: &Path, force_check: bool) -> Output {
    let ext = match input.extension().and_then(|e| e.to_str()) {
        _ if force_check => "check",
        Some(e) => e,
        None => "",
    };
    let mut cmd = dhole();
    cmd.current_dir(work);
    match ext {
        "toml" => cmd
            .arg("plan")
            .arg(input)
            .arg("--out")
            .arg(work.join("out"))
            .args(["--quiet", "--no-render"]),
        "json" => cmd
            .arg("export")
            .arg(input)
            .arg("-o")
            .arg(work.join("out/mission.plan")),
        _ => cmd
            .arg("check")
            .arg(input)
            .arg("--mission")
            .arg(root().join("missions/paper.toml")),
    };
    cmd.output().expect("run dhole")
}

/// Copy a corpus file into a fresh work dir (so the check does not find
/// another plan.json beside it and output has a place to go).
fn stage(file: &Path) -> (tempfile::TempDir, PathBuf) {
    let work = tempfile::tempdir().unwrap();
    fs::create_dir(work.path().join("in")).unwrap();
    let input = work.path().join("in").join(file.file_name().unwrap());
    fs::copy(file, &input).unwrap();
    (work, input)
}

#[test]
fn every_bad_input_exits_2_naming_file_position_and_reason() {
    let cases = cases();
    assert!(cases.len() >= 40, "only {} cases", cases.len());
    let mut failures = Vec::new();
    for case in &cases {
        let (work, input) = stage(&case.file);
        let before = tree(work.path());
        let out = run_on(&input, work.path(), case.check);
        let stderr = String::from_utf8_lossy(&out.stderr);
        let name = case.file.file_name().unwrap().to_string_lossy();
        let mut problems = Vec::new();
        if out.status.code() != Some(2) {
            problems.push(format!("exit {:?}, expected 2", out.status.code()));
        }
        if stderr.contains("panicked") || stderr.contains("RUST_BACKTRACE") {
            problems.push("panicked".to_string());
        }
        if !stderr.contains(&input.display().to_string()) {
            problems.push(format!("does not name the file {}", input.display()));
        }
        if !stderr.contains(&case.position) {
            problems.push(format!("no position {:?}", case.position));
        }
        if !stderr.contains(&case.reason) {
            problems.push(format!("no reason {:?}", case.reason));
        }
        let after = tree(work.path());
        if after != before {
            problems.push(format!("left files behind: {after:?}"));
        }
        if !problems.is_empty() {
            failures.push(format!(
                "{name}: {}\n    stderr: {}",
                problems.join("; "),
                stderr.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad inputs misbehaved:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// The report `dhole check` prints, less its first line (which names the file).
fn report(stdout: &[u8]) -> String {
    String::from_utf8_lossy(stdout)
        .lines()
        .skip(1)
        .collect::<Vec<_>>()
        .join("\n")
}

/// Files that look odd but are what real tools write, and must be read
/// exactly as their plain originals: CRLF line ends (Mission Planner and
/// QGroundControl on Windows) and a UTF-8 byte-order mark (Notepad).
/// tests/good_inputs/sitl-square-*.EXT are copies of
/// missions/examples/sitl-square.EXT; small-*.toml are small missions.
#[test]
fn crlf_and_bom_look_alikes_read_like_their_originals() {
    let dir = root().join("tests/good_inputs");
    let mut files: Vec<PathBuf> = fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    assert!(files.len() >= 6, "only {} good inputs", files.len());
    for file in files {
        let (work, input) = stage(&file);
        let out = run_on(&input, work.path(), false);
        let stderr = String::from_utf8_lossy(&out.stderr);
        // Exit 1 is a verdict on the mission (a violation): the file was read.
        assert!(
            matches!(out.status.code(), Some(0 | 1)),
            "{}: exit {:?}\n{stderr}",
            file.display(),
            out.status.code()
        );
        let ext = input.extension().and_then(|e| e.to_str()).unwrap_or("");
        if ext == "toml" {
            assert!(
                work.path().join("out/plan.json").is_file(),
                "{}",
                file.display()
            );
            continue;
        }
        let original = root().join(format!("missions/examples/sitl-square.{ext}"));
        let (work2, plain) = stage(&original);
        let expected = run_on(&plain, work2.path(), false);
        assert_eq!(out.status.code(), expected.status.code());
        assert_eq!(
            report(&out.stdout),
            report(&expected.stdout),
            "{} reads differently from {}",
            file.display(),
            original.display()
        );
        assert!(report(&out.stdout).contains("violation(s) over"));
    }
}
