//! The obstacles of a mission with their polygons indexed, so that judging
//! a leg or a point against a footprint of many vertices looks only at the
//! edges near it.
//!
//! Why: real obstacle and zone data has footprints of tens of thousands of
//! vertices, and the verdicts judge tens of thousands of points and legs;
//! testing each against every edge takes minutes. Each polygon gets its
//! bounding box and a grid of its edges ([`EdgeGrid`]) listing every edge
//! within [`REACH_M`] of each cell.
//!
//! Every answer is the one [`Footprint::contains`] and [`leg_clearance`]
//! give, to the bit (tested below): their tolerances (a point within a
//! nanometre of an edge is on it; a leg meets an edge within 10^-12 of
//! either's parameter, or collinear within 10^-9 m) all reach less than
//! [`REACH_M`] from the edge, so the edges the grid leaves out meet
//! nothing, and the crossing count runs over the edges of the point's row
//! of cells, which hold every edge that can cross its ray.

use super::obstacles::{self, leg_clearance, Footprint, LegVerdict, Obstacle, Top};
use crate::util::plane;
use crate::util::plane::edge_grid::EdgeGrid;

/// How near an edge must come to a cell to be listed by it, metres: far
/// beyond every tolerance of the exact tests.
const REACH_M: f64 = 1e-3;
/// Legs shorter than this, metres, are judged against every edge: the
/// collinear tolerance of [`leg_clearance`] grows as a leg shrinks.
const SHORT_LEG_M: f64 = 1e-2;
/// Polygons of fewer vertices are judged against every edge (the grid
/// would cost more than it saves).
const MIN_INDEXED: usize = 64;

/// An obstacle's box [x0, y0, x1, y1] widened by [`REACH_M`], and the
/// grid of a large polygon.
struct Indexed {
    bounds: [f64; 4],
    grid: Option<EdgeGrid>,
}

/// The obstacles and their indices, in the order given.
pub(crate) struct ObstacleIndex<'a> {
    obstacles: &'a [Obstacle],
    index: Vec<Indexed>,
}

impl<'a> ObstacleIndex<'a> {
    /// Index `obstacles` (time and memory linear in their vertices, up to
    /// a sort).
    pub fn new(obstacles: &'a [Obstacle]) -> ObstacleIndex<'a> {
        let index = obstacles
            .iter()
            .map(|o| match &o.footprint {
                Footprint::Circle { centre, radius } => Indexed {
                    bounds: [
                        centre[0] - radius - REACH_M,
                        centre[1] - radius - REACH_M,
                        centre[0] + radius + REACH_M,
                        centre[1] + radius + REACH_M,
                    ],
                    grid: None,
                },
                Footprint::Polygon(v) => {
                    let b = v.iter().fold(
                        [
                            f64::INFINITY,
                            f64::INFINITY,
                            f64::NEG_INFINITY,
                            f64::NEG_INFINITY,
                        ],
                        |b, p| {
                            [
                                b[0].min(p[0]),
                                b[1].min(p[1]),
                                b[2].max(p[0]),
                                b[3].max(p[1]),
                            ]
                        },
                    );
                    Indexed {
                        bounds: [
                            b[0] - REACH_M,
                            b[1] - REACH_M,
                            b[2] + REACH_M,
                            b[3] + REACH_M,
                        ],
                        grid: (v.len() >= MIN_INDEXED).then(|| EdgeGrid::new(v, REACH_M)),
                    }
                }
            })
            .collect();
        ObstacleIndex { obstacles, index }
    }

    /// The obstacles.
    pub fn obstacles(&self) -> &'a [Obstacle] {
        self.obstacles
    }

    /// [`Footprint::contains`] of obstacle `k`.
    pub fn contains(&self, k: usize, p: [f64; 2]) -> bool {
        let (o, ix) = (&self.obstacles[k], &self.index[k]);
        let [x0, y0, x1, y1] = ix.bounds;
        // Outside the widened box nothing is within a nanometre and no
        // crossing count is odd. (NaN goes on to the exact test.)
        if p[0] < x0 || p[0] > x1 || p[1] < y0 || p[1] > y1 {
            return false;
        }
        match (&o.footprint, &ix.grid) {
            (Footprint::Polygon(v), Some(g)) if p[0].is_finite() && p[1].is_finite() => {
                let n = v.len();
                let on_edge = g.edges_near_point(p).iter().any(|&e| {
                    let e = e as usize;
                    plane::on_segment(p, v[e], v[(e + 1) % n])
                });
                on_edge || g.point_in_polygon(v, p)
            }
            (footprint, _) => footprint.contains(p),
        }
    }

    /// [`leg_clearance`] of the leg a -> b against obstacle `k`.
    pub fn leg_clearance(&self, k: usize, a: [f64; 3], b: [f64; 3]) -> LegVerdict {
        let (o, ix) = (&self.obstacles[k], &self.index[k]);
        let [x0, y0, x1, y1] = ix.bounds;
        let miss = a[0].max(b[0]) < x0
            || a[0].min(b[0]) > x1
            || a[1].max(b[1]) < y0
            || a[1].min(b[1]) > y1;
        if miss {
            return LegVerdict::Clear;
        }
        let (Footprint::Polygon(v), Some(g)) = (&o.footprint, &ix.grid) else {
            return leg_clearance(o, a, b);
        };
        let finite = a.iter().chain(&b).all(|c| c.is_finite());
        if !finite || (b[0] - a[0]).hypot(b[1] - a[1]) < SHORT_LEG_M {
            return leg_clearance(o, a, b);
        }
        let (a2, b2) = ([a[0], a[1]], [b[0], b[1]]);
        let mut ts = Vec::new();
        for (t, p) in [(0.0, a2), (1.0, b2)] {
            if self.contains(k, p) {
                ts.push(t);
            }
        }
        let d = [b2[0] - a2[0], b2[1] - a2[1]];
        let n = v.len();
        g.for_each_edge_near_segment(a2, b2, |e| {
            let e = e as usize;
            ts.extend(plane::segment_params(a2, d, v[e], v[(e + 1) % n]));
        });
        ts.sort_by(f64::total_cmp);
        ts.dedup();
        obstacles::verdict(o.top, &ts, a, b)
    }

    /// [`obstacles::shortfall`] over every obstacle.
    pub fn shortfall(&self, p: [f64; 3], h_safe: f64, ceiling: f64) -> f64 {
        (0..self.obstacles.len())
            .filter(|&k| self.contains(k, [p[0], p[1]]))
            .map(|k| match self.obstacles[k].top {
                Top::At(top) => (top + h_safe - p[2]).max(0.0),
                Top::NoFly => (ceiling + h_safe - p[2]).max(h_safe),
            })
            .fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A wavy ring of `n` vertices around (50, 50), radius 20 +- 3 m.
    fn ring(n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let a = k as f64 / n as f64 * std::f64::consts::TAU;
                let r = 20.0 + 3.0 * (25.0 * a).sin();
                [50.0 + r * a.cos(), 50.0 + r * a.sin()]
            })
            .collect()
    }

    #[test]
    fn the_index_judges_as_every_edge_does_to_the_bit() {
        let mut s = 4242u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let v = ring(5000);
        let obstacles = vec![
            Obstacle {
                name: "ring".into(),
                footprint: Footprint::Polygon(v.clone()),
                top: Top::At(30.0),
            },
            Obstacle {
                name: "zone".into(),
                footprint: Footprint::Polygon(v.clone()),
                top: Top::NoFly,
            },
            Obstacle {
                name: "mast".into(),
                footprint: Footprint::Circle {
                    centre: [70.0, 70.0],
                    radius: 5.0,
                },
                top: Top::At(20.0),
            },
        ];
        let ix = ObstacleIndex::new(&obstacles);
        let mut met = 0;
        for i in 0..6000 {
            // Points and legs about the ring, and some on its vertices and
            // edges exactly.
            let mut a = [next() * 100.0, next() * 100.0, next() * 60.0];
            if i % 10 == 0 {
                let e = (next() * 5000.0) as usize % 5000;
                let t = if i % 20 == 0 { 0.0 } else { next() };
                let (p, q) = (v[e], v[(e + 1) % 5000]);
                a[0] = p[0] + t * (q[0] - p[0]);
                a[1] = p[1] + t * (q[1] - p[1]);
            }
            let step = [0.005, 1.0, 30.0][i % 3];
            let b = [
                a[0] + (next() - 0.5) * step,
                a[1] + (next() - 0.5) * step,
                next() * 60.0,
            ];
            for (k, o) in obstacles.iter().enumerate() {
                assert_eq!(
                    ix.contains(k, [a[0], a[1]]),
                    o.footprint.contains([a[0], a[1]])
                );
                let want = leg_clearance(o, a, b);
                assert_eq!(
                    format!("{:?}", ix.leg_clearance(k, a, b)),
                    format!("{want:?}")
                );
                met += usize::from(want != LegVerdict::Clear);
            }
            assert_eq!(
                ix.shortfall(a, 10.0, 60.0).to_bits(),
                obstacles::shortfall(&obstacles, a, 10.0, 60.0).to_bits()
            );
        }
        assert!(met > 1000, "{met}");
    }
}
