//! `dhole check`'s fence rules: every leg of the mission, over its whole
//! length, keeps the margin inside the inclusion fence and outside every
//! no-fly zone; every rally point is inside the fence and clear of the
//! terrain.
//!
//! Legs are the straight lines between the mission's flight points, as
//! `check` flies them (the vertical take-off and landing stand on their
//! flight point's position, which is judged as a point).

use crate::mission::check::flight_points;
use crate::mission::fence::{Fence, RallyPoint, Side};
use crate::mission::model::Mission;
use std::fmt;

/// A fence rule broken by a mission.
#[derive(Debug, Clone, PartialEq)]
pub struct FenceViolation {
    /// Item number as ground stations show it (1 = first item), or the
    /// 0-based rally point for [`FenceViolation::rally`].
    pub item: usize,
    /// Whether `item` numbers a rally point.
    pub rally: bool,
    /// What is wrong, with the zone and where.
    pub(crate) detail: String,
}

impl fmt::Display for FenceViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.rally {
            write!(f, "rally point {}: {}", self.item + 1, self.detail)
        } else {
            write!(f, "item {}: {}", self.item, self.detail)
        }
    }
}

fn what(side: Side, name: &str, clearance: f64) -> String {
    match (side, clearance > 0.0) {
        (Side::Inside, false) => "leaves the inclusion fence".to_string(),
        (Side::Outside, false) => format!("cuts through no-fly zone `{name}`"),
        (Side::Inside, true) => "comes too close to the inclusion fence".to_string(),
        (Side::Outside, true) => format!("comes too close to no-fly zone `{name}`"),
    }
}

/// Judge the mission's legs against the fence.
pub fn check_fence(mission: &Mission, fence: &Fence) -> Vec<FenceViolation> {
    let pts = flight_points(mission);
    let mut out = Vec::new();
    if let Some(first) = pts.first() {
        if let Some(n) = fence.point_clearance([first.at.x, first.at.y]) {
            if n.clearance < fence.margin_m {
                out.push(FenceViolation {
                    item: first.item,
                    rally: false,
                    detail: format!(
                        "take-off at ({:.2}, {:.2}) {} ({}): clearance {:.2} m < margin {:.2} m",
                        first.at.x,
                        first.at.y,
                        what(n.side, &n.zone.name, n.clearance)
                            .replace("leaves", "is outside")
                            .replace("cuts through", "is inside"),
                        n.zone.shape.describe(),
                        n.clearance,
                        fence.margin_m
                    ),
                });
            }
        }
    }
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let Some(n) = fence.segment_clearance([a.at.x, a.at.y], [b.at.x, b.at.y]) else {
            continue;
        };
        if n.clearance < fence.margin_m {
            out.push(FenceViolation {
                item: b.item,
                rally: false,
                detail: format!(
                    "leg from item {} ({:.2}, {:.2}) to item {} ({:.2}, {:.2}) {} ({}): clearance {:.2} m < margin {:.2} m",
                    a.item,
                    a.at.x,
                    a.at.y,
                    b.item,
                    b.at.x,
                    b.at.y,
                    what(n.side, &n.zone.name, n.clearance),
                    n.zone.shape.describe(),
                    n.clearance,
                    fence.margin_m
                ),
            });
        }
    }
    out
}

/// Judge rally points: inside the fence with the margin (when there is a
/// fence) and at least `h_safe` above the terrain (`ground`, metres above
/// the map datum).
pub fn check_rally(
    rally: &[RallyPoint],
    fence: Option<&Fence>,
    ground: &dyn Fn(f64, f64) -> f64,
    h_safe: f64,
) -> Vec<FenceViolation> {
    let mut out = Vec::new();
    for (i, r) in rally.iter().enumerate() {
        let [x, y, z] = r.at;
        if let Some(n) = fence.and_then(|f| f.point_clearance([x, y])) {
            let margin = fence.map_or(0.0, |f| f.margin_m);
            if n.clearance < margin {
                out.push(FenceViolation {
                    item: i,
                    rally: true,
                    detail: format!(
                        "`{}` at ({x:.2}, {y:.2}) {} ({}): clearance {:.2} m < margin {margin:.2} m",
                        r.name,
                        what(n.side, &n.zone.name, n.clearance)
                            .replace("leaves", "is outside")
                            .replace("cuts through", "is inside"),
                        n.zone.shape.describe(),
                        n.clearance,
                    ),
                });
            }
        }
        let g = ground(x, y);
        if z - g < h_safe - 1e-3 {
            out.push(FenceViolation {
                item: i,
                rally: true,
                detail: format!(
                    "`{}` at ({x:.2}, {y:.2}, {z:.2}) is {:.2} m above the terrain ({g:.2} m) < h_safe {h_safe:.2} m",
                    r.name,
                    z - g
                ),
            });
        }
    }
    out
}
