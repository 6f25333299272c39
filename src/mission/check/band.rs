//! The AGL ceiling rule: every leg of a mission, flown as the autopilot
//! flies it (see [`super::flight_points`]), stays at most `max_agl` metres
//! above the terrain. The ceiling is measured above the ground only: an
//! obstacle does not raise it, so a mast is passed beside, not over.
//!
//! Each leg is sampled every [`super::SAMPLE_STEP_M`] metres; a leg that
//! breaks the ceiling is named with the item it flies to and its highest
//! point, in map metres and as latitude and longitude. The first leg and
//! the last are held to the height of the mission's first and last flight
//! point where that is above the ceiling (a start or goal given so).

use super::{flight_points, leg_intervals, Rule, Violation, EPS, SAMPLE_STEP_M};
use crate::mission::model::Mission;
use crate::terrain::Surface;

/// The legs of `mission` that fly higher than `max_agl` metres above
/// `surface`, one violation per leg, in item order.
pub(crate) fn check_band(mission: &Mission, surface: &dyn Surface, max_agl: f64) -> Vec<Violation> {
    let pts = flight_points(mission);
    let agl = |p: crate::mission::model::MapPoint| p.z - surface.height(p.x, p.y);
    let last = pts.len().saturating_sub(2);
    // Each leg on its own, on the cores there are, in leg order.
    let leg_of = |leg: usize| -> Option<Violation> {
        let (a, b) = (pts[leg], pts[leg + 1]);
        let mut limit = max_agl;
        if leg == 0 {
            limit = limit.max(agl(a.at));
        }
        if leg == last {
            limit = limit.max(agl(b.at));
        }
        let n = leg_intervals(a.at, b.at, SAMPLE_STEP_M);
        let mut worst: Option<(f64, crate::mission::model::MapPoint)> = None;
        for k in 0..=n {
            let p = a.at.lerp(b.at, k as f64 / n as f64);
            let h = agl(p);
            if worst.is_none_or(|(wh, _)| h > wh) {
                worst = Some((h, p));
            }
        }
        let (h, p) = worst?;
        if h <= limit + EPS {
            return None;
        }
        let g = mission.anchor.to_geodetic(p);
        Some(Violation {
            item: b.item,
            rule: Rule::AglCeiling,
            measured: h,
            limit,
            detail: format!(
                "leg from item {}, highest at ({:.1}, {:.1}, {:.1}), lat {:.6}, lon {:.6}",
                a.item, p.x, p.y, p.z, g.lat_deg, g.lon_deg
            ),
        })
    };
    use rayon::prelude::*;
    (0..pts.len().saturating_sub(1))
        .into_par_iter()
        .filter_map(leg_of)
        .collect()
}
