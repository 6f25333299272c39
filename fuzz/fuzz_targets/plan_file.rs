//! The QGroundControl .plan reader on any text. What it accepts must be
//! writable as .plan and readable again with the same number of items.
#![no_main]

use dhole::mission::formats::qgc_plan::{read_plan, write_plan, QgcPlanOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(m) = read_plan(text) {
        // Nothing accepted carries a NaN where a position or home goes:
        // a NaN must never reach a vehicle as 0.
        assert!(dhole::mission::validate::nan_free_positions(&m), "NaN position accepted");
        let mut out = Vec::new();
        write_plan(&mut out, &m, &QgcPlanOptions::for_mission(&m)).expect("write accepted .plan");
        let text = String::from_utf8(out).expect("the writer writes UTF-8");
        let back = read_plan(&text).expect("re-read written .plan");
        assert_eq!(back.items.len(), m.items.len());
    }
});
