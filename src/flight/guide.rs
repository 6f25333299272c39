//! The corridor: a global search over the free plane before the spline is
//! optimised, giving the guide polyline the flight encoding is built along.
//!
//! Why: the optimizer refines a path locally; it cannot find which way
//! round a zone the path must go, and with stations along the start–goal
//! line it could not even encode a path that first moves away from the goal
//! (out of a cup, back through a gap behind the start). The search here
//! settles the topology; [`crate::flight::Encoding::along`] then places the
//! decision variables along the guide it returns.
//!
//! The plane is cut into square cells, at most [`MAX_CELLS`] a side. A
//! cell is closed when its centre
//! - is outside the map, or closer to a fence line (inclusion or no-fly)
//!   than the fence's margin;
//! - has ground so high that h_safe above it is over `z_max` (except
//!   within h_safe of start or goal, where the path keeps the endpoint's
//!   own clearance);
//! - is over an obstacle cylinder whose top plus h_safe is over `z_max`.
//!
//! A cell within a slack of those limits is open but costs
//! [`TIGHT_COST`] times its length, so the guide keeps off the limits
//! where it can and the spline has room to round its corners. A* with
//! eight neighbours and the Euclidean heuristic (Hart, Nilsson and
//! Raphael, 1968) finds the cheapest cell path; it is then shortened by
//! line of sight: each vertex is joined to the farthest later one whose
//! straight segment stays in cells no worse than the cells it replaces.
//! With nothing in the way (the straight line, looked at every quarter
//! cell, meets no limit and no slack) the guide is that line, and no cell
//! is classified.
//!
//! When no cell path exists the search says which limits close the way:
//! those of the closed cells bordering the cells reachable from the start.

use crate::mission::fence::penalty::FencePenalty;
use crate::mission::fence::{Fence, Side};
use crate::terrain::{Cylinder, Surface};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Most cells along either side of the map.
pub(crate) const MAX_CELLS: usize = 250;
/// Cost factor of a cell within the slack of a limit.
pub(crate) const TIGHT_COST: f64 = 3.0;

/// What the search must keep to.
#[derive(Debug, Clone)]
pub struct CorridorSpec<'a> {
    /// Start, map metres (z above the datum).
    pub start: [f64; 3],
    /// Goal, map metres.
    pub goal: [f64; 3],
    /// Map extent [x, y], metres.
    pub size: [f64; 2],
    /// Highest altitude the path may take, metres.
    pub z_max: f64,
    /// Clearance above terrain and obstacle tops, metres.
    pub h_safe: f64,
    /// Extra horizontal and vertical room the guide keeps where it can,
    /// metres.
    pub slack: f64,
    /// The fence, if any.
    pub fence: Option<&'a Fence>,
    /// The obstacle cylinders.
    pub cylinders: &'a [Cylinder],
}

/// What closes a cell.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum Blocker {
    /// The map's edge.
    MapEdge,
    /// A fence zone, by name, and whether it is the inclusion fence.
    Zone {
        /// Zone name.
        name: String,
        /// An inclusion zone (else a no-fly zone).
        inclusion: bool,
    },
    /// The terrain: h_safe above it is over `z_max`.
    Ceiling,
    /// The edge of the ground the planner may read: beyond a DEM
    /// mission's planning strip, or where its DEM has no data, the grid
    /// stands higher than any ground (a wall, see
    /// [`crate::terrain::strip::STRIP_WALL_M`]).
    GroundEdge,
    /// Obstacle cylinder i, too tall to overfly under `z_max`.
    Cylinder(usize),
}

/// No corridor joins start and goal.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("no corridor from start to goal: the way is closed by {}", describe(.closed_by, *.z_max, *.h_safe))]
pub struct NoCorridor {
    /// The limits bordering the region reachable from the start, sorted
    /// (the map edge left out, and the inclusion fence too when anything
    /// else is there).
    pub closed_by: Vec<Blocker>,
    /// `map.z_max`, metres (for the message).
    pub z_max: f64,
    /// `planner.h_safe`, metres (for the message).
    pub h_safe: f64,
}

fn describe(closed_by: &[Blocker], z_max: f64, h_safe: f64) -> String {
    if closed_by.is_empty() {
        return "the map's edge".into();
    }
    let parts: Vec<String> = closed_by
        .iter()
        .map(|b| match b {
            Blocker::MapEdge => "the map's edge".into(),
            Blocker::Zone {
                name,
                inclusion: true,
            } => format!("the inclusion fence `{name}`"),
            Blocker::Zone { name, .. } => format!("no-fly zone `{name}`"),
            Blocker::GroundEdge => "the edge of the DEM or of its planning strip (the strip \
                 along the start-goal line, as wide as the larger of terrain.margin and a \
                 quarter of the route, at most 3 km; the ground beyond it, or where the DEM \
                 has no data, is not planned over)"
                .into(),
            Blocker::Ceiling => format!(
                "the ceiling map.z_max = {z_max} m (terrain higher than z_max - h_safe = {} m)",
                z_max - h_safe
            ),
            Blocker::Cylinder(i) => format!(
                "obstacle {i}, whose top is higher than z_max - h_safe = {} m",
                z_max - h_safe
            ),
        })
        .collect();
    parts.join(", ")
}

/// The guide: a polyline in the plane from start to goal, map metres.
#[derive(Debug, Clone, PartialEq)]
pub struct Guide {
    /// Vertices, the first at the start and the last at the goal.
    pub points: Vec<[f64; 2]>,
}

impl Guide {
    /// The straight line from `a` to `b`.
    pub fn straight(a: [f64; 3], b: [f64; 3]) -> Guide {
        Guide {
            points: vec![[a[0], a[1]], [b[0], b[1]]],
        }
    }

    /// Length, metres.
    pub fn length(&self) -> f64 {
        self.points
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum()
    }

    /// Total change of heading along the guide, radians.
    pub fn turning(&self) -> f64 {
        self.points
            .windows(3)
            .map(|w| {
                let a = (w[1][1] - w[0][1]).atan2(w[1][0] - w[0][0]);
                let b = (w[2][1] - w[1][1]).atan2(w[2][0] - w[1][0]);
                let d = (b - a).rem_euclid(std::f64::consts::TAU);
                d.min(std::f64::consts::TAU - d)
            })
            .sum()
    }

    /// The fewest control points with which a flight curve can follow this
    /// guide: one per [`TURN_PER_CONTROL_POINT_DEG`] of its turning. With
    /// fewer, the spline cuts the corners of a winding corridor (through
    /// the walls of a maze of zones).
    pub fn control_points_to_follow(&self) -> usize {
        (self.turning().to_degrees() / TURN_PER_CONTROL_POINT_DEG).ceil() as usize
    }
}

/// Degrees of the guide's turning that one control point of the flight
/// curve can follow (tuned on the maze of benches/nofly-scenarios.py, whose
/// guide turns through about 680 degrees; docs/guide.md has the figures).
pub(crate) const TURN_PER_CONTROL_POINT_DEG: f64 = 24.0;

/// Cell state: 0 open, 1 tight (open, dearer), 2 closed.
const OPEN: u8 = 0;
const TIGHT: u8 = 1;
const CLOSED: u8 = 2;

struct Cells {
    nx: usize,
    ny: usize,
    step: f64,
    state: Vec<u8>,
    why: Vec<Option<Blocker>>,
}

impl Cells {
    fn centre(&self, i: usize, j: usize) -> [f64; 2] {
        [(i as f64 + 0.5) * self.step, (j as f64 + 0.5) * self.step]
    }

    fn index_of(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        let (fi, fj) = (p[0] / self.step, p[1] / self.step);
        if !(fi.is_finite() && fj.is_finite()) || fi < 0.0 || fj < 0.0 {
            return None;
        }
        let (i, j) = (fi as usize, fj as usize);
        (i < self.nx && j < self.ny).then_some((i, j))
    }

    fn state_at(&self, p: [f64; 2]) -> u8 {
        self.index_of(p)
            .map_or(CLOSED, |(i, j)| self.state[j * self.nx + i])
    }
}

/// The fence with its zones indexed for [`classify`]: clearances below
/// the margin plus the slack are exact, and those are all it asks.
fn zone_index(spec: &CorridorSpec<'_>) -> Option<FencePenalty> {
    spec.fence
        .map(|f| FencePenalty::new(f.clone(), f.margin_m + spec.slack.max(0.0)))
}

/// The state of the plane at `p` and what sets it; `zones` is
/// [`zone_index`] of the spec.
fn classify(
    p: [f64; 2],
    spec: &CorridorSpec<'_>,
    zones: Option<&FencePenalty>,
    ground: &dyn Surface,
    near_end: bool,
) -> (u8, Option<Blocker>) {
    let [sx, sy] = spec.size;
    if p[0] < 0.0 || p[1] < 0.0 || p[0] > sx || p[1] > sy {
        return (CLOSED, Some(Blocker::MapEdge));
    }
    let mut state = OPEN;
    let mut why = None;
    if let Some(f) = zones {
        let margin = f.fence().margin_m;
        if let Some(n) = f.nearest(p, p) {
            let blocker = || Blocker::Zone {
                name: n.zone.name.clone(),
                inclusion: n.side == Side::Inside,
            };
            if n.clearance < margin {
                return (CLOSED, Some(blocker()));
            }
            if n.clearance < margin + spec.slack {
                state = TIGHT;
                why = Some(blocker());
            }
        }
    }
    let room = spec.z_max - spec.h_safe;
    if !near_end {
        let g = ground.height(p[0], p[1]);
        // Higher than any ground: the wall beyond the strip or a void.
        let blocker = if g > crate::terrain::dem::HIGHEST_M {
            Blocker::GroundEdge
        } else {
            Blocker::Ceiling
        };
        if g > room {
            return (CLOSED, Some(blocker));
        }
        if g > room - spec.slack {
            state = TIGHT;
            why = why.or(Some(blocker));
        }
    }
    for (k, c) in spec.cylinders.iter().enumerate() {
        if c.height <= room {
            continue;
        }
        let d = (p[0] - c.x).hypot(p[1] - c.y) - c.radius;
        if d < 0.0 {
            return (CLOSED, Some(Blocker::Cylinder(k)));
        }
        if d < spec.slack {
            state = TIGHT;
            why = why.or(Some(Blocker::Cylinder(k)));
        }
    }
    (state, why)
}

#[derive(PartialEq)]
struct Entry {
    f: f64,
    cell: usize,
}
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        // Smallest f first; ties by cell so the order is total and fixed.
        o.f.total_cmp(&self.f).then_with(|| o.cell.cmp(&self.cell))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// The guide from start to goal over `ground` (what the objective keeps
/// its clearance above), or which limits close the way.
pub fn corridor(spec: &CorridorSpec<'_>, ground: &dyn Surface) -> Result<Guide, NoCorridor> {
    let (s2, g2) = ([spec.start[0], spec.start[1]], [spec.goal[0], spec.goal[1]]);
    let side = spec.size[0].max(spec.size[1]);
    let step = side / MAX_CELLS as f64;
    let nx = ((spec.size[0] / step).ceil() as usize).clamp(1, MAX_CELLS);
    let ny = ((spec.size[1] / step).ceil() as usize).clamp(1, MAX_CELLS);
    let near = |p: [f64; 2]| {
        let r = spec.h_safe + step;
        dist(p, s2) < r || dist(p, g2) < r
    };
    // Straight line first: when it is clear of every limit and its slack
    // (looked at every quarter cell), nothing is searched.
    let n = ((dist(s2, g2) / (0.25 * step)).ceil() as usize).max(1);
    let zones = zone_index(spec);
    let zones = zones.as_ref();
    let clear = (0..=n).all(|k| {
        let t = k as f64 / n as f64;
        let p = [s2[0] + t * (g2[0] - s2[0]), s2[1] + t * (g2[1] - s2[1])];
        classify(p, spec, zones, ground, near(p)).0 == OPEN
    });
    if clear {
        return Ok(Guide::straight(spec.start, spec.goal));
    }
    let mut cells = Cells {
        nx,
        ny,
        step,
        state: vec![OPEN; nx * ny],
        why: vec![None; nx * ny],
    };
    for j in 0..ny {
        for i in 0..nx {
            let c = cells.centre(i, j);
            let (st, why) = classify(c, spec, zones, ground, near(c));
            cells.state[j * nx + i] = st;
            cells.why[j * nx + i] = why;
        }
    }
    let (Some(si), Some(gi)) = (cells.index_of(s2), cells.index_of(g2)) else {
        return Err(NoCorridor {
            closed_by: vec![Blocker::MapEdge],
            z_max: spec.z_max,
            h_safe: spec.h_safe,
        });
    };
    let (start, goal) = (si.1 * nx + si.0, gi.1 * nx + gi.0);
    // Start and goal themselves passed the mission's own checks; the cells
    // that hold them are open whatever their centres say.
    for k in [start, goal] {
        if cells.state[k] == CLOSED {
            cells.state[k] = TIGHT;
        }
    }
    let Some(path) = astar(&cells, start, goal, g2) else {
        return Err(closed_by(&cells, start, spec));
    };
    let mut pts: Vec<[f64; 2]> = path.iter().map(|&k| cells.centre(k % nx, k / nx)).collect();
    let tiers: Vec<u8> = path.iter().map(|&k| cells.state[k]).collect();
    pts[0] = s2;
    let last = pts.len() - 1;
    pts[last] = g2;
    Ok(Guide {
        points: shorten(&cells, &pts, &tiers),
    })
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn astar(cells: &Cells, start: usize, goal: usize, g2: [f64; 2]) -> Option<Vec<usize>> {
    let (nx, ny, step) = (cells.nx, cells.ny, cells.step);
    let n = nx * ny;
    let mut g = vec![f64::INFINITY; n];
    let mut from = vec![usize::MAX; n];
    let mut heap = BinaryHeap::new();
    let h = |k: usize| dist(cells.centre(k % nx, k / nx), g2);
    g[start] = 0.0;
    heap.push(Entry {
        f: h(start),
        cell: start,
    });
    let cost = |k: usize| {
        if cells.state[k] == TIGHT {
            TIGHT_COST
        } else {
            1.0
        }
    };
    while let Some(Entry { f, cell }) = heap.pop() {
        if cell == goal {
            let mut path = vec![goal];
            let mut k = goal;
            while k != start {
                k = from[k];
                path.push(k);
            }
            path.reverse();
            return Some(path);
        }
        if f > g[cell] + h(cell) + 1e-9 {
            continue;
        }
        let (i, j) = ((cell % nx) as isize, (cell / nx) as isize);
        for (di, dj) in [
            (1, 0),
            (-1, 0),
            (0, 1),
            (0, -1),
            (1, 1),
            (1, -1),
            (-1, 1),
            (-1, -1),
        ] {
            let (a, b) = (i + di, j + dj);
            if a < 0 || b < 0 || a >= nx as isize || b >= ny as isize {
                continue;
            }
            let k = b as usize * nx + a as usize;
            if cells.state[k] == CLOSED {
                continue;
            }
            // A diagonal step may not squeeze between two closed cells.
            if di != 0 && dj != 0 {
                let side1 = j as usize * nx + a as usize;
                let side2 = b as usize * nx + i as usize;
                if cells.state[side1] == CLOSED || cells.state[side2] == CLOSED {
                    continue;
                }
            }
            let len = if di != 0 && dj != 0 {
                step * std::f64::consts::SQRT_2
            } else {
                step
            };
            let ng = g[cell] + 0.5 * len * (cost(cell) + cost(k));
            if ng < g[k] {
                g[k] = ng;
                from[k] = cell;
                heap.push(Entry {
                    f: ng + h(k),
                    cell: k,
                });
            }
        }
    }
    None
}

/// Whether the segment a-b stays in cells no worse than `worst`, looked at
/// every quarter cell.
fn segment_ok(cells: &Cells, a: [f64; 2], b: [f64; 2], worst: u8) -> bool {
    let n = ((dist(a, b) / (0.25 * cells.step)).ceil() as usize).max(1);
    (0..=n).all(|k| {
        let t = k as f64 / n as f64;
        let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        cells.state_at(p) <= worst
    })
}

/// Line-of-sight shortening: from each kept vertex, the farthest later
/// vertex whose segment is no worse than the cell path between them.
fn shorten(cells: &Cells, pts: &[[f64; 2]], tiers: &[u8]) -> Vec<[f64; 2]> {
    let mut out = vec![pts[0]];
    let mut i = 0;
    while i + 1 < pts.len() {
        let mut worst = tiers[i];
        let mut best = i + 1;
        for j in i + 1..pts.len() {
            worst = worst.max(tiers[j]);
            if segment_ok(cells, pts[i], pts[j], worst) {
                best = j;
            }
        }
        out.push(pts[best]);
        i = best;
    }
    out
}

/// The limits of the closed cells bordering the region reachable from
/// `start`.
fn closed_by(cells: &Cells, start: usize, spec: &CorridorSpec<'_>) -> NoCorridor {
    let (nx, ny) = (cells.nx, cells.ny);
    let mut seen = vec![false; nx * ny];
    let mut stack = vec![start];
    seen[start] = true;
    let mut found: Vec<Blocker> = Vec::new();
    while let Some(k) = stack.pop() {
        let (i, j) = ((k % nx) as isize, (k / nx) as isize);
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (a, b) = (i + di, j + dj);
            if a < 0 || b < 0 || a >= nx as isize || b >= ny as isize {
                continue;
            }
            let m = b as usize * nx + a as usize;
            if cells.state[m] == CLOSED {
                if let Some(w) = &cells.why[m] {
                    if *w != Blocker::MapEdge && !found.contains(w) {
                        found.push(w.clone());
                    }
                }
                continue;
            }
            if !seen[m] {
                seen[m] = true;
                stack.push(m);
            }
        }
    }
    // The inclusion fence surrounds every region; it is named only when
    // nothing else closes the way.
    let inner = |b: &Blocker| {
        matches!(
            b,
            Blocker::Zone {
                inclusion: true,
                ..
            }
        )
    };
    if found.iter().any(|b| !inner(b)) {
        found.retain(|b| !inner(b));
    }
    found.sort();
    NoCorridor {
        closed_by: found,
        z_max: spec.z_max,
        h_safe: spec.h_safe,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::fence::{Shape, Zone};

    struct Flat(f64);
    impl Surface for Flat {
        fn height(&self, _x: f64, _y: f64) -> f64 {
            self.0
        }
    }

    #[test]
    fn turning_counts_every_change_of_heading_either_way() {
        let straight = Guide::straight([0.0, 0.0, 0.0], [10.0, 0.0, 0.0]);
        assert_eq!(straight.turning(), 0.0);
        assert_eq!(straight.control_points_to_follow(), 0);
        // Up, across, down round a wall end and on: -90, -90, +90 degrees.
        let snake = Guide {
            points: vec![
                [0.0, 0.0],
                [0.0, 10.0],
                [5.0, 10.0],
                [5.0, 0.0],
                [10.0, 0.0],
            ],
        };
        assert!((snake.turning().to_degrees() - 270.0).abs() < 1e-9);
        assert_eq!(snake.control_points_to_follow(), 12);
    }

    fn fence(zones: Vec<(&str, Vec<[f64; 2]>)>) -> Fence {
        Fence {
            inclusion: vec![Zone {
                name: "inclusion".into(),
                shape: Shape::Polygon(vec![[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]]),
            }],
            exclusion: zones
                .into_iter()
                .map(|(n, v)| Zone {
                    name: n.into(),
                    shape: Shape::Polygon(v),
                })
                .collect(),
            margin_m: 2.0,
            alt_max_m: None,
        }
    }

    fn spec<'a>(f: Option<&'a Fence>, s: [f64; 3], g: [f64; 3]) -> CorridorSpec<'a> {
        CorridorSpec {
            start: s,
            goal: g,
            size: [100.0, 100.0],
            z_max: 60.0,
            h_safe: 10.0,
            slack: 3.0,
            fence: f,
            cylinders: &[],
        }
    }

    fn cup() -> Vec<[f64; 2]> {
        vec![
            [15.0, 45.0],
            [85.0, 45.0],
            [85.0, 15.0],
            [78.0, 15.0],
            [78.0, 40.0],
            [22.0, 40.0],
            [22.0, 15.0],
            [15.0, 15.0],
        ]
    }

    #[test]
    fn open_plane_gives_the_straight_line() {
        let g = corridor(
            &spec(None, [10.0, 10.0, 10.0], [90.0, 90.0, 30.0]),
            &Flat(0.0),
        )
        .unwrap();
        assert_eq!(g, Guide::straight([10.0, 10.0, 0.0], [90.0, 90.0, 0.0]));
    }

    #[test]
    fn the_cup_guide_leaves_away_from_the_goal_and_keeps_out() {
        let f = fence(vec![("cup", cup())]);
        let g = corridor(
            &spec(Some(&f), [50.0, 30.0, 10.0], [50.0, 90.0, 10.0]),
            &Flat(0.0),
        )
        .unwrap();
        // It first moves south, away from the goal, below the cup's legs.
        assert!(g.points.iter().any(|p| p[1] < 15.0), "{g:?}");
        for w in g.points.windows(2) {
            let n = f.segment_clearance(w[0], w[1]).unwrap();
            assert!(n.clearance >= 2.0 - 1e-9, "{w:?} {}", n.clearance);
        }
        // About the shortest way round the cup's corners kept margin plus
        // slack (5 m) away: 144 m.
        let len = g.length();
        assert!(len > 126.0 && len < 150.0, "{len}");
    }

    #[test]
    fn a_closed_ring_names_the_zone() {
        // A ring of two zones around the start: a wall and a cap.
        let f = fence(vec![
            (
                "west",
                vec![[20.0, 0.0], [25.0, 0.0], [25.0, 60.0], [20.0, 60.0]],
            ),
            (
                "north",
                vec![[0.0, 55.0], [25.0, 55.0], [25.0, 60.0], [0.0, 60.0]],
            ),
        ]);
        let e = corridor(
            &spec(Some(&f), [10.0, 10.0, 10.0], [90.0, 90.0, 30.0]),
            &Flat(0.0),
        )
        .unwrap_err();
        let names: Vec<String> = e
            .closed_by
            .iter()
            .filter_map(|b| match b {
                Blocker::Zone { name, .. } => Some(name.clone()),
                _ => None,
            })
            .collect();
        assert_eq!(names, ["north", "west"], "{e}");
        assert!(e.to_string().contains("no-fly zone `west`"));
    }

    #[test]
    fn terrain_over_the_ceiling_closes_the_way_and_says_so() {
        struct Ridge;
        impl Surface for Ridge {
            fn height(&self, x: f64, _y: f64) -> f64 {
                if (45.0..55.0).contains(&x) {
                    80.0
                } else {
                    0.0
                }
            }
        }
        let e = corridor(&spec(None, [10.0, 50.0, 10.0], [90.0, 50.0, 10.0]), &Ridge).unwrap_err();
        assert_eq!(e.closed_by, vec![Blocker::Ceiling]);
        assert!(e.to_string().contains("map.z_max = 60 m"), "{e}");
    }

    #[test]
    fn a_wall_beyond_the_ground_is_named_as_its_edge_not_a_ceiling() {
        // A strip grid's wall across the map, as where the DEM ends.
        struct Wall;
        impl Surface for Wall {
            fn height(&self, x: f64, _y: f64) -> f64 {
                if (45.0..55.0).contains(&x) {
                    crate::terrain::strip::STRIP_WALL_M
                } else {
                    0.0
                }
            }
        }
        let e = corridor(&spec(None, [10.0, 50.0, 10.0], [90.0, 50.0, 10.0]), &Wall).unwrap_err();
        assert_eq!(e.closed_by, vec![Blocker::GroundEdge]);
        let msg = e.to_string();
        assert!(
            msg.contains("the edge of the DEM or of its planning strip"),
            "{msg}"
        );
        assert!(!msg.contains("ceiling"), "{msg}");
    }

    #[test]
    fn indexed_zones_classify_every_point_as_all_edges_do() {
        let f = fence(vec![
            ("cup", cup()),
            (
                "wall",
                vec![[30.0, 60.0], [70.0, 60.0], [70.0, 64.0], [30.0, 64.0]],
            ),
        ]);
        let sp = spec(Some(&f), [50.0, 30.0, 10.0], [50.0, 90.0, 10.0]);
        let zones = zone_index(&sp);
        let mut closed = 0;
        for j in 0..300 {
            for i in 0..300 {
                let p = [i as f64 / 3.0 + 0.01, j as f64 / 3.0 + 0.02];
                let got = classify(p, &sp, zones.as_ref(), &Flat(0.0), false);
                // The same from every edge of every zone.
                let n = f.point_clearance(p).unwrap();
                let b = Blocker::Zone {
                    name: n.zone.name.clone(),
                    inclusion: n.side == Side::Inside,
                };
                let want = if n.clearance < f.margin_m {
                    (CLOSED, Some(b))
                } else if n.clearance < f.margin_m + sp.slack {
                    (TIGHT, Some(b))
                } else {
                    (OPEN, None)
                };
                assert_eq!(got, want, "{p:?}");
                closed += usize::from(got.0 == CLOSED);
            }
        }
        assert!(closed > 10_000, "{closed}");
    }
}
