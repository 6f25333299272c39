//! How long the autopilot takes to fly a mission, takeoff to landing.
//!
//! The mission is flown as ArduCopter flies it in AUTO (AC_WPNav's S-curves):
//! - the takeoff climbs vertically at the takeoff rate;
//! - every straight leg is a jerk-limited speed profile that starts and
//!   ends at rest, with its speed and acceleration limits projected onto
//!   the leg (the fastest speed at which neither the horizontal speed nor
//!   the climb or descent rate exceeds the vehicle's, as the autopilot's
//!   kinematic limit does), at the horizontal speed in effect (WPNAV_SPEED
//!   or the last DO_CHANGE_SPEED);
//! - at a waypoint followed by another one, the next leg starts while this
//!   one is still braking: once this leg's remaining time is no more than
//!   the next leg's acceleration time, as soon as the blended position at
//!   the middle of the overlap is within the waypoint radius of the corner
//!   and the blended speed no faster than either leg's. A straight line of
//!   waypoints is so flown at speed and a sharp corner almost stops;
//! - the leg to a LAND point ends at rest above it, then the vehicle
//!   descends at LAND_SPEED_HIGH (WPNAV_SPEED_DN) to LAND_ALT_LOW above the
//!   ground and at LAND_SPEED below it;
//! - LOITER_TIME adds its time; RTL is flown straight home at the current
//!   altitude and landed there (the autopilot's RTL altitude is not known
//!   here).
//!
//! Two constants were measured on ArduCopter SITL (docs/flight-time.md
//! gives the command and the table): the time from arming to leaving the
//! ground, and from touchdown to the autopilot disarming.
//!
//! PX4 missions are estimated with the same model and PX4's parameters.

use super::check::{Rule, Violation};
use super::limits::VehicleConfig;
use super::model::{Item, MapPoint, Mission};
use super::vehicle_params::FlightParams;

/// Share of `vehicle.endurance_s` kept in reserve: a mission is refused
/// when its estimate exceeds the rest. 20 % of the battery left at landing
/// is the usual margin for multirotors, and covers the estimate's own
/// error (within 10 % on SITL, docs/flight-time.md) with room for wind.
pub(crate) const ENDURANCE_RESERVE: f64 = 0.2;

/// Arming to lifting off, seconds: motor spool-up and the takeoff's
/// throttle ramp (measured on ArduCopter SITL).
pub(crate) const ARM_TO_LIFTOFF_S: f64 = 2.0;
/// Touchdown to disarm, seconds: the land detector's confirmation and
/// spool-down (measured on ArduCopter SITL).
pub(crate) const TOUCHDOWN_TO_DISARM_S: f64 = 2.0;
/// Time step of the corner-blend search, seconds (the autopilot's own
/// loop runs at 400 Hz; 10 ms moves the estimate by far less than 1 %).
const BLEND_STEP_S: f64 = 0.01;

/// The estimate and its parts, seconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlightTime {
    /// Arming to the top of the takeoff climb.
    pub takeoff_s: f64,
    /// The legs between the takeoff and the final descent, with loiters.
    pub legs_s: f64,
    /// The final vertical descent and the disarm.
    pub landing_s: f64,
}

impl FlightTime {
    /// Takeoff to landing, seconds.
    pub fn total_s(&self) -> f64 {
        self.takeoff_s + self.legs_s + self.landing_s
    }
}

/// A jerk-limited speed profile along one straight path from rest to rest: accelerate to `peak`, cruise, brake.
#[derive(Debug, Clone, Copy)]
struct Profile {
    peak: f64,
    accel: f64,
    jerk: f64,
    /// Duration of the acceleration (and of the braking), seconds.
    t_acc: f64,
    /// Duration of the cruise, seconds.
    t_cruise: f64,
}

/// Time and distance to go from rest to `v` with acceleration `a` and jerk
/// `j` (constant-jerk ramps, constant acceleration between them when `a`
/// is reached).
fn ramp(v: f64, a: f64, j: f64) -> (f64, f64) {
    let t = if v >= a * a / j {
        v / a + a / j
    } else {
        2.0 * (v / j).sqrt()
    };
    (t, v * t / 2.0)
}

impl Profile {
    fn new(len: f64, vmax: f64, a: f64, j: f64) -> Profile {
        let (t, d) = ramp(vmax, a, j);
        if 2.0 * d <= len {
            return Profile {
                peak: vmax,
                accel: a,
                jerk: j,
                t_acc: t,
                t_cruise: (len - 2.0 * d) / vmax,
            };
        }
        // Too short to reach vmax: the peak whose two ramps fill the leg.
        let (mut lo, mut hi) = (0.0, vmax);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if 2.0 * ramp(mid, a, j).1 <= len {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Profile {
            peak: lo,
            accel: a,
            jerk: j,
            t_acc: ramp(lo, a, j).0,
            t_cruise: 0.0,
        }
    }

    fn duration(&self) -> f64 {
        2.0 * self.t_acc + self.t_cruise
    }

    /// (distance, speed, acceleration) `t` seconds into the acceleration
    /// ramp.
    fn ramp_at(&self, t: f64) -> (f64, f64, f64) {
        let (a, j, v) = (self.accel, self.jerk, self.peak);
        let t = t.clamp(0.0, self.t_acc);
        let d_end = v * self.t_acc / 2.0;
        // The ramp is symmetric: its second half mirrors the first about
        // its middle, counted back from the end (speed v, distance d_end).
        let (tj, tc) = if v >= a * a / j {
            (a / j, self.t_acc - 2.0 * a / j)
        } else {
            (self.t_acc / 2.0, 0.0)
        };
        if t <= tj {
            (j * t.powi(3) / 6.0, j * t * t / 2.0, j * t)
        } else if t <= tj + tc {
            let (d1, v1) = (j * tj.powi(3) / 6.0, j * tj * tj / 2.0);
            let s = t - tj;
            (d1 + v1 * s + a * s * s / 2.0, v1 + a * s, a)
        } else {
            let s = self.t_acc - t;
            (
                d_end - (v * s - j * s.powi(3) / 6.0),
                v - j * s * s / 2.0,
                j * s,
            )
        }
    }

    /// (distance still to go, speed, deceleration) `remaining` seconds
    /// before the end.
    fn before_end(&self, remaining: f64) -> (f64, f64, f64) {
        self.ramp_at(remaining.min(self.t_acc))
    }
}

/// The largest speed (or acceleration) along a direction with horizontal
/// part `h` and vertical part `dz` whose horizontal component is within
/// `xy` and vertical component within `up` / `down`.
fn kinematic_limit(h: f64, dz: f64, xy: f64, up: f64, down: f64) -> f64 {
    let len = (h * h + dz * dz).sqrt();
    if len <= 0.0 {
        return xy;
    }
    let mut lim = f64::INFINITY;
    if h > 0.0 {
        lim = lim.min(xy * len / h);
    }
    if dz > 0.0 {
        lim = lim.min(up * len / dz);
    } else if dz < 0.0 {
        lim = lim.min(down * len / -dz);
    }
    lim
}

struct Leg {
    from: MapPoint,
    to: MapPoint,
    profile: Profile,
    /// The next leg may start before this one ends (a waypoint follows).
    blends: bool,
}

fn leg(from: MapPoint, to: MapPoint, speed_xy: f64, p: &FlightParams, blends: bool) -> Leg {
    let h = from.horizontal_distance(to);
    let dz = to.z - from.z;
    let vmax = kinematic_limit(h, dz, speed_xy, p.speed_up, p.speed_down);
    let amax = kinematic_limit(h, dz, p.accel_xy, p.accel_z, p.accel_z);
    Leg {
        from,
        to,
        profile: Profile::new(from.distance(to), vmax, amax, p.jerk),
        blends,
    }
}

fn unit(a: MapPoint, b: MapPoint) -> [f64; 3] {
    let d = a.distance(b);
    if d <= 0.0 {
        return [0.0; 3];
    }
    [(b.x - a.x) / d, (b.y - a.y) / d, (b.z - a.z) / d]
}

/// Seconds the next leg overlaps the end of this one. The blend must also
/// keep the horizontal acceleration within the corner acceleration (twice
/// the horizontal one, ArduCopter's default when WPNAV_ACCEL_C is 0) and
/// the vertical one within the vertical limit.
fn overlap(this: &Leg, next: &Leg, p: &FlightParams) -> f64 {
    let (u1, u2) = (unit(this.from, this.to), unit(next.from, next.to));
    let longest = this.profile.t_acc.min(next.profile.t_acc);
    let speed_min = this.profile.peak.min(next.profile.peak);
    let mut tau = longest;
    while tau > 0.0 {
        let (rem, v1, a1) = this.profile.before_end(tau / 2.0);
        let (gone, v2, a2) = next.profile.ramp_at(tau / 2.0);
        let pos: f64 = (0..3)
            .map(|k| (-rem * u1[k] + gone * u2[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        let vel: f64 = (0..3)
            .map(|k| (v1 * u1[k] + v2 * u2[k]).powi(2))
            .sum::<f64>()
            .sqrt();
        // Braking along u1, accelerating along u2.
        let acc: Vec<f64> = (0..3).map(|k| -a1 * u1[k] + a2 * u2[k]).collect();
        let acc_xy = acc[0].hypot(acc[1]);
        if pos < p.wp_radius
            && vel <= speed_min + 1e-9
            && acc_xy <= 2.0 * p.accel_xy + 1e-9
            && acc[2].abs() <= p.accel_z + 1e-9
        {
            return tau;
        }
        tau -= BLEND_STEP_S;
    }
    0.0
}

/// Time to climb or descend `dz` metres vertically at `rate` (m/s) with
/// acceleration `accel` and jerk `jerk`, seconds.
fn vertical(dz: f64, rate: f64, accel: f64, jerk: f64) -> f64 {
    if dz <= 0.0 {
        return 0.0;
    }
    Profile::new(dz, rate, accel, jerk).duration()
}

/// Estimate the flight time of `mission` flown with the parameters `p`.
/// `home` is where the vehicle stands before takeoff, map metres.
pub fn estimate(mission: &Mission, p: &FlightParams) -> FlightTime {
    let mut out = FlightTime::default();
    let home = mission.anchor.home_map();
    let mut at: Option<MapPoint> = None;
    let mut speed = p.speed_xy;
    // Legs flown one after another without stopping, blended at corners.
    let mut run: Vec<Leg> = Vec::new();
    let flush = |run: &mut Vec<Leg>, out: &mut FlightTime| {
        for (k, l) in run.iter().enumerate() {
            out.legs_s += l.profile.duration();
            if let Some(n) = run.get(k + 1) {
                if l.blends {
                    out.legs_s -= overlap(l, n, p);
                }
            }
        }
        run.clear();
    };
    let landing = |from_z: f64, ground: f64| {
        let h = (from_z - ground).max(0.0);
        let low = h.min(p.land_alt_low);
        vertical(h - low, p.land_speed_high, p.accel_z, p.jerk) + low / p.land_speed
    };
    let mut landed = false;
    for (i, item) in mission.items.iter().enumerate() {
        let next_is_wp = mission.items[i + 1..]
            .iter()
            .find(|it| it.position().is_some() || matches!(it, Item::ReturnToLaunch))
            .is_some_and(|it| matches!(it, Item::Waypoint { .. }));
        match *item {
            Item::Takeoff { at: top, .. } => {
                let climb = top.map.z - home.z;
                out.takeoff_s +=
                    ARM_TO_LIFTOFF_S + vertical(climb, p.takeoff_speed, p.accel_z, p.jerk);
                at = Some(top.map);
            }
            Item::Waypoint { at: to, .. } | Item::Other { at: Some(to), .. } => {
                if let Some(from) = at {
                    let blends = matches!(item, Item::Waypoint { .. }) && next_is_wp;
                    run.push(leg(from, to.map, speed, p, blends));
                }
                at = Some(to.map);
            }
            Item::LoiterTime {
                at: to, seconds, ..
            } => {
                if let Some(from) = at {
                    run.push(leg(from, to.map, speed, p, false));
                }
                flush(&mut run, &mut out);
                out.legs_s += seconds;
                at = Some(to.map);
            }
            Item::ChangeSpeed { speed_mps } => {
                if speed_mps > 0.0 {
                    speed = speed_mps;
                }
            }
            Item::Land { at: touch } => {
                if let Some(from) = at {
                    let above = MapPoint {
                        z: from.z,
                        ..touch.map
                    };
                    run.push(leg(from, above, speed, p, false));
                    flush(&mut run, &mut out);
                    out.landing_s += landing(from.z, touch.map.z) + TOUCHDOWN_TO_DISARM_S;
                }
                landed = true;
                break;
            }
            Item::ReturnToLaunch => {
                if let Some(from) = at {
                    let above = MapPoint { z: from.z, ..home };
                    run.push(leg(from, above, speed, p, false));
                    flush(&mut run, &mut out);
                    out.landing_s += landing(from.z, home.z) + TOUCHDOWN_TO_DISARM_S;
                }
                landed = true;
                break;
            }
            Item::Other { at: None, .. } => {}
        }
    }
    flush(&mut run, &mut out);
    if !landed {
        // A mission that ends in the air: the time to its last point.
        out.landing_s = 0.0;
    }
    out
}

/// The endurance rule: a violation at `last_item` when the estimate
/// exceeds `vehicle.endurance_s` less the reserve; None when it does not
/// or no endurance is given.
pub(crate) fn endurance_violation(
    time: &FlightTime,
    vehicle: &VehicleConfig,
    last_item: usize,
) -> Option<Violation> {
    let endurance = vehicle.endurance_s?;
    let limit = endurance * (1.0 - ENDURANCE_RESERVE);
    let est = time.total_s();
    (est > limit).then(|| Violation {
        item: last_item,
        rule: Rule::Endurance,
        measured: est,
        limit,
        detail: format!(
            "vehicle.endurance_s {endurance} s less a {:.0} % reserve",
            ENDURANCE_RESERVE * 100.0
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::model::{Anchor, Position};
    use crate::mission::raw::{Firmware, RawHome};

    fn mission(points: &[[f64; 3]], land: bool) -> Mission {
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
        if land {
            let last = points[points.len() - 1];
            items.push(Item::Land {
                at: pos(&[last[0], last[1], 0.0]),
            });
        }
        Mission {
            anchor,
            items,
            acceptance_radius: 1.0,
        }
    }

    fn ap() -> FlightParams {
        FlightParams::defaults(Firmware::ArduPilot)
    }

    #[test]
    fn a_long_level_leg_takes_its_length_over_the_speed_plus_the_ramps() {
        let t = estimate(
            &mission(&[[0.0, 0.0, 20.0], [1000.0, 0.0, 20.0]], false),
            &ap(),
        );
        // 1000 m at 10 m/s; the ramps (2.5 m/s/s, 1 m/s/s/s) cost
        // t_acc - d_acc / v each: (6.5 - 32.5 / 10) s = 3.25 s.
        assert!((t.legs_s - (100.0 + 6.5)).abs() < 1e-6, "{t:?}");
    }

    #[test]
    fn climbs_are_flown_at_the_climb_rate_not_the_horizontal_speed() {
        // 100 m up over 100 m: the climb rate (2.5 m/s) binds, not 10 m/s.
        let t = estimate(
            &mission(&[[0.0, 0.0, 10.0], [100.0, 0.0, 110.0]], false),
            &ap(),
        );
        assert!(t.legs_s > 100.0 / 2.5, "{t:?}");
        let mut fast = ap();
        fast.speed_up = 5.0;
        let f = estimate(
            &mission(&[[0.0, 0.0, 10.0], [100.0, 0.0, 110.0]], false),
            &fast,
        );
        assert!(f.legs_s < t.legs_s * 0.65, "{f:?} vs {t:?}");
    }

    #[test]
    fn collinear_waypoints_cost_nothing_and_a_sharp_corner_costs_a_stop() {
        let p = ap();
        let one = estimate(&mission(&[[0.0, 0.0, 20.0], [400.0, 0.0, 20.0]], false), &p);
        let split = estimate(
            &mission(
                &[[0.0, 0.0, 20.0], [200.0, 0.0, 20.0], [400.0, 0.0, 20.0]],
                false,
            ),
            &p,
        );
        assert!(
            (split.legs_s - one.legs_s).abs() < 0.5,
            "{split:?} vs {one:?}"
        );
        // A right angle: the legs overlap only while the blend stays within
        // the waypoint radius, so it costs more than a straight line and
        // less than stopping.
        let corner = estimate(
            &mission(
                &[[0.0, 0.0, 20.0], [200.0, 0.0, 20.0], [200.0, 200.0, 20.0]],
                false,
            ),
            &p,
        );
        let half = estimate(&mission(&[[0.0, 0.0, 20.0], [200.0, 0.0, 20.0]], false), &p);
        assert!(
            corner.legs_s > split.legs_s + 1.0,
            "{corner:?} vs {split:?}"
        );
        assert!(corner.legs_s < 2.0 * half.legs_s, "{corner:?} vs {half:?}");
    }

    #[test]
    fn a_mission_longer_than_the_endurance_less_the_reserve_is_refused() {
        let m = mission(&[[0.0, 0.0, 20.0], [1000.0, 0.0, 20.0]], true);
        let t = estimate(&m, &ap());
        let mut v = VehicleConfig::default();
        assert!(
            endurance_violation(&t, &v, 3).is_none(),
            "no endurance given"
        );
        v.endurance_s = Some(t.total_s() / (1.0 - ENDURANCE_RESERVE) + 1.0);
        assert!(endurance_violation(&t, &v, 3).is_none());
        v.endurance_s = Some(t.total_s());
        let e = endurance_violation(&t, &v, 3).unwrap();
        assert_eq!((e.item, e.rule), (3, Rule::Endurance));
        let line = e.to_string();
        assert!(
            line.contains("estimated flight time") && line.contains("20 % reserve"),
            "{line}"
        );
    }

    #[test]
    fn landing_is_fast_above_land_alt_low_and_slow_below() {
        let t = estimate(&mission(&[[0.0, 0.0, 30.0]], true), &ap());
        // 20 m at 1.5 m/s (with its ramps) and 10 m at 0.5 m/s.
        let low = 10.0 / 0.5;
        assert!(
            t.landing_s > low + 20.0 / 1.5 + TOUCHDOWN_TO_DISARM_S,
            "{t:?}"
        );
        assert!(
            t.landing_s < low + 20.0 / 1.5 + TOUCHDOWN_TO_DISARM_S + 3.0,
            "{t:?}"
        );
        // Takeoff: arm, then 30 m at 2.5 m/s.
        assert!(t.takeoff_s > ARM_TO_LIFTOFF_S + 12.0, "{t:?}");
    }
}
