//! The mission the link tests upload: shared by the integration tests
//! that talk to the mock autopilot, and how they handle a missing tool.
// Each test binary uses only some of these.
#![allow(dead_code)]

use dhole::mission::raw::{Firmware, RawHome, RawItem, RawMission};

pub fn mission(firmware: Firmware, n: usize) -> RawMission {
    let mut items = vec![RawItem {
        command: 22,
        frame: 3,
        params: [0.0, 0.0, 0.0, f32::NAN],
        lat: 47.397_742_1,
        lon: 8.545_594_3,
        alt: 25.0,
        autocontinue: true,
    }];
    for i in 0..n {
        items.push(RawItem {
            command: 16,
            frame: 3,
            params: [0.0, 2.0, 0.0, f32::NAN],
            lat: 47.397_742_1 + 1.234_567e-4 * i as f64,
            lon: 8.545_594_3 + 9.876_543e-5 * i as f64,
            alt: 25.0 + 0.5 * i as f32,
            autocontinue: true,
        });
    }
    items.push(RawItem {
        command: 20,
        frame: 2,
        params: [0.0; 4],
        lat: 0.0,
        lon: 0.0,
        alt: 0.0,
        autocontinue: true,
    });
    RawMission {
        firmware,
        home: Some(RawHome {
            lat: 47.397_742,
            lon: 8.545_594,
            alt_amsl: 488.0,
        }),
        items,
    }
}

/// A tool a test needs is missing: under CI (`DHOLE_REQUIRE_TOOLS` set,
/// as `.ci/run` sets it after installing the tools) that is a failure;
/// elsewhere the test says it was skipped and why.
pub fn tool_missing(what: &str) {
    if std::env::var_os("DHOLE_REQUIRE_TOOLS").is_some() {
        panic!("{what} (DHOLE_REQUIRE_TOOLS is set, so this test must run)");
    }
    eprintln!("SKIPPED: {what}");
}
