//! Obstacles given as data (masts, buildings, no-fly zones): vertical
//! prisms over a polygon or a circle in the local map frame (x east, y
//! north, z up, metres), with a flat top or no top at all, and the exact
//! test of a straight leg against them.
//!
//! A leg is a segment between two map points; its height is linear in the
//! parameter along it, so the least clearance over the part of the leg
//! above a footprint is taken at an end of that part: where the leg's
//! ground track enters or leaves the footprint (crosses an edge, passes
//! through a corner, runs along an edge) or one of its own end points if
//! that lies inside. [`leg_clearance`] evaluates exactly those points, so
//! no sampling step can miss a corner. Footprints are closed sets: a leg
//! that only touches an edge or a corner is over the obstacle there.

use super::Cylinder;
use crate::util::plane;
use serde::{Deserialize, Serialize};

/// Where an obstacle stands: its ground footprint in the map frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum Footprint {
    /// A simple polygon, vertices in order (either sense), not repeating
    /// the first at the end, metres.
    Polygon(Vec<[f64; 2]>),
    /// A disc.
    Circle {
        /// Centre [x, y], metres.
        centre: [f64; 2],
        /// Radius, metres.
        radius: f64,
    },
}

/// How high an obstacle reaches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Top {
    /// A flat top at this map altitude, metres (the leg must keep h_safe
    /// above it inside the footprint).
    #[serde(rename = "at")]
    At(f64),
    /// No top: a no-fly zone the leg must not enter at any altitude.
    #[serde(rename = "nofly")]
    NoFly,
}

/// One obstacle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    /// Name for messages (the GeoJSON feature's `name`, or its index).
    pub name: String,
    /// Ground footprint.
    pub(crate) footprint: Footprint,
    /// Top.
    pub top: Top,
}

/// How a leg fares against one obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegVerdict {
    /// The leg's ground track never reaches the footprint.
    Clear,
    /// Over the footprint, the leg's least height above the top is this
    /// (metres; negative when it passes through the obstacle), at this
    /// parameter along the leg (0 at its start, 1 at its end).
    Over {
        /// Least height above the top, metres.
        clearance: f64,
        /// Where on the leg, 0..=1.
        t: f64,
    },
    /// The leg enters a no-fly zone, first at this parameter along it.
    EntersNoFly {
        /// Where on the leg, 0..=1.
        t: f64,
    },
}

impl Footprint {
    /// Whether (x, y) is inside or on the boundary.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            Footprint::Circle { centre, radius } => {
                (p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2) <= radius * radius
            }
            Footprint::Polygon(v) => {
                plane::edges(v).any(|(a, b)| plane::on_segment(p, a, b))
                    || plane::point_in_polygon(p, v)
            }
        }
    }

    /// The parameters t in [0, 1] along the ground track a + t (b - a) that
    /// can bound the part of it inside the footprint: boundary crossings
    /// and touches, overlaps with an edge, and the ends when inside.
    /// Empty when the track never reaches the footprint.
    fn boundary_params(&self, a: [f64; 2], b: [f64; 2]) -> Vec<f64> {
        let mut ts = Vec::new();
        for (t, p) in [(0.0, a), (1.0, b)] {
            if self.contains(p) {
                ts.push(t);
            }
        }
        let d = [b[0] - a[0], b[1] - a[1]];
        let dd = d[0] * d[0] + d[1] * d[1];
        match self {
            Footprint::Circle { centre, radius } => {
                if dd > 0.0 {
                    // |a + t d - c|^2 = r^2.
                    let f = [a[0] - centre[0], a[1] - centre[1]];
                    let bq = 2.0 * (f[0] * d[0] + f[1] * d[1]);
                    let cq = f[0] * f[0] + f[1] * f[1] - radius * radius;
                    let disc = bq * bq - 4.0 * dd * cq;
                    if disc >= 0.0 {
                        let s = disc.sqrt();
                        for t in [(-bq - s) / (2.0 * dd), (-bq + s) / (2.0 * dd)] {
                            if (0.0..=1.0).contains(&t) {
                                ts.push(t);
                            }
                        }
                    }
                }
            }
            Footprint::Polygon(v) => {
                for (p, q) in plane::edges(v) {
                    ts.extend(plane::segment_params(a, d, p, q));
                }
            }
        }
        ts.sort_by(f64::total_cmp);
        ts.dedup();
        ts
    }
}

/// The exact verdict on the straight leg a -> b (map points [x, y, z],
/// metres) against `o`.
pub fn leg_clearance(o: &Obstacle, a: [f64; 3], b: [f64; 3]) -> LegVerdict {
    let ts = o.footprint.boundary_params([a[0], a[1]], [b[0], b[1]]);
    verdict(o.top, &ts, a, b)
}

/// The verdict on the leg a -> b over a footprint whose boundary
/// parameters (sorted, without repeats) are `ts`.
pub(super) fn verdict(top: Top, ts: &[f64], a: [f64; 3], b: [f64; 3]) -> LegVerdict {
    let Some(&first) = ts.first() else {
        return LegVerdict::Clear;
    };
    match top {
        Top::NoFly => LegVerdict::EntersNoFly { t: first },
        Top::At(top) => {
            let z = |t: f64| a[2] + t * (b[2] - a[2]);
            let (t, clearance) = ts
                .iter()
                .map(|&t| (t, z(t) - top))
                .min_by(|x, y| x.1.total_cmp(&y.1))
                .unwrap_or((first, z(first) - top));
            LegVerdict::Over { clearance, t }
        }
    }
}

/// How far below the required height (top + h_safe) the point p is, if
/// it is over an obstacle's footprint, metres (0 when clear). A no-fly
/// footprint counts as reaching `ceiling` (the top of the search space).
/// This is the per-sample amount the planner's fitness penalises.
pub fn shortfall(obstacles: &[Obstacle], p: [f64; 3], h_safe: f64, ceiling: f64) -> f64 {
    obstacles
        .iter()
        .filter(|o| o.footprint.contains([p[0], p[1]]))
        .map(|o| match o.top {
            Top::At(top) => (top + h_safe - p[2]).max(0.0),
            Top::NoFly => (ceiling + h_safe - p[2]).max(h_safe),
        })
        .fold(0.0, f64::max)
}

/// The part of the chord a-b (parameter t in [0, 1]) whose horizontal
/// projection lies strictly inside the disc of `c`, or None.
#[inline]
pub(crate) fn chord_inside(a: [f64; 3], b: [f64; 3], c: &Cylinder) -> Option<(f64, f64)> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (fx, fy) = (a[0] - c.x, a[1] - c.y);
    let qa = dx * dx + dy * dy;
    let qb = 2.0 * (fx * dx + fy * dy);
    let qc = fx * fx + fy * fy - c.radius * c.radius;
    if qa <= 1e-18 {
        // A vertical chord: inside for all t or none.
        return (qc < 0.0).then_some((0.0, 1.0));
    }
    let disc = qb * qb - 4.0 * qa * qc;
    if disc <= 0.0 {
        return None;
    }
    let r = disc.sqrt();
    let t0 = ((-qb - r) / (2.0 * qa)).max(0.0);
    let t1 = ((-qb + r) / (2.0 * qa)).min(1.0);
    (t1 > t0).then_some((t0, t1))
}

/// Least height of the chord a-b above the top of `c` where it is inside
/// the cylinder's disc, metres (negative: through the cylinder), or None
/// when the chord never passes over or through its disc.
#[inline]
pub(crate) fn chord_over_top(a: [f64; 3], b: [f64; 3], c: &Cylinder) -> Option<(f64, [f64; 3])> {
    let (t0, t1) = chord_inside(a, b, c)?;
    let at = |t: f64| std::array::from_fn(|k| a[k] + t * (b[k] - a[k]));
    let (p0, p1): ([f64; 3], [f64; 3]) = (at(t0), at(t1));
    let low = if p0[2] <= p1[2] { p0 } else { p1 };
    Some((low[2] - c.height, low))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(top: Top) -> Obstacle {
        Obstacle {
            name: "square".into(),
            footprint: Footprint::Polygon(vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]]),
            top,
        }
    }

    fn mast() -> Obstacle {
        Obstacle {
            name: "mast".into(),
            footprint: Footprint::Circle {
                centre: [50.0, 50.0],
                radius: 5.0,
            },
            top: Top::At(80.0),
        }
    }

    fn over(v: LegVerdict) -> (f64, f64) {
        match v {
            LegVerdict::Over { clearance, t } => (clearance, t),
            other => panic!("not over: {other:?}"),
        }
    }

    #[test]
    fn a_leg_across_a_polygon_is_judged_at_its_lowest_point_over_it() {
        let o = square(Top::At(30.0));
        // Descending west to east across the square: lowest over it where
        // it leaves, at x = 10 (t = 15 / 30 = 0.5).
        let (c, t) = over(leg_clearance(&o, [-5.0, 5.0, 60.0], [25.0, 5.0, 0.0]));
        assert!(
            (t - 0.5).abs() < 1e-12 && (c - 0.0).abs() < 1e-9,
            "{c} at {t}"
        );
        // The same leg 50 m higher clears it by 50 m.
        let (c, _) = over(leg_clearance(&o, [-5.0, 5.0, 110.0], [25.0, 5.0, 50.0]));
        assert!((c - 50.0).abs() < 1e-9);
    }

    #[test]
    fn a_leg_missing_the_footprint_is_clear() {
        let o = square(Top::At(30.0));
        assert_eq!(
            leg_clearance(&o, [-5.0, 11.0, 0.0], [25.0, 11.0, 0.0]),
            LegVerdict::Clear
        );
        // Diagonal passing just outside the corner (10, 10).
        assert_eq!(
            leg_clearance(&o, [9.0, 11.5, 0.0], [11.5, 9.0, 0.0]),
            LegVerdict::Clear
        );
        assert_eq!(
            leg_clearance(&mast(), [0.0, 0.0, 0.0], [100.0, 40.0, 0.0]),
            LegVerdict::Clear
        );
    }

    #[test]
    fn a_leg_crossing_a_corner_is_caught_where_sampling_would_miss_it() {
        let o = square(Top::At(30.0));
        // Cuts the corner (10, 10): inside for 0.14 m of a 28 m leg, between
        // two samples 1 m apart.
        let (c, t) = over(leg_clearance(&o, [0.0, 19.9, 20.0], [19.9, 0.0, 20.0]));
        assert!((c + 10.0).abs() < 1e-9, "{c}");
        assert!((t - 0.5).abs() < 0.01, "{t}");
        // Through the corner exactly: a touch is over the obstacle.
        let (c, t) = over(leg_clearance(&o, [0.0, 20.0, 35.0], [20.0, 0.0, 35.0]));
        assert!((c - 5.0).abs() < 1e-9 && (t - 0.5).abs() < 1e-12);
        // Along an edge: the overlap's ends count.
        let (c, t) = over(leg_clearance(&o, [-10.0, 0.0, 50.0], [20.0, 0.0, 20.0]));
        assert!(
            (t - 2.0 / 3.0).abs() < 1e-12 && (c + 0.0).abs() < 1e-9,
            "{c} at {t}"
        );
    }

    #[test]
    fn legs_starting_inside_and_vertical_legs() {
        let o = square(Top::At(30.0));
        let (c, t) = over(leg_clearance(&o, [5.0, 5.0, 20.0], [50.0, 5.0, 100.0]));
        assert_eq!((c, t), (-10.0, 0.0));
        let (c, _) = over(leg_clearance(&o, [5.0, 5.0, 40.0], [5.0, 5.0, 90.0]));
        assert_eq!(c, 10.0);
        assert_eq!(
            leg_clearance(&o, [15.0, 5.0, 0.0], [15.0, 5.0, 90.0]),
            LegVerdict::Clear
        );
    }

    #[test]
    fn a_leg_through_a_mast_and_a_no_fly_zone() {
        // Chord of the mast's disc at y = 53: x in 46..54.
        let (c, t) = over(leg_clearance(
            &mast(),
            [0.0, 53.0, 60.0],
            [100.0, 53.0, 100.0],
        ));
        assert!((t - 0.46).abs() < 1e-12 && (c - (60.0 + 0.46 * 40.0 - 80.0)).abs() < 1e-9);
        let nofly = square(Top::NoFly);
        match leg_clearance(&nofly, [-10.0, 5.0, 500.0], [20.0, 5.0, 500.0]) {
            LegVerdict::EntersNoFly { t } => assert!((t - 1.0 / 3.0).abs() < 1e-12),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            leg_clearance(&nofly, [-10.0, 15.0, 0.0], [20.0, 15.0, 0.0]),
            LegVerdict::Clear
        );
    }

    #[test]
    fn concave_polygons_use_the_even_odd_rule() {
        // A U open to the north: the notch x in 4..6, y in 4..10 is outside.
        let u = Obstacle {
            name: "u".into(),
            footprint: Footprint::Polygon(vec![
                [0.0, 0.0],
                [10.0, 0.0],
                [10.0, 10.0],
                [6.0, 10.0],
                [6.0, 4.0],
                [4.0, 4.0],
                [4.0, 10.0],
                [0.0, 10.0],
            ]),
            top: Top::At(10.0),
        };
        assert!(!u.footprint.contains([5.0, 8.0]));
        assert!(u.footprint.contains([2.0, 8.0]));
        assert!(u.footprint.contains([5.0, 4.0]));
        // Down the notch: clear; across the arms: over.
        assert_eq!(
            leg_clearance(&u, [5.0, 20.0, 0.0], [5.0, 5.0, 0.0]),
            LegVerdict::Clear
        );
        let (c, _) = over(leg_clearance(&u, [-1.0, 8.0, 15.0], [11.0, 8.0, 15.0]));
        assert_eq!(c, 5.0);
    }

    #[test]
    fn shortfall_is_the_depth_below_top_plus_margin() {
        let obs = [square(Top::At(30.0)), mast()];
        assert_eq!(shortfall(&obs, [5.0, 5.0, 35.0], 10.0, 200.0), 5.0);
        assert_eq!(shortfall(&obs, [5.0, 5.0, 45.0], 10.0, 200.0), 0.0);
        assert_eq!(shortfall(&obs, [20.0, 20.0, 0.0], 10.0, 200.0), 0.0);
        assert_eq!(shortfall(&obs, [50.0, 52.0, 85.0], 10.0, 200.0), 5.0);
        let nofly = [square(Top::NoFly)];
        assert_eq!(shortfall(&nofly, [5.0, 5.0, 500.0], 10.0, 200.0), 10.0);
    }

    #[test]
    fn chord_inside_matches_the_circle() {
        let c = Cylinder {
            x: 0.0,
            y: 0.0,
            radius: 1.0,
            height: 5.0,
        };
        let (t0, t1) = chord_inside([-2.0, 0.0, 0.0], [2.0, 0.0, 0.0], &c).unwrap();
        assert!((t0 - 0.25).abs() < 1e-12 && (t1 - 0.75).abs() < 1e-12);
        assert!(chord_inside([-2.0, 1.0, 0.0], [2.0, 1.0, 0.0], &c).is_none());
        assert!(chord_inside([2.0, 0.0, 0.0], [3.0, 0.0, 0.0], &c).is_none());
    }
}
