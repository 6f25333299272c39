//! Slowing down for steep legs.
//!
//! A multirotor's vertical speed is limited (WPNAV_SPEED_UP/DN on
//! ArduCopter, MPC_Z_VEL_MAX_UP/DN on PX4), so a leg steeper than
//! rate / cruise speed cannot be flown at cruise speed. Margin repair keeps
//! each leg within the climb and descent angles; here every leg that still
//! needs more than the rate limit at its speed gets a DO_CHANGE_SPEED to the
//! fastest speed, rounded down to 0.1 m/s, at which it does not, and the
//! next leg that may go faster gets its speed back. The track is untouched.

use super::check::{flight_points, leg_speeds};
use super::limits::VehicleConfig;
use super::model::{Item, Mission};

/// Speeds are commanded in steps of this, m/s (rounded down, so the rate
/// at the commanded speed never exceeds the limit).
const SPEED_STEP: f64 = 0.1;

/// The fastest horizontal speed at which a leg rising `dz` over horizontal
/// distance `h` keeps the vehicle's rate limits, rounded down to the
/// speed step; `None` for a vertical leg (no horizontal speed helps).
fn rate_limited_speed(vehicle: &VehicleConfig, h: f64, dz: f64) -> Option<f64> {
    if dz == 0.0 {
        return Some(f64::INFINITY);
    }
    let limit = if dz > 0.0 {
        vehicle.max_climb_rate
    } else {
        vehicle.max_descent_rate
    };
    let exact = limit * h / dz.abs();
    let stepped = (exact / SPEED_STEP).floor() * SPEED_STEP;
    (stepped >= SPEED_STEP).then_some(stepped)
}

/// Insert DO_CHANGE_SPEED items so that every leg's vertical rate at its
/// speed is within the limits. Returns (1-based item number of the leg's
/// end, speed) for every leg flown below the speed it had before.
pub(crate) fn slow_steep_legs(mission: &mut Mission, vehicle: &VehicleConfig) -> Vec<(usize, f64)> {
    let pts = flight_points(mission);
    let before = leg_speeds(mission, &pts, vehicle.cruise_speed);
    let wanted: Vec<f64> = pts
        .windows(2)
        .zip(&before)
        .map(|(w, &speed)| {
            let h = w[0].at.horizontal_distance(w[1].at);
            match rate_limited_speed(vehicle, h, w[1].at.z - w[0].at.z) {
                Some(s) => speed.min(s),
                None => speed,
            }
        })
        .collect();
    // Where a leg's speed differs from the one in effect as it starts,
    // command it just before the leg's end item (after any DO items of the
    // mission's own, so this one wins).
    let mut inserts: Vec<(usize, f64)> = Vec::new();
    let mut current = vehicle.cruise_speed;
    for (leg, w) in pts.windows(2).enumerate() {
        let own_change = mission.items[w[0].index + 1..w[1].index]
            .iter()
            .any(|i| matches!(i, Item::ChangeSpeed { .. }));
        let in_effect = if own_change { before[leg] } else { current };
        if wanted[leg] != in_effect {
            inserts.push((w[1].index, wanted[leg]));
        }
        current = wanted[leg];
    }
    for &(at, speed_mps) in inserts.iter().rev() {
        mission.items.insert(at, Item::ChangeSpeed { speed_mps });
    }
    let pts = flight_points(mission);
    let after = leg_speeds(mission, &pts, vehicle.cruise_speed);
    pts.windows(2)
        .zip(after.iter().zip(&before))
        .filter(|(_, (a, b))| a < b)
        .map(|(w, (&a, _))| (w[1].item, a))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::model::{Anchor, MapPoint, Position};
    use crate::mission::raw::RawHome;

    fn vehicle() -> VehicleConfig {
        VehicleConfig {
            cruise_speed: 2.0,
            max_climb_rate: 2.5,
            max_descent_rate: 1.5,
            ..VehicleConfig::default()
        }
    }

    /// TAKEOFF at the first point, then waypoints.
    fn mission(points: &[[f64; 3]]) -> Mission {
        let home = RawHome {
            lat: 47.0,
            lon: 8.0,
            alt_amsl: 400.0,
        };
        let anchor = Anchor::new(home, MapPoint::ORIGIN).unwrap();
        let pos = |p: &[f64; 3]| {
            Position::new(
                MapPoint {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                },
                0.0,
            )
        };
        let mut items = vec![Item::Takeoff {
            at: pos(&points[0]),
            lift_m: 0.0,
        }];
        items.extend(points[1..].iter().map(|p| Item::Waypoint {
            at: pos(p),
            lift_m: 0.0,
        }));
        Mission {
            anchor,
            items,
            acceptance_radius: 1.0,
        }
    }

    fn speeds(m: &Mission) -> Vec<f64> {
        leg_speeds(m, &flight_points(m), 2.0)
    }

    #[test]
    fn a_steep_descent_is_flown_slower_and_the_speed_comes_back() {
        // Legs: level, down 10 m over 10 m (rate 2 m/s at 2 m/s > 1.5),
        // level again.
        let mut m = mission(&[
            [0.0, 0.0, 20.0],
            [10.0, 0.0, 20.0],
            [20.0, 0.0, 10.0],
            [30.0, 0.0, 10.0],
        ]);
        let slowed = slow_steep_legs(&mut m, &vehicle());
        assert_eq!(speeds(&m), vec![2.0, 1.5, 2.0]);
        // TAKEOFF, WP, SPEED 1.5, WP, SPEED 2, WP.
        assert_eq!(m.items.len(), 6);
        assert_eq!(m.items[2], Item::ChangeSpeed { speed_mps: 1.5 });
        assert_eq!(m.items[4], Item::ChangeSpeed { speed_mps: 2.0 });
        assert_eq!(slowed, vec![(4, 1.5)]);
    }

    #[test]
    fn the_rounded_speed_keeps_the_rate_and_shallow_legs_are_left_alone() {
        // Climb 7 m over 5 m: 2.5 * 5 / 7 = 1.79 -> 1.7 m/s (1.7 * 7 / 5 =
        // 2.38 m/s of climb, within the limit).
        let mut m = mission(&[[0.0, 0.0, 10.0], [5.0, 0.0, 17.0], [15.0, 0.0, 18.0]]);
        slow_steep_legs(&mut m, &vehicle());
        let s = speeds(&m);
        assert!((s[0] - 1.7).abs() < 1e-9, "{s:?}");
        assert_eq!(s[1], 2.0);
        let mut flat = mission(&[[0.0, 0.0, 10.0], [20.0, 0.0, 12.0]]);
        assert!(slow_steep_legs(&mut flat, &vehicle()).is_empty());
        assert_eq!(flat.items.len(), 2);
    }

    #[test]
    fn consecutive_steep_legs_share_one_change() {
        let mut m = mission(&[[0.0, 0.0, 30.0], [10.0, 0.0, 20.0], [20.0, 0.0, 10.0]]);
        slow_steep_legs(&mut m, &vehicle());
        assert_eq!(speeds(&m), vec![1.5, 1.5]);
        let changes = m
            .items
            .iter()
            .filter(|i| matches!(i, Item::ChangeSpeed { .. }))
            .count();
        assert_eq!(changes, 1);
    }
}
