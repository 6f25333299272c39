//! The README's walk-through runs as written: plan, check, export, and an
//! upload to the mock autopilot with verify. The block between the
//! `walkthrough` markers is run by bash in a fresh directory, with the
//! `dhole` under test in place of `cargo run --release --` and
//! `target/release/dhole`, and a free local port in place of 14550.

use std::path::Path;
use std::process::Command;

fn walkthrough() -> String {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"))
        .expect("README.md");
    let start = readme
        .find("<!-- walkthrough")
        .expect("README has a walkthrough block");
    let end = readme[start..]
        .find("<!-- end walkthrough -->")
        .expect("the walkthrough block ends")
        + start;
    let block = &readme[start..end];
    let code = block
        .split("```sh\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("a ```sh block inside the markers");
    code.to_string()
}

fn free_port() -> u16 {
    std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .expect("a free local port")
}

#[test]
fn readme_walkthrough_runs_as_written() {
    let code = walkthrough();
    assert!(code.contains("plan missions/paper.toml"));
    assert!(code.contains("--verify"));
    let dhole = crate::common::DHOLE;
    let script = code
        .replace("cargo run --release --", dhole)
        .replace("target/release/dhole", dhole)
        .replace("14550", &free_port().to_string());
    let dir = tempfile::tempdir().unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("missions"),
        dir.path().join("missions"),
    )
    .unwrap();
    let out = Command::new("timeout")
        .args(["300", "bash", "-euo", "pipefail", "-c", &script])
        .current_dir(dir.path())
        .output()
        .expect("run bash");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "walkthrough failed\n{stdout}\n{stderr}"
    );
    assert!(stdout.contains("PASS"), "{stdout}");
    assert!(stdout.contains("verified"), "{stdout}");
    for f in [
        "plan.json",
        "mission.plan",
        "mission.waypoints",
        "overview.png",
        "mission.kml",
    ] {
        assert!(dir.path().join("out").join(f).exists(), "out/{f}");
    }
}
