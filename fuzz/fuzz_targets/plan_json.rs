//! dhole's plan.json on any text: the mission part (`dhole check`,
//! `dhole upload`) and the whole planner record (`dhole check`, `dhole
//! export`). Deeply nested JSON must fail cleanly, not overflow the stack.
#![no_main]

use dhole::mission::formats::plan_json::read_plan_json_mission;
use dhole::plan::PlanRecord;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = read_plan_json_mission(text);
    let _ = serde_json::from_str::<PlanRecord>(text);
});
