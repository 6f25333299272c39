//! The fuzz seed corpus and every crash reproducer, replayed through the
//! same library entry points the fuzz targets call, as plain tests: a
//! fixed crash stays fixed without a nightly toolchain or cargo-fuzz.
//!
//! fuzz/corpus/TARGET/ holds the seeds; tests/fuzz_regressions/TARGET/
//! holds inputs that once crashed (fuzz/README.md says how to add one).

use dhole::link::gcs::clear::Clear;
use dhole::link::gcs::download::Download;
use dhole::link::gcs::transaction::{Action, Endpoints, Timing, Transaction};
use dhole::link::gcs::upload::Upload;
use dhole::link::vehicle::mock::{MockConfig, MockVehicle, Personality};
use dhole::link::wire::decode_datagram;
use dhole::mission::formats::{plan_json, qgc_plan, wpl};
use dhole::mission::validate::nan_free_positions;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The seeds and regression inputs of one target.
fn inputs(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for dir in [
        root().join("fuzz/corpus").join(target),
        root().join("tests/fuzz_regressions").join(target),
    ] {
        let Ok(entries) = fs::read_dir(&dir) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            let bytes = fs::read(&p).unwrap();
            out.push((p, bytes));
        }
    }
    out.sort();
    out
}

fn text(bytes: &[u8]) -> Option<&str> {
    std::str::from_utf8(bytes).ok()
}

#[test]
fn config_seeds_parse_or_fail_naming_the_file() {
    let seeds = inputs("config_toml");
    assert!(seeds.len() >= 3);
    let mut ok = 0;
    for (path, bytes) in &seeds {
        let Some(t) = text(bytes) else { continue };
        match dhole::config::parse(t, Path::new("seed.toml")) {
            Ok(_) => ok += 1,
            Err(e) => assert!(e.to_string().starts_with("seed.toml: "), "{path:?}: {e}"),
        }
    }
    assert!(ok >= 2, "the example missions must parse");
}

#[test]
fn plan_and_wpl_seeds_read_and_round_trip() {
    for (path, bytes) in inputs("plan_file") {
        let Some(t) = text(&bytes) else { continue };
        if let Ok(m) = qgc_plan::read_plan(t) {
            assert!(
                nan_free_positions(&m),
                "{}: NaN position read",
                path.display()
            );
            let mut out = Vec::new();
            qgc_plan::write_plan(&mut out, &m, &qgc_plan::QgcPlanOptions::for_mission(&m)).unwrap();
            let back = qgc_plan::read_plan(std::str::from_utf8(&out).unwrap())
                .unwrap_or_else(|e| panic!("{path:?}: {e}"));
            assert_eq!(back.items.len(), m.items.len());
        }
    }
    for (path, bytes) in inputs("wpl") {
        let Some(t) = text(&bytes) else { continue };
        if let Ok(m) = wpl::read_wpl(t) {
            assert!(
                nan_free_positions(&m),
                "{}: NaN position read",
                path.display()
            );
            let mut out = Vec::new();
            wpl::write_wpl(&mut out, &m).unwrap();
            let back = wpl::read_wpl(std::str::from_utf8(&out).unwrap())
                .unwrap_or_else(|e| panic!("{path:?}: {e}"));
            assert_eq!(back.items.len(), m.items.len());
        }
    }
    for (_, bytes) in inputs("plan_json") {
        if let Some(t) = text(&bytes) {
            let _ = plan_json::read_plan_json_mission(t);
            let _ = serde_json::from_str::<dhole::plan::PlanRecord>(t);
        }
    }
}

#[test]
fn a_waypoints_file_claiming_a_billion_items_is_refused_at_its_line() {
    let text = "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t-35.3\t149.1\t584\t1\n\
                1000000000\t0\t3\t16\t0\t0\t0\t0\t-35.3\t149.1\t70\t1\n";
    let e = wpl::read_wpl(text).unwrap_err().to_string();
    assert!(e.starts_with("line 3: index 1000000000, expected 1"), "{e}");
}

#[test]
fn deeply_nested_json_is_an_error_not_a_stack_overflow() {
    let deep = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    let e = qgc_plan::read_plan(&deep).unwrap_err().to_string();
    assert!(e.contains("recursion limit"), "{e}");
    assert!(plan_json::read_plan_json_mission(&deep).is_err());
}

fn endpoints() -> Endpoints {
    Endpoints {
        own_system: 255,
        own_component: 190,
        target_system: 1,
        target_component: 1,
    }
}

/// Feed decoded frames to a transaction; nothing may follow its Done.
fn drive<T: Transaction>(mut t: T, frames: &[(mavlink::MavHeader, dhole::link::MavMessage)]) {
    let mut done = false;
    let mut see = |actions: Vec<Action<T::Output>>| {
        for a in actions {
            assert!(!done, "action after Done");
            done |= matches!(a, Action::Done(_));
        }
    };
    see(t.start());
    for (h, m) in frames {
        // As the driver does: a system id that is no u8 is not a vehicle.
        let Ok(system) = u8::try_from(h.system_id) else {
            continue;
        };
        see(t.on_message(system, m));
        if h.sequence % 4 == 3 {
            see(t.on_timeout());
        }
    }
}

#[test]
fn frame_seeds_decode_and_drive_both_sides() {
    let timing = Timing {
        timeout: Duration::from_millis(100),
        retries: 3,
    };
    let gcs = inputs("gcs_frames");
    assert!(gcs.len() >= 3);
    for (path, bytes) in &gcs {
        let Some((opts, rest)) = bytes.split_first() else {
            continue;
        };
        let frames = decode_datagram(rest, None);
        if path.starts_with(root().join("fuzz/corpus")) {
            assert!(!frames.is_empty(), "{path:?}: no valid frame in a seed");
        }
        match opts % 3 {
            0 => drive(Upload::new(endpoints(), Vec::new(), timing), &frames),
            1 => drive(Download::new(endpoints(), timing), &frames),
            _ => drive(Clear::new(endpoints(), timing), &frames),
        }
    }
    let mock = inputs("mock_frames");
    assert!(mock.len() >= 3);
    for (path, bytes) in &mock {
        let Some((opts, rest)) = bytes.split_first() else {
            continue;
        };
        let personality = if opts & 1 != 0 {
            Personality::Px4
        } else {
            Personality::ArduPilot
        };
        let mut v = MockVehicle::new(MockConfig::new(personality));
        let frames = decode_datagram(rest, None);
        if path.starts_with(root().join("fuzz/corpus")) {
            assert!(!frames.is_empty(), "{path:?}: no valid frame in a seed");
        }
        for (h, m) in &frames {
            let from = (u8::try_from(h.system_id).unwrap_or(0), h.component_id);
            let _ = v.on_message(Duration::ZERO, h.system_id % 3, from, m);
        }
        for (i, it) in v.stored_items().iter().enumerate() {
            assert_eq!(usize::from(it.seq), i);
        }
    }
}

#[test]
fn a_vehicle_announcing_more_items_than_a_mission_holds_is_refused_at_once() {
    use dhole::link::MavMessage;
    use mavlink::dialects::ardupilotmega::{MavMissionType, MISSION_COUNT_DATA};
    let announce = |count: u16| {
        let mut d = Download::new(endpoints(), Timing::default());
        d.start();
        d.on_message(
            1,
            &MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: 255,
                target_component: 190,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                opaque_id: 0,
            }),
        )
    };
    // 65 535 is above the 65 534 items a mission can hold: refused before
    // any item is asked for.
    let actions = announce(u16::MAX);
    assert!(
        !actions.iter().any(|a| matches!(a, Action::Send(_))),
        "{actions:?}"
    );
    assert!(
        actions.iter().any(|a| matches!(a, Action::Done(Err(_)))),
        "{actions:?}"
    );
    // At the limit, items are asked for one at a time, so what a vehicle
    // announces costs nothing until it sends it.
    let actions = announce(u16::MAX - 1);
    let sends = actions
        .iter()
        .filter(|a| matches!(a, Action::Send(_)))
        .count();
    assert_eq!(sends, 1, "{actions:?}");
}

#[test]
fn nan_and_null_positions_in_the_seeds_are_refused() {
    let mut seen = 0;
    for target in ["wpl", "plan_file"] {
        for (path, bytes) in inputs(target) {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if !(name.contains("nan") || name.contains("null") || name.contains("1e308")) {
                continue;
            }
            seen += 1;
            let t = text(&bytes).unwrap();
            let refused = match target {
                "wpl" => wpl::read_wpl(t).is_err(),
                _ => qgc_plan::read_plan(t).is_err(),
            };
            assert!(refused, "{name} was accepted");
        }
    }
    assert!(seen >= 9, "only {seen} NaN/null seeds");
}
