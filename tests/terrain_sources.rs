//! The paper's terrain written down peak by peak (`[[terrain.peaks]]`, the
//! fields plan.json writes) is the same scenario as the generated one.

use std::path::Path;

fn plan(dir: &Path, mission: &Path, out: &str) -> serde_json::Value {
    let o = crate::common::dhole()
        .args(["plan"])
        .arg(mission)
        .args(["--out", out, "--quiet", "--no-render"])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(dir.join(out).join("plan.json")).unwrap())
        .unwrap()
}

#[test]
fn listed_peaks_give_the_generated_terrain() {
    let dir = tempfile::tempdir().unwrap();
    let paper = Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml");
    let a = plan(dir.path(), &paper, "a");
    let peaks = a["terrain"]["peaks"].as_array().unwrap();
    assert!(peaks.len() > 3);
    let mut toml = String::from(
        "name = \"listed\"\nstart = [10.0, 10.0, 10.0]\ngoal = [90.0, 90.0, 30.0]\n\n[home]\nlat = -35.363262\nlon = 149.165237\nalt_amsl = 584.0\n\n[planner]\niterations = 20\n",
    );
    for p in peaks {
        toml.push_str(&format!(
            "\n[[terrain.peaks]]\nkind = {}\nx = {}\ny = {}\nheight = {}\nsigma_x = {}\nsigma_y = {}\n",
            p["kind"], p["x"], p["y"], p["height"], p["sigma_x"], p["sigma_y"]
        ));
    }
    let listed = dir.path().join("listed.toml");
    std::fs::write(&listed, toml).unwrap();
    let b = plan(dir.path(), &listed, "b");
    assert_eq!(a["terrain"]["peaks"], b["terrain"]["peaks"]);
    assert_eq!(a["start"], b["start"]);

    // A listed peak that cannot be a Gaussian is refused by key.
    let bad = std::fs::read_to_string(&listed)
        .unwrap()
        .replacen("sigma_x = ", "sigma_x = -", 1);
    std::fs::write(&listed, bad).unwrap();
    let o = crate::common::dhole()
        .args(["plan", "listed.toml", "--out", "c", "--quiet"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("terrain.peaks[0]"), "{err}");
}
