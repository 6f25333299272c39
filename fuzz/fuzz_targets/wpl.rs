//! The QGC WPL 110 .waypoints reader on any text (a file claiming 10^9
//! items included). What it accepts must be writable and readable again.
#![no_main]

use dhole::mission::formats::wpl::{read_wpl, write_wpl};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(m) = read_wpl(text) {
        // Nothing accepted carries a NaN where a position or home goes:
        // a NaN must never reach a vehicle as 0.
        assert!(dhole::mission::validate::nan_free_positions(&m), "NaN position accepted");
        let mut out = Vec::new();
        write_wpl(&mut out, &m).expect("write accepted .waypoints");
        let text = String::from_utf8(out).expect("the writer writes UTF-8");
        let back = read_wpl(&text).expect("re-read written .waypoints");
        assert_eq!(back.items.len(), m.items.len());
    }
});
