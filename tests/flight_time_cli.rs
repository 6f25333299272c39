//! The flight-time estimate through the real binary: `dhole plan` records
//! `mission_check.flight_time_s` at the autopilot's parameters (`--params`
//! or the firmware's defaults), `dhole check --params` reports it, a
//! mission longer than `vehicle.endurance_s` less the reserve fails
//! (exit 1), and a bad parameter file is bad input (exit 2) naming the line.

use crate::common::{paper_with_vehicle, run_in, text};
use serde_json::Value;
use std::path::Path;

fn flight_time(dir: &Path, out: &str) -> f64 {
    let plan: Value =
        serde_json::from_slice(&std::fs::read(dir.join(out).join("plan.json")).unwrap()).unwrap();
    plan["mission_check"]["flight_time_s"].as_f64().unwrap()
}

#[test]
fn slower_vehicle_parameters_give_a_longer_estimate_and_endurance_is_enforced() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = paper_with_vehicle(d, "m.toml", "");
    let m = m.to_str().unwrap();
    let o = run_in(&["plan", m, "--out", "a", "--quiet", "--no-render"], d);
    assert!(o.status.success(), "{}", text(&o));
    let default = flight_time(d, "a");
    // Half the climb and descent rates, a slower landing (QGC format).
    std::fs::write(
        d.join("slow.params"),
        "# Onboard parameters\n1\t1\tWPNAV_SPEED_UP\t125\t9\n1\t1\tWPNAV_SPEED_DN\t75\t9\n1\t1\tLAND_SPEED\t30\t4\n",
    )
    .unwrap();
    let o = run_in(
        &[
            "plan",
            m,
            "--out",
            "b",
            "--quiet",
            "--no-render",
            "--params",
            "slow.params",
        ],
        d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let slow = flight_time(d, "b");
    assert!(slow > default * 1.3, "{slow} s vs {default} s");

    // check reports the same estimate for the same parameters.
    let o = run_in(&["check", "b/plan.json", "--params", "slow.params"], d);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains(&format!("({:.0} s:", slow)),
        "{}",
        text(&o)
    );

    // An endurance whose 80 % the estimate exceeds fails the check.
    let tight = paper_with_vehicle(
        d,
        "m.toml",
        &format!("endurance_s = {}", (default / 0.8 - 5.0).round()),
    );
    let o = run_in(
        &["check", "a/plan.json", "--mission", tight.to_str().unwrap()],
        d,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("estimated flight time") && text(&o).contains("20 % reserve"),
        "{}",
        text(&o)
    );
    let roomy = paper_with_vehicle(
        d,
        "m.toml",
        &format!("endurance_s = {}", (default / 0.8 + 5.0).round()),
    );
    let o = run_in(
        &["check", "a/plan.json", "--mission", roomy.to_str().unwrap()],
        d,
    );
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn bad_parameter_files_are_bad_input_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = paper_with_vehicle(d, "m.toml", "");
    std::fs::write(
        d.join("bad.param"),
        "WPNAV_SPEED,800\nWPNAV_SPEED_UP,fast\n",
    )
    .unwrap();
    std::fs::write(d.join("zero.param"), "WPNAV_SPEED_UP,0\n").unwrap();
    std::fs::write(d.join("px4.params"), "1\t1\tMPC_XY_CRUISE\t8\t9\n").unwrap();
    for (file, says) in [
        (
            "bad.param",
            "bad.param: line 2: value `fast` of WPNAV_SPEED_UP",
        ),
        ("zero.param", "WPNAV_SPEED_UP = 0 (zero.param line 1)"),
        ("px4.params", "none of the ArduCopter flight parameters"),
    ] {
        let o = run_in(
            &[
                "plan",
                m.to_str().unwrap(),
                "--out",
                "x",
                "--quiet",
                "--params",
                file,
            ],
            d,
        );
        assert_eq!(o.status.code(), Some(2), "{file}: {}", text(&o));
        assert!(text(&o).contains(says), "{file}: {}", text(&o));
        assert!(!d.join("x").exists(), "{file}: nothing is written");
    }
}

#[test]
fn plan_with_params_refuses_what_upload_would_refuse_and_prints_the_notes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let m = paper_with_vehicle(d, "m.toml", "");
    let m = m.to_str().unwrap();
    // An altitude fence at 15 m above home: the paper mission climbs higher.
    std::fs::write(
        d.join("fenced.param"),
        "FENCE_ENABLE,1\nFENCE_TYPE,1\nFENCE_ALT_MAX,15\n",
    )
    .unwrap();
    std::fs::write(
        d.join("off.param"),
        "FENCE_ENABLE,0\nFENCE_TYPE,1\nFENCE_ALT_MAX,15\n",
    )
    .unwrap();
    let plan = |out: &str, params: &str| {
        run_in(
            &["plan", m, "--out", out, "--no-render", "--params", params],
            d,
        )
    };
    let o = plan("fenced", "fenced.param");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("FENCE_ALT_MAX 15.0 m"), "{t}");
    assert!(t.contains("no mission was written"), "{t}");
    assert!(!d.join("fenced/mission.plan").exists(), "{t}");
    assert!(!d.join("fenced/mission.waypoints").exists(), "{t}");

    // The same fence disabled: a note, and the mission is written.
    let o = plan("off", "off.param");
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.lines()
            .any(|l| l.starts_with("note:") && l.contains("FENCE_ENABLE 0")),
        "{t}"
    );
    assert!(
        t.contains("off.param)"),
        "the flight time names the file: {t}"
    );
    assert!(d.join("off/mission.plan").is_file(), "{t}");

    // Without --params the mission is judged at the firmware's defaults,
    // as `dhole check` judges it.
    let o = run_in(&["plan", m, "--out", "none", "--no-render"], d);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("ArduCopter defaults)"), "{}", text(&o));
}
