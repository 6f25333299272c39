//! Margin repair: raise waypoints, by the least amount, until every leg
//! keeps the clearance the user asked for, without breaking the climb and
//! descent limits.
//!
//! The optimiser's safety term is a soft penalty, so the spline often runs
//! a little below h_safe, and a straight leg between two waypoints on the
//! spline can cut a little deeper still. Only altitudes change here; the
//! horizontal track stays the optimised one. The start and the goal are the
//! user's fixed points: clearance fixes never move them (the legs touching
//! them are held to the lower of h_safe and their own clearance, as `check`
//! does). Only a climb or descent steeper than the limits may raise them,
//! where the vehicle still passes through the point: the top of the
//! TAKEOFF (the vertical climb goes through the start) and a goal followed
//! by a LAND below it (the vertical descent goes through the goal).
//!
//! Every constraint is a lower bound that only grows when some altitude is
//! raised: a leg sample needs `(1 - t) z_a + t z_b >= required(t)`, a climb
//! limit `z_a >= z_b - g_up h`, a descent limit `z_b >= z_a - g_down h`. So
//! raising never undoes another fix, and a fixpoint of "fix each leg, then
//! propagate the slope limits" is feasible. Each leg's fix is the least
//! total lift `a + b` of its two ends: a two-variable linear programme whose
//! optimum lies on a line through the upper hull of the deficits, solved
//! exactly over those candidate lines.

use super::check::{
    ceiling, flight_points, leg_cylinder_crossings, leg_intervals, leg_margin, FlightPoint,
    Surroundings, SAMPLE_STEP_M,
};
use super::limits::VehicleConfig;
use super::model::{Item, Mission};
use rayon::prelude::*;

/// Extra height repaired legs get above the bare requirement, metres, so
/// the check (which samples the raised legs afresh, from files that keep
/// about a millimetre) never falls a rounding error short.
const SLACK_M: f64 = 0.01;
/// Height a repaired slope stays inside its limit by, metres per leg.
const SLOPE_SLACK_M: f64 = 0.02;
/// Finest sampling of a leg during repair, metres.
const REPAIR_STEP_M: f64 = 0.25;
/// Rounds of leg fixes and slope propagation before giving up.
const MAX_ROUNDS: usize = 50;

/// What repair did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RepairReport {
    /// (item number, lift in metres) for every raised item.
    pub lifted: Vec<(usize, f64)>,
    /// Problems repair could not fix, in words.
    pub unresolved: Vec<String>,
}

impl RepairReport {
    /// Total lift over all items, metres.
    pub fn total_lift(&self) -> f64 {
        self.lifted.iter().fold(0.0, |sum, (_, l)| sum + l)
    }

    /// Largest single lift, metres.
    pub fn max_lift(&self) -> f64 {
        self.lifted.iter().map(|&(_, l)| l).fold(0.0, f64::max)
    }
}

/// Record `msg` under `key`, replacing an earlier message with the same
/// key (later rounds refine the numbers of the same problem).
fn note(list: &mut Vec<(String, String)>, key: String, msg: String) {
    match list.iter_mut().find(|(k, _)| *k == key) {
        Some(entry) => entry.1 = msg,
        None => list.push((key, msg)),
    }
}

/// Least `a + b` with `a, b >= 0` and `(1 - t) a + t b >= d` at every
/// sample; `fix_a` / `fix_b` force that end to 0. `None` when impossible.
pub(crate) fn least_lift(samples: &[(f64, f64)], fix_a: bool, fix_b: bool) -> Option<(f64, f64)> {
    // Deficits at rounding level are no deficits.
    let pts: Vec<(f64, f64)> = samples.iter().copied().filter(|&(_, d)| d > 1e-9).collect();
    if pts.is_empty() {
        return Some((0.0, 0.0));
    }
    let through_origin_b = || -> Option<f64> {
        // Line through (0, 0): b = max d / t.
        pts.iter()
            .map(|&(t, d)| if t > 1e-12 { Some(d / t) } else { None })
            .try_fold(0.0, |m: f64, x| x.map(|x| m.max(x)))
    };
    let through_one_a = || -> Option<f64> {
        pts.iter()
            .map(|&(t, d)| {
                if t < 1.0 - 1e-12 {
                    Some(d / (1.0 - t))
                } else {
                    None
                }
            })
            .try_fold(0.0, |m: f64, x| x.map(|x| m.max(x)))
    };
    match (fix_a, fix_b) {
        (true, true) => return None,
        (true, false) => return through_origin_b().map(|b| (0.0, b)),
        (false, true) => return through_one_a().map(|a| (a, 0.0)),
        (false, false) => {}
    }
    // Upper hull of the deficit points (t ascending).
    let mut sorted = pts.clone();
    sorted.sort_by(|p, q| p.0.total_cmp(&q.0));
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for p in sorted {
        while hull.len() >= 2 {
            let (o, a) = (hull[hull.len() - 2], hull[hull.len() - 1]);
            let cross = (a.0 - o.0) * (p.1 - o.1) - (a.1 - o.1) * (p.0 - o.0);
            if cross >= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(p);
    }
    let feasible = |a: f64, b: f64| {
        a >= -1e-12 && b >= -1e-12 && hull.iter().all(|&(t, d)| (1.0 - t) * a + t * b >= d - 1e-9)
    };
    let dmax = hull.iter().map(|p| p.1).fold(0.0, f64::max);
    let mut best = (dmax, dmax);
    let mut consider = |a: f64, b: f64| {
        if feasible(a, b) && a + b < best.0 + best.1 {
            best = (a.max(0.0), b.max(0.0));
        }
    };
    for w in hull.windows(2) {
        let ((t1, d1), (t2, d2)) = (w[0], w[1]);
        if (t2 - t1).abs() > 1e-12 {
            let slope = (d2 - d1) / (t2 - t1);
            let a = d1 - slope * t1;
            consider(a, a + slope);
        }
    }
    for &(t, d) in &hull {
        if t > 1e-12 {
            consider(0.0, d / t);
        }
        if t < 1.0 - 1e-12 {
            consider(d / (1.0 - t), 0.0);
        }
    }
    Some(best)
}

/// Raise the waypoints of `mission` until every leg keeps `h_safe` (held
/// to the start/goal clearance on the legs touching them) and stays within
/// the vehicle's climb and descent gradients. Lifts are added to each
/// item's `lift_m`. Returns what was raised and what could not be fixed.
pub fn repair(
    mission: &mut Mission,
    world: &Surroundings<'_>,
    h_safe: f64,
    vehicle: &VehicleConfig,
) -> RepairReport {
    let mut report = RepairReport::default();
    let pts0 = flight_points(mission);
    if pts0.len() < 2 {
        return report;
    }
    let last = pts0.len() - 1;
    // Only waypoint-like items move; a LAND's flight point follows the
    // altitude of the point before it.
    let movable: Vec<bool> = pts0
        .iter()
        .enumerate()
        .map(|(i, p)| {
            i != 0
                && i != last
                && matches!(
                    mission.items[p.index],
                    Item::Waypoint { .. } | Item::LoiterTime { .. }
                )
        })
        .collect();
    // Slope limits may also raise the top of the TAKEOFF (the vertical
    // climb still passes through the start) and a goal that is followed by
    // a LAND below it (the vertical descent still passes through the goal).
    let spreadable: Vec<bool> = (0..pts0.len())
        .map(|i| {
            movable[i]
                || (i == 0 && matches!(mission.items[pts0[0].index], Item::Takeoff { .. }))
                || (i == last
                    && matches!(
                        mission.items.get(pts0[last].index + 1),
                        Some(Item::Land { .. })
                    ))
        })
        .collect();
    let mut z: Vec<f64> = pts0.iter().map(|p| p.at.z).collect();
    // Obstacle-surface heights along each leg depend only on (x, y), which
    // never change; sample each leg at the repair step, the legs on the
    // cores there are. A leg's first n + 1 samples are also the check's
    // own every SAMPLE_STEP_M while the leg keeps that number of them
    // (see the rounds below).
    let ceilings: Vec<Vec<(f64, f64)>> = (0..last)
        .into_par_iter()
        .map(|leg| {
            let (a, b) = (pts0[leg].at, pts0[leg + 1].at);
            let n = leg_intervals(a, b, REPAIR_STEP_M);
            (0..=n)
                .map(|k| {
                    let t = k as f64 / n as f64;
                    let p = a.lerp(b, t);
                    (t, ceiling(world, p.x, p.y).0)
                })
                // Where the leg enters and leaves a cylinder's disc, its
                // top: the check judges cylinders there exactly.
                .chain(
                    leg_cylinder_crossings(world, a, b)
                        .into_iter()
                        .map(|(t, top)| {
                            let p = a.lerp(b, t);
                            (t, top.max(ceiling(world, p.x, p.y).0))
                        }),
                )
                .collect()
        })
        .collect();
    let (g_up, g_down) = vehicle.leg_gradients();
    // Cumulative horizontal distance along the flight points.
    let mut hc = vec![0.0; pts0.len()];
    for i in 0..last {
        hc[i + 1] = hc[i] + pts0[i].at.horizontal_distance(pts0[i + 1].at);
    }
    let mut stuck: Vec<(String, String)> = Vec::new();

    for _round in 0..MAX_ROUNDS {
        let mut changed = false;
        // The clearance a leg touching the start or goal is held to follows
        // that point's own clearance, which grows if it was raised.
        let now: Vec<FlightPoint> = pts0
            .iter()
            .zip(&z)
            .map(|(p, &z)| FlightPoint {
                at: super::model::MapPoint { z, ..p.at },
                ..*p
            })
            .collect();
        let margins: Vec<f64> = (0..last)
            .map(|leg| leg_margin(world, h_safe, &now, leg))
            .collect();
        for leg in 0..last {
            let (a, b) = (pts0[leg].at, pts0[leg + 1].at);
            let mut samples: Vec<(f64, f64)> = ceilings[leg]
                .iter()
                .map(|&(t, c)| (t, c + margins[leg]))
                .collect();
            // Also the check's own samples of the leg as it now stands.
            let now_a = super::model::MapPoint { z: z[leg], ..a };
            let now_b = super::model::MapPoint { z: z[leg + 1], ..b };
            let n = leg_intervals(now_a, now_b, SAMPLE_STEP_M);
            if n == leg_intervals(a, b, REPAIR_STEP_M) {
                // The same points as the leg's own samples above.
                samples.extend_from_within(..=n);
            } else {
                samples.extend((0..=n).map(|k| {
                    let t = k as f64 / n as f64;
                    let p = a.lerp(b, t);
                    (t, ceiling(world, p.x, p.y).0 + margins[leg])
                }));
            }
            let deficits: Vec<(f64, f64)> = samples
                .iter()
                .map(|&(t, req)| {
                    // No slack where a fixed end sits: the start and goal
                    // meet their own clearance exactly and cannot move.
                    let fa = if movable[leg] { 1.0 } else { t };
                    let fb = if movable[leg + 1] { 1.0 } else { 1.0 - t };
                    let slack = SLACK_M * fa * fb;
                    (t, req + slack - ((1.0 - t) * z[leg] + t * z[leg + 1]))
                })
                .collect();
            if deficits.iter().all(|&(_, d)| d <= SLACK_M) {
                continue;
            }
            match least_lift(&deficits, !movable[leg], !movable[leg + 1]) {
                Some((da, db)) => {
                    z[leg] += da;
                    z[leg + 1] += db;
                    changed |= da > 0.0 || db > 0.0;
                }
                None => {
                    let worst = deficits.iter().map(|p| p.1).fold(0.0, f64::max) - SLACK_M;
                    let msg = format!(
                        "leg from item {} to item {} is {:.2} m short of its clearance and neither end may be raised",
                        pts0[leg].item,
                        pts0[leg + 1].item,
                        worst
                    );
                    note(&mut stuck, format!("clearance {leg}"), msg);
                }
            }
        }
        // Climb limits, propagated backwards (raise the points before a
        // too-steep climb), then descent limits forwards (raise the points
        // after a too-steep descent). A spread that would have to raise a
        // fixed point (start, goal) cannot work; then nothing is raised for
        // it, as lifting would only move the violation towards that point.
        for i in (0..last).rev() {
            if z[i] >= z[i + 1] - g_up * (hc[i + 1] - hc[i]) - 1e-9 {
                continue;
            }
            if let Some(fixed) = (0..=i).rev().find(|&j| !spreadable[j]) {
                let short = z[i + 1] - g_up * (hc[i + 1] - hc[fixed]) - z[fixed];
                if short > 1e-9 {
                    note(
                        &mut stuck,
                        format!("climb {i}"),
                        format!(
                            "the climb into item {} is steeper than the limit (gradient {:.2}) and cannot be spread: item {} would have to be {:.2} m higher",
                            pts0[i + 1].item, g_up, pts0[fixed].item, short
                        ),
                    );
                    continue;
                }
            }
            z[i] = z[i + 1] - (g_up * (hc[i + 1] - hc[i]) - SLOPE_SLACK_M).max(0.0);
            changed = true;
        }
        for i in 0..last {
            if z[i + 1] >= z[i] - g_down * (hc[i + 1] - hc[i]) - 1e-9 {
                continue;
            }
            if let Some(fixed) = (i + 1..=last).find(|&j| !spreadable[j]) {
                let short = z[i] - g_down * (hc[fixed] - hc[i]) - z[fixed];
                if short > 1e-9 {
                    note(
                        &mut stuck,
                        format!("descent {i}"),
                        format!(
                            "the descent from item {} is steeper than the limit (gradient {:.2}) and cannot be spread: item {} would have to be {:.2} m higher",
                            pts0[i].item, g_down, pts0[fixed].item, short
                        ),
                    );
                    continue;
                }
            }
            z[i + 1] = z[i] - (g_down * (hc[i + 1] - hc[i]) - SLOPE_SLACK_M).max(0.0);
            changed = true;
        }
        if !changed {
            break;
        }
    }

    // Write the new altitudes back and record the lifts.
    for (i, p) in pts0.iter().enumerate() {
        let lift = z[i] - p.at.z;
        if lift <= 0.0 {
            continue;
        }
        match &mut mission.items[p.index] {
            Item::Takeoff { at, lift_m }
            | Item::Waypoint { at, lift_m }
            | Item::LoiterTime { at, lift_m, .. } => {
                at.map.z = z[i];
                *lift_m += lift;
                report.lifted.push((p.item, lift));
            }
            _ => {}
        }
    }
    // A LAND after a raised goal-side waypoint flies at that altitude;
    // nothing to move for it.
    let top = mission.anchor.home_map().z + vehicle.max_alt_above_home;
    for (i, p) in pts0.iter().enumerate() {
        if z[i] > top + 1e-6 && mission.items[p.index].lift_m() > 0.0 {
            stuck.push((
                format!("altitude {i}"),
                format!(
                "item {} had to be raised to {:.2} m, above the vehicle's {:.0} m limit above home",
                p.item,
                z[i] - mission.anchor.home_map().z,
                vehicle.max_alt_above_home
            ),
            ));
        }
    }
    report.unresolved = stuck.into_iter().map(|(_, msg)| msg).collect();
    report
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::check::{check, Rules};
    use crate::mission::model::{Anchor, MapPoint, Position};
    use crate::mission::raw::RawHome;
    use crate::terrain::{Cylinder, Surface};

    struct Hill;
    impl Surface for Hill {
        fn height(&self, x: f64, y: f64) -> f64 {
            30.0 * (-((x - 50.0) / 10.0).powi(2) - ((y - 50.0) / 10.0).powi(2)).exp()
        }
    }

    fn mission(points: &[[f64; 3]]) -> Mission {
        let anchor = Anchor::new(
            RawHome {
                lat: 47.3977,
                lon: 8.5456,
                alt_amsl: 488.0,
            },
            MapPoint {
                x: points[0][0],
                y: points[0][1],
                z: 0.0,
            },
        )
        .unwrap();
        let pos = |p: [f64; 3]| Position::new(MapPoint::from_array(p), Hill.height(p[0], p[1]));
        let mut items = vec![Item::Takeoff {
            at: pos(points[0]),
            lift_m: 0.0,
        }];
        items.extend(points[1..].iter().map(|&p| Item::Waypoint {
            at: pos(p),
            lift_m: 0.0,
        }));
        let last = points[points.len() - 1];
        items.push(Item::Land {
            at: pos([last[0], last[1], 0.0]),
        });
        Mission {
            anchor,
            items,
            acceptance_radius: 1.0,
        }
    }

    /// The hill on a 100 m map without obstacles.
    fn hill_world() -> Surroundings<'static> {
        Surroundings {
            surface: &Hill,
            obstacles: &[],
            map_size: [100.0, 100.0],
        }
    }

    /// Start, goal and three waypoints across the hill, the middle one
    /// about 4 m short of h_safe over the top.
    const OVER_THE_HILL: [[f64; 3]; 5] = [
        [10.0, 50.0, 10.0],
        [30.0, 50.0, 30.0],
        [50.0, 50.0, 36.0],
        [70.0, 50.0, 30.0],
        [90.0, 50.0, 16.0],
    ];

    fn vehicle() -> VehicleConfig {
        VehicleConfig {
            cruise_speed: 2.0,
            ..Default::default()
        }
    }

    #[test]
    fn least_lift_solves_small_programmes() {
        // A deficit of 1 at the middle: a = b = 1 (any split with a + b = 2).
        let (a, b) = least_lift(&[(0.5, 1.0)], false, false).unwrap();
        assert!((a + b - 2.0).abs() < 1e-12);
        // Near one end, lift mostly that end.
        let (a, b) = least_lift(&[(0.1, 0.9)], false, false).unwrap();
        assert!((a - 1.0).abs() < 1e-9 && b.abs() < 1e-9, "{a} {b}");
        // Two deficits at the ends: both ends, exactly.
        let (a, b) = least_lift(&[(0.0, 2.0), (1.0, 3.0), (0.5, 1.0)], false, false).unwrap();
        assert!((a - 2.0).abs() < 1e-9 && (b - 3.0).abs() < 1e-9);
        // Fixed start: all on the far end.
        let (a, b) = least_lift(&[(0.5, 1.0)], true, false).unwrap();
        assert!(a == 0.0 && (b - 2.0).abs() < 1e-12);
        assert!(least_lift(&[(0.5, 1.0)], true, true).is_none());
        assert_eq!(least_lift(&[(0.5, -1.0)], true, true), Some((0.0, 0.0)));
    }

    #[test]
    fn repair_lifts_a_leg_over_the_hill_and_check_passes() {
        let mut m = mission(&OVER_THE_HILL);
        let world = hill_world();
        let rules = Rules {
            h_safe: 10.0,
            d_min: 5.0,
            vehicle: vehicle(),
        };
        assert!(!check(&m, &world, &rules).passed());
        let rep = repair(&mut m, &world, 10.0, &rules.vehicle);
        assert!(rep.unresolved.is_empty(), "{:?}", rep.unresolved);
        let after = check(&m, &world, &rules);
        assert!(after.passed(), "{:#?}", after.violations);
        // The hilltop waypoint needed about 4 m; nothing should be lifted
        // far more than that.
        assert!(rep.max_lift() > 3.9 && rep.max_lift() < 6.0, "{rep:?}");
        // Lifts are recorded on the items.
        let recorded: f64 = m.items.iter().map(Item::lift_m).sum();
        assert!((recorded - rep.total_lift()).abs() < 1e-9);
        // Start and goal did not move.
        let pts = flight_points(&m);
        assert_eq!(pts[0].at.z, 10.0);
        assert_eq!(pts[pts.len() - 1].at.z, 16.0);
    }

    #[test]
    fn repair_spreads_a_climb_that_got_too_steep() {
        // Obstacle right after a low waypoint: raising over it would make a
        // climb steeper than the gradient allows, so earlier waypoints rise.
        let obstacles = [Cylinder {
            x: 40.0,
            y: 10.0,
            radius: 4.0,
            height: 25.0,
        }];
        let world = Surroundings {
            surface: &Hill,
            obstacles: &obstacles,
            map_size: [100.0, 100.0],
        };
        let mut m = mission(&[
            [0.0, 10.0, 10.0],
            [10.0, 10.0, 12.0],
            [20.0, 10.0, 12.0],
            [30.0, 10.0, 12.0],
            [40.0, 10.0, 20.0],
            [50.0, 10.0, 30.0],
            [60.0, 10.0, 30.0],
            [80.0, 10.0, 30.0],
            [100.0, 10.0, 30.0],
        ]);
        // Without slowing down, the climb must keep the rate at cruise speed.
        let rules = Rules {
            h_safe: 10.0,
            d_min: 5.0,
            vehicle: VehicleConfig {
                slow_steep_legs: false,
                ..vehicle()
            },
        };
        let mut slowed = m.clone();
        let rep = repair(&mut m, &world, 10.0, &rules.vehicle);
        assert!(rep.unresolved.is_empty(), "{:?}", rep.unresolved);
        let after = check(&m, &world, &rules);
        assert!(after.passed(), "{:#?}", after.violations);
        assert!(
            rep.lifted.iter().any(|&(item, _)| item == 3),
            "earlier waypoints rise too: {rep:?}"
        );
        // Allowed to slow down, only the angle limit spreads the climb and
        // the steep legs are flown slower: less lift, and the check passes.
        let rules = Rules {
            vehicle: vehicle(),
            ..rules
        };
        let rep_slow = repair(&mut slowed, &world, 10.0, &rules.vehicle);
        assert!(
            rep_slow.total_lift() < rep.total_lift(),
            "{rep_slow:?} vs {rep:?}"
        );
        assert!(!crate::mission::speed::slow_steep_legs(&mut slowed, &rules.vehicle).is_empty());
        let after = check(&slowed, &world, &rules);
        assert!(after.passed(), "{:#?}", after.violations);
    }

    #[test]
    fn a_steep_descent_into_the_goal_raises_it_only_above_a_landing() {
        // From 40 m down to a 10 m goal over 30 m horizontally: at a 0.75
        // descent gradient that needs 40 m of run; raising the waypoints in
        // between would only move the steep part onto the goal.
        let points = [
            [0.0, 10.0, 10.0],
            [10.0, 10.0, 40.0],
            [20.0, 10.0, 30.0],
            [30.0, 10.0, 20.0],
            [40.0, 10.0, 10.0],
        ];
        let world = hill_world();
        let v = VehicleConfig {
            cruise_speed: 2.0,
            max_climb_rate: 10.0,
            slow_steep_legs: false,
            ..Default::default()
        };
        // Ending at the goal (no LAND): the goal stays and nothing on the
        // descent rises (the too-steep climb out of the start is spread by
        // raising the takeoff).
        let mut m = mission(&points);
        m.items.pop();
        let rep = repair(&mut m, &world, 10.0, &v);
        assert!(rep.lifted.iter().all(|&(item, _)| item == 1), "{rep:?}");
        assert!(rep.unresolved.iter().any(|u| u.contains("descent from item 2") && u.contains("item 5 would have to be")), "{rep:?}");
        // Landing there: the goal may be reached higher (the vertical
        // descent still passes through it), and the descent spreads.
        let mut m = mission(&points);
        let rep = repair(&mut m, &world, 10.0, &v);
        assert!(rep.unresolved.is_empty(), "{rep:?}");
        assert!(rep.lifted.iter().any(|&(item, _)| item == 5), "{rep:?}");
        let rules = Rules {
            h_safe: 10.0,
            d_min: 5.0,
            vehicle: v,
        };
        let after = check(&m, &world, &rules);
        assert!(after.passed(), "{:#?}", after.violations);
    }

    #[test]
    fn a_climb_too_steep_out_of_the_start_raises_the_takeoff() {
        // 10 m up to 30 m within 10 m: steeper than 60 degrees; only the
        // takeoff can absorb it (a vertical climb over the start).
        let mut m = mission(&[[0.0, 10.0, 10.0], [10.0, 10.0, 30.0], [30.0, 10.0, 30.0]]);
        let world = hill_world();
        let rules = Rules {
            h_safe: 10.0,
            d_min: 5.0,
            vehicle: vehicle(),
        };
        let rep = repair(&mut m, &world, 10.0, &rules.vehicle);
        assert!(rep.unresolved.is_empty(), "{rep:?}");
        assert_eq!(rep.lifted.len(), 1, "{rep:?}");
        assert_eq!(rep.lifted[0].0, 1);
        assert!(matches!(m.items[0], Item::Takeoff { lift_m, .. } if lift_m > 2.0));
        crate::mission::speed::slow_steep_legs(&mut m, &rules.vehicle);
        let after = check(&m, &world, &rules);
        assert!(after.passed(), "{:#?}", after.violations);
    }

    #[test]
    fn a_second_repair_reports_the_same_problems_and_lifts_nothing() {
        // The hill needs item 3 about 4 m higher, above a 30 m ceiling.
        let mut m = mission(&OVER_THE_HILL);
        let world = hill_world();
        let v = VehicleConfig {
            max_alt_above_home: 30.0,
            ..vehicle()
        };
        let first = repair(&mut m, &world, 10.0, &v);
        assert!(
            first.unresolved.iter().any(|u| u.contains("item 3")),
            "{first:?}"
        );
        let second = repair(&mut m, &world, 10.0, &v);
        assert_eq!(second.unresolved, first.unresolved);
        assert!(second.lifted.is_empty(), "{second:?}");
    }

    #[test]
    fn impossible_repairs_are_reported() {
        // Start and goal alone, with the hill between them: neither may move.
        let mut m = mission(&[[10.0, 50.0, 10.0], [90.0, 50.0, 10.0]]);
        let world = hill_world();
        let rep = repair(&mut m, &world, 10.0, &vehicle());
        assert_eq!(rep.unresolved.len(), 1, "{rep:?}");
        assert!(rep.unresolved[0].contains("neither end may be raised"));
    }
}
