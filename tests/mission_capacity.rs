//! Mission capacity at plan time through the real binary: with
//! `vehicle.mission_capacity` smaller than the mission, `dhole plan`
//! refuses it (exit 1, no mission written) naming the count and the
//! capacity; with room enough it plans; a capacity that is no count is bad
//! input (exit 2) naming the key.

use crate::common::{paper_with_vehicle, run_in, text};
use std::path::Path;

fn items(dir: &Path, out: &str) -> usize {
    let plan: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join(out).join("mission.plan")).unwrap())
            .unwrap();
    plan["mission"]["items"].as_array().unwrap().len()
}

#[test]
fn a_mission_larger_than_the_vehicle_holds_is_refused_at_plan_time() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = paper_with_vehicle(d, "free.toml", "");
    let o = run_in(
        &[
            "plan",
            m.to_str().unwrap(),
            "--out",
            "a",
            "--quiet",
            "--no-render",
        ],
        d,
    );
    assert!(o.status.success(), "{}", text(&o));
    // ArduPilot's upload counts home at seq 0 too.
    let count = items(d, "a") + 1;

    let fits = paper_with_vehicle(d, "fits.toml", &format!("mission_capacity = {count}"));
    let o = run_in(
        &[
            "plan",
            fits.to_str().unwrap(),
            "--out",
            "b",
            "--quiet",
            "--no-render",
        ],
        d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(items(d, "b") + 1, count);

    let small = paper_with_vehicle(
        d,
        "small.toml",
        &format!("mission_capacity = {}", count - 1),
    );
    let o = run_in(
        &[
            "plan",
            small.to_str().unwrap(),
            "--out",
            "c",
            "--quiet",
            "--no-render",
        ],
        d,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(
        t.contains(&format!(
            "the mission needs {count} items (home at seq 0 included), more than vehicle.mission_capacity = {}",
            count - 1
        )),
        "{t}"
    );
    assert!(t.contains("MAV_MISSION_NO_SPACE"), "{t}");
    assert!(!d.join("c/mission.plan").exists());
    assert!(!d.join("c/mission.waypoints").exists());

    let bad = paper_with_vehicle(d, "bad.toml", "mission_capacity = 0");
    let o = run_in(
        &[
            "plan",
            bad.to_str().unwrap(),
            "--out",
            "e",
            "--quiet",
            "--no-render",
        ],
        d,
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("mission_capacity"), "{t}");
    assert!(!d.join("e/plan.json").exists());
}
