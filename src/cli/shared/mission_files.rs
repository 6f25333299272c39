//! Settings of the mission files dhole writes.

use dhole::mission::formats::qgc_plan;

/// .plan settings for a vehicle cruising at `speed` m/s: QGroundControl
/// estimates a multirotor's flight time from hoverSpeed.
pub(crate) fn plan_options(speed: f64) -> qgc_plan::QgcPlanOptions {
    qgc_plan::QgcPlanOptions {
        cruise_speed: speed,
        hover_speed: speed,
        ground_station: "dhole".to_string(),
    }
}
