//! Tests of the sampler: spacing, chord tolerance and turn limit on arcs,
//! lines, hairpins and random B-splines; the fast distance tests against
//! the exact distance; the mission built per ending.

use super::*;
use crate::mission::raw::RawHome;

/// A quarter circle of radius r in the horizontal plane, climbing.
fn arc(r: f64) -> impl Fn(f64) -> MapPoint {
    move |u: f64| {
        let a = u * std::f64::consts::FRAC_PI_2;
        MapPoint {
            x: r * a.cos(),
            y: r * a.sin(),
            z: 10.0 + 5.0 * u,
        }
    }
}

fn check_invariants(s: &Sampled, curve: &dyn Fn(f64) -> MapPoint, d_min: f64, tol: f64) {
    let first = curve(0.0);
    let last = curve(1.0);
    assert!(
        s.points[0].distance(first) < 1e-12,
        "first waypoint is the start"
    );
    assert!(
        s.points.last().unwrap().distance(last) < 1e-12,
        "last waypoint is the goal"
    );
    for w in s.points.windows(2) {
        assert!(
            w[0].horizontal_distance(w[1]) >= d_min - 1e-9,
            "spacing {}",
            w[0].distance(w[1])
        );
    }
    // Independent check of the chord error on a fine parameter grid:
    // every curve point lies within tol of the polyline.
    for k in 0..=5000 {
        let p = curve(k as f64 / 5000.0);
        let d = s
            .points
            .windows(2)
            .map(|w| distance_to_segment(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(d <= tol + 1e-6, "curve point {k} is {d} m from the legs");
    }
    assert!(s.max_chord_error <= tol + 1e-9);
}

#[test]
fn arc_sampling_meets_spacing_and_chord_tolerance() {
    let curve = arc(50.0);
    let s = sample_curve(&curve, 5.0, 0.5, 180.0).unwrap();
    check_invariants(&s, &curve, 5.0, 0.5);
    // A chord of a circle of radius r with sagitta 0.5 m is
    // 2 sqrt(2 r 0.5) = 14.1 m: the legs should be near that, not 5 m.
    // Every leg but the remainder at the goal is close to that.
    let legs: Vec<f64> = s.points.windows(2).map(|w| w[0].distance(w[1])).collect();
    for l in &legs[..legs.len() - 1] {
        assert!(*l > 12.0 && *l < 14.5, "leg {l} m; all {legs:?}");
    }
}

#[test]
fn tighter_tolerance_gives_more_waypoints() {
    let curve = arc(50.0);
    let loose = sample_curve(&curve, 1.0, 1.0, 180.0).unwrap();
    let tight = sample_curve(&curve, 1.0, 0.1, 180.0).unwrap();
    check_invariants(&tight, &curve, 1.0, 0.1);
    assert!(tight.points.len() > loose.points.len());
}

#[test]
fn straight_line_is_two_waypoints() {
    let line = |u: f64| MapPoint {
        x: 100.0 * u,
        y: 0.0,
        z: 20.0,
    };
    let s = sample_curve(&line, 5.0, 0.5, 180.0).unwrap();
    assert_eq!(s.points.len(), 2);
    assert!(s.max_chord_error < 1e-9);
}

#[test]
fn spacing_wins_over_tolerance_on_a_tight_curve() {
    // Radius 3 m: within 5 m of arc the chord error exceeds 0.5 m.
    let curve = arc(3.0);
    let s = sample_curve(&curve, 2.0, 0.05, 180.0).unwrap();
    for w in s.points.windows(2) {
        assert!(w[0].horizontal_distance(w[1]) >= 2.0 - 1e-9);
    }
    assert_eq!(s.points.last().copied(), Some(curve(1.0)));
}

proptest::proptest! {
    // Each case samples two splines densely; a few dozen cases cover
    // the shapes without slowing the debug test run.
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(32))]

    /// Random cubic B-splines over a 100 m map, as the planner makes
    /// them: first/last waypoints are start/goal, spacing always holds,
    /// and without a spacing rule every leg is within the tolerance.
    #[test]
    fn random_splines_keep_the_invariants(
        ctrl in proptest::collection::vec((0.0f64..100.0, 0.0f64..100.0, 5.0f64..60.0), 10),
        d_min in 1.0f64..8.0,
        tol in 0.2f64..2.0,
    ) {
        use nalgebra::Vector3;
        let mut pts = vec![Vector3::new(10.0, 10.0, 10.0)];
        pts.extend(ctrl.iter().map(|&(x, y, z)| Vector3::new(x, y, z)));
        pts.push(Vector3::new(90.0, 90.0, 30.0));
        let spline = crate::path::BSpline::new(&pts);
        let curve = |u: f64| {
            let p = spline.point(u);
            MapPoint { x: p.x, y: p.y, z: p.z }
        };
        let s = sample_curve(&curve, d_min, tol, 180.0).unwrap();
        proptest::prop_assert!(s.points[0].distance(curve(0.0)) < 1e-9);
        proptest::prop_assert!(s.points.last().unwrap().distance(curve(1.0)) < 1e-9);
        for w in s.points.windows(2) {
            proptest::prop_assert!(w[0].horizontal_distance(w[1]) >= d_min - 1e-9);
        }
        let free = sample_curve(&curve, 0.0, tol, 180.0).unwrap();
        proptest::prop_assert!(free.max_chord_error <= tol + 1e-9, "{}", free.max_chord_error);
        // With a turn limit: no sharper turn is left, spacing still holds.
        let cut = sample_curve(&curve, d_min, tol, 135.0).unwrap();
        for w in cut.points.windows(3) {
            let turn = heading_change_deg(w[0], w[1], w[2]).unwrap_or(0.0);
            proptest::prop_assert!(turn <= 135.0, "turn {turn}");
        }
        for w in cut.points.windows(2) {
            proptest::prop_assert!(w[0].horizontal_distance(w[1]) >= d_min - 1e-9);
        }
        proptest::prop_assert_eq!(cut.points.last().copied(), Some(curve(1.0)));
    }
}

#[test]
fn turn_backs_are_cut_keeping_start_goal_and_spacing() {
    // East to x = 20, back to x = 14, then east again to x = 50: flown
    // as sampled, the vehicle would stop and reverse twice.
    let hairpin = |u: f64| {
        let x = if u < 0.4 {
            50.0 * u
        } else if u < 0.5 {
            20.0 - 60.0 * (u - 0.4)
        } else {
            14.0 + 72.0 * (u - 0.5)
        };
        MapPoint { x, y: 0.0, z: 20.0 }
    };
    let turns = |s: &Sampled| -> Vec<f64> {
        s.points
            .windows(3)
            .filter_map(|w| heading_change_deg(w[0], w[1], w[2]))
            .collect()
    };
    let kept = sample_curve(&hairpin, 5.0, 0.5, 180.0).unwrap();
    assert_eq!(kept.cut, 0);
    assert!(turns(&kept).iter().any(|&t| t > 135.0), "{:?}", kept.points);
    let s = sample_curve(&hairpin, 5.0, 0.5, 135.0).unwrap();
    assert!(s.cut > 0);
    assert!(turns(&s).iter().all(|&t| t <= 135.0), "{:?}", s.points);
    assert_eq!(s.points[0], hairpin(0.0));
    assert_eq!(s.points.last().copied(), Some(hairpin(1.0)));
    for w in s.points.windows(2) {
        assert!(w[0].horizontal_distance(w[1]) >= 5.0 - 1e-9);
    }
    // The chord error is that of the legs actually kept.
    assert!(s.max_chord_error >= 3.0, "{}", s.max_chord_error);
}

#[test]
fn the_fast_tolerance_test_agrees_with_the_distance() {
    let (a, b) = (
        MapPoint::ORIGIN,
        MapPoint {
            x: 10.0,
            y: 3.0,
            z: -2.0,
        },
    );
    for k in 0..20_000 {
        let f = k as f64 / 20_000.0;
        let p = MapPoint {
            x: 12.0 * f - 1.0,
            y: (37.0 * f).sin() * 2.0,
            z: (11.0 * f).cos(),
        };
        let d = distance_to_segment(p, a, b);
        // Tolerances at, just around and away from the distance itself.
        for tol in [
            d,
            d * (1.0 + 1e-15),
            d * (1.0 - 1e-15),
            d * 1.5,
            d * 0.5,
            0.5,
        ] {
            assert_eq!(within_segment(p, a, b, tol), d <= tol, "{p:?} {tol}");
        }
    }
}

#[test]
fn block_tests_and_chord_error_are_those_point_by_point() {
    let point = |x: f64, y: f64, z: f64| MapPoint { x, y, z };
    // A wiggly curve, and one of plateaus and troughs a block long
    // with ramps between (where the spheres are tight against the
    // farthest points, so a sphere test off by 0.1 % gives a wrong
    // answer).
    let wiggle: Vec<MapPoint> = (0..=3000)
        .map(|k| {
            let u = k as f64 / 3000.0;
            point(
                100.0 * u,
                40.0 + 3.0 * (20.0 * u).sin(),
                20.0 + (53.0 * u).cos(),
            )
        })
        .collect();
    let steps: Vec<MapPoint> = (0..=1280)
        .map(|k| {
            let y = match (k / BLOCK) % 4 {
                0 => (k % BLOCK) as f64 / BLOCK as f64,
                1 => 1.0,
                2 => 1.0 - (k % BLOCK) as f64 / BLOCK as f64,
                _ => 0.0,
            };
            point(1e-4 * k as f64, 2.0 * y, 20.0)
        })
        .collect();
    for (dense, every) in [(&wiggle, 37), (&steps, 4 * BLOCK)] {
        let blocks = Blocks::new(dense);
        for i in (3 * BLOCK..dense.len()).step_by(every) {
            for j in (i + 1..dense.len()).step_by(every - 1).chain([i + every]) {
                let Some(leg) = dense.get(i..=j) else {
                    continue;
                };
                let (a, b) = (dense[i], dense[j]);
                let error = leg
                    .iter()
                    .map(|&p| distance_to_segment(p, a, b))
                    .fold(0.0, f64::max);
                assert_eq!(chord_error(leg), error, "{i}..={j}");
                for tol in [error, error * (1.0 - 1e-15), 0.5, 2.0, 4.0] {
                    let each = dense[i + 1..j]
                        .iter()
                        .all(|&p| within_segment(p, a, b, tol));
                    let by_blocks = blocks.within(dense, i, j, tol);
                    assert_eq!(by_blocks, each, "{i}..{j} {tol}");
                }
            }
        }
    }
}

#[test]
fn dense_points_follow_the_length_not_the_parameter() {
    // 100 m along x at a speed that grows as u^3 (every stretch of
    // parameter a different length), and a curve too long for the cap.
    let point = |x: f64, y: f64, z: f64| MapPoint { x, y, z };
    let uneven = |u: f64| point(100.0 * u.powi(4), 10.0, 20.0);
    let dense = densify(&uneven).unwrap();
    assert_eq!(dense[0], uneven(0.0));
    assert_eq!(*dense.last().unwrap(), uneven(1.0));
    let gaps: Vec<f64> = dense.windows(2).map(|w| w[1].x - w[0].x).collect();
    assert!(gaps.iter().all(|&g| g > 0.0), "in order along the curve");
    let widest = gaps.iter().copied().fold(0.0, f64::max);
    assert!(widest <= DENSE_STEP_M * 1.01, "widest gap {widest} m");
    // About 1 000 points for the length, at most one more per coarse
    // step; uniform parameters as fine as the fastest stretch would
    // take 4 000.
    assert!(dense.len() <= 1001 + COARSE, "{} points", dense.len());
    let long = |u: f64| point(1e6 * u, 10.0, 20.0);
    let dense = densify(&long).unwrap();
    assert!(dense.len() <= MAX_DENSE, "{} points", dense.len());
    assert_eq!(*dense.last().unwrap(), long(1.0));
}

#[test]
fn bad_settings_are_refused() {
    let curve = arc(10.0);
    assert!(sample_curve(&curve, 5.0, 0.0, 180.0).is_err());
    assert!(sample_curve(&curve, f64::NAN, 0.5, 180.0).is_err());
    let bad = |_u: f64| MapPoint {
        x: f64::NAN,
        y: 0.0,
        z: 0.0,
    };
    assert!(matches!(
        sample_curve(&bad, 1.0, 0.5, 180.0),
        Err(SamplingError::NonFinite(_))
    ));
}

#[test]
fn mission_structure_per_ending() {
    let anchor = Anchor::new(
        RawHome {
            lat: -35.363262,
            lon: 149.165237,
            alt_amsl: 584.0,
        },
        MapPoint::ORIGIN,
    )
    .unwrap();
    let pts = [
        MapPoint {
            x: 0.0,
            y: 0.0,
            z: 10.0,
        },
        MapPoint {
            x: 10.0,
            y: 0.0,
            z: 12.0,
        },
        MapPoint {
            x: 20.0,
            y: 0.0,
            z: 14.0,
        },
    ];
    let ground = |_x: f64, _y: f64| 1.0;
    let mut v = VehicleConfig {
        change_speed: true,
        ..Default::default()
    };
    let m = build_mission(&pts, &v, anchor, &ground);
    let names: Vec<String> = m.items.iter().map(Item::name).collect();
    assert_eq!(
        names,
        ["TAKEOFF", "DO_CHANGE_SPEED", "WAYPOINT", "WAYPOINT", "LAND"]
    );
    assert!(matches!(m.items[4], Item::Land { at } if at.map.z == 1.0 && at.map.x == 20.0));
    v.change_speed = false;
    v.ending = Ending::Loiter;
    let m = build_mission(&pts, &v, anchor, &ground);
    let names: Vec<String> = m.items.iter().map(Item::name).collect();
    assert_eq!(names, ["TAKEOFF", "WAYPOINT", "LOITER_TIME"]);
    v.ending = Ending::Rtl;
    let m = build_mission(&pts, &v, anchor, &ground);
    assert_eq!(m.items.last(), Some(&Item::ReturnToLaunch));
}
