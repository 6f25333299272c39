//! `dhole check`'s judge for obstacles given as data (polygons and no-fly
//! zones): each straight leg between flight points against each obstacle,
//! exactly (see [`crate::terrain::obstacles::leg_clearance`]), so a leg
//! that cuts a corner between two clearance samples is still caught.
//! Flat-topped discs are cylinders and are judged with the terrain.

use super::check::{flight_points, Rule, Violation};
use super::model::Mission;
use crate::terrain::obstacle_index::ObstacleIndex;
use crate::terrain::obstacles::{LegVerdict, Obstacle};

/// Slack on the clearance comparison, metres (what mission files keep of
/// a position).
const EPS: f64 = 1e-3;

/// Every leg of `mission` that enters a no-fly zone or passes less than
/// `h_safe` above an obstacle's top.
pub(crate) fn check_shapes(mission: &Mission, shapes: &[Obstacle], h_safe: f64) -> Vec<Violation> {
    let pts = flight_points(mission);
    let mut out = Vec::new();
    let index = ObstacleIndex::new(shapes);
    for w in pts.windows(2) {
        let (a, b) = (w[0].at, w[1].at);
        for (k, o) in shapes.iter().enumerate() {
            let at = |t: f64| (a.x + t * (b.x - a.x), a.y + t * (b.y - a.y));
            match index.leg_clearance(k, [a.x, a.y, a.z], [b.x, b.y, b.z]) {
                LegVerdict::Clear => {}
                LegVerdict::EntersNoFly { t } => {
                    let (x, y) = at(t);
                    out.push(Violation {
                        item: w[1].item,
                        rule: Rule::NoFlyZone,
                        measured: 0.0,
                        limit: 0.0,
                        detail: format!(
                            "the leg from item {} enters no-fly zone {:?} at map ({x:.1}, {y:.1})",
                            w[0].item, o.name
                        ),
                    });
                }
                LegVerdict::Over { clearance, t } if clearance < h_safe - EPS => {
                    let (x, y) = at(t);
                    out.push(Violation {
                        item: w[1].item,
                        rule: Rule::ObstacleClearance,
                        measured: clearance,
                        limit: h_safe,
                        detail: format!(
                            "over obstacle {:?} at map ({x:.1}, {y:.1}) on the leg from item {}",
                            o.name, w[0].item
                        ),
                    });
                }
                LegVerdict::Over { .. } => {}
            }
        }
    }
    out
}
