//! The integration tests, one module per area, linked as one binary
//! (`cargo test --test tests`; a module alone: `cargo test --test tests link_cli::`).
//! `no_alloc` keeps its own binary because it installs a global allocator.

mod common;

mod bad_inputs;
mod compare_cli;
mod dem_cli;
mod dem_fence;
mod dem_mission;
mod dem_read;
mod dem_tiles;
mod fence_cli;
mod fence_files;
mod fence_plan;
mod flight_time_cli;
mod fuzz_corpus;
mod guide_plan;
mod hostile_corpus;
mod hostile_inputs;
mod limits_cli;
mod link_cli;
mod link_cli_soak;
mod link_fence;
mod link_hostile;
mod link_mavsdk;
mod link_net;
mod link_no_space;
mod link_params;
mod link_props;
mod link_pymavlink;
mod link_soak;
mod mission_capacity;
mod mission_cli;
mod mission_golden;
mod nofly_gate;
mod output_sets;
mod plan_cli;
mod planner;
mod readme;
mod render_compare;
mod render_views;
mod sitl_flight;
mod sitl_lists;
mod sitl_params;
mod sitl_terrain;
mod sitl_terrain_flight;
mod terrain_cli;
mod terrain_dem;
mod terrain_frame;
mod terrain_sources;
mod track_cli;
mod zone_data;

/// Every test file is a module here: with `autotests = false` a file left
/// out would silently never run.
#[test]
fn every_test_file_is_a_module_of_this_binary() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests");
    let root = std::fs::read_to_string(dir.join("tests.rs")).expect("tests/tests.rs");
    let mut missing = Vec::new();
    for entry in std::fs::read_dir(&dir).expect("tests/") {
        let path = entry.expect("tests/ entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("rs") {
            continue;
        }
        let name = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_default();
        if name == "tests" || name == "no_alloc" {
            continue;
        }
        if !root.lines().any(|l| l.trim() == format!("mod {name};")) {
            missing.push(name.to_string());
        }
    }
    assert!(
        missing.is_empty(),
        "tests/tests.rs does not declare: {missing:?}"
    );
}
