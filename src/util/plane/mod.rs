//! Plane geometry of fence zones and obstacle footprints: exact tests of
//! a straight segment against polygon edges and circles, in map metres
//! (x east, y north).
//!
//! A fence and an obstacle are vertical columns, so only the horizontal
//! position matters.
//! Every function here is exact up to floating-point rounding: a segment
//! is judged over its whole length, not at sample points. Orientation
//! tests follow the usual cross-product form (O'Rourke, "Computational
//! Geometry in C", 2nd ed., section 1.5); point-in-polygon is the crossing
//! number test (same book, section 7.4).

pub(crate) mod edge_grid;

/// A point of the plane, metres: `[x east, y north]`.
pub type P2 = [f64; 2];

fn sub(a: P2, b: P2) -> P2 {
    [a[0] - b[0], a[1] - b[1]]
}

fn cross(a: P2, b: P2) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn dot(a: P2, b: P2) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Distance between two points, metres.
pub fn dist(a: P2, b: P2) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Sign of the turn a -> b -> c: > 0 left, < 0 right, 0 collinear.
fn orient(a: P2, b: P2, c: P2) -> f64 {
    cross(sub(b, a), sub(c, a))
}

/// Distance from `p` to the segment `a`-`b`, metres.
pub fn dist_point_segment(p: P2, a: P2, b: P2) -> f64 {
    let ab = sub(b, a);
    let len2 = dot(ab, ab);
    if len2 == 0.0 {
        return dist(p, a);
    }
    let t = (dot(sub(p, a), ab) / len2).clamp(0.0, 1.0);
    dist(p, [a[0] + ab[0] * t, a[1] + ab[1] * t])
}

/// Parameters t in [0, 1] where a + t d meets the segment p-q: one for a
/// crossing or touch, the overlap's ends when the two are collinear.
pub fn segment_params(a: [f64; 2], d: [f64; 2], p: [f64; 2], q: [f64; 2]) -> Vec<f64> {
    let e = [q[0] - p[0], q[1] - p[1]];
    let cross = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let denom = cross(d, e);
    let dd = d[0] * d[0] + d[1] * d[1];
    let scale = (dd * (e[0] * e[0] + e[1] * e[1])).sqrt();
    if denom.abs() > 1e-12 * scale {
        let t = cross(ap, e) / denom;
        let s = cross(ap, d) / denom;
        const SLACK: f64 = 1e-12;
        if (-SLACK..=1.0 + SLACK).contains(&t) && (-SLACK..=1.0 + SLACK).contains(&s) {
            return vec![t.clamp(0.0, 1.0)];
        }
        return Vec::new();
    }
    // Parallel: only a collinear overlap meets.
    if dd == 0.0 || cross(ap, d).abs() > 1e-9 * dd.sqrt().max(1.0) {
        return Vec::new();
    }
    [p, q]
        .iter()
        .map(|v| ((v[0] - a[0]) * d[0] + (v[1] - a[1]) * d[1]) / dd)
        .filter(|t| (0.0..=1.0).contains(t))
        .collect()
}

/// Whether p lies on the segment a-b (within a nanometre).
pub fn on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    let (ab, ap) = ([b[0] - a[0], b[1] - a[1]], [p[0] - a[0], p[1] - a[1]]);
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    if len2 == 0.0 {
        return ap[0].hypot(ap[1]) < 1e-9;
    }
    let cross = ab[0] * ap[1] - ab[1] * ap[0];
    let t = (ap[0] * ab[0] + ap[1] * ab[1]) / len2;
    cross.abs() / len2.sqrt() < 1e-9 && (0.0..=1.0).contains(&t)
}

/// Whether `c` lies within the bounding box of `a`-`b` (for collinear points).
fn on_box(a: P2, b: P2, c: P2) -> bool {
    c[0] >= a[0].min(b[0])
        && c[0] <= a[0].max(b[0])
        && c[1] >= a[1].min(b[1])
        && c[1] <= a[1].max(b[1])
}

/// Whether the closed segments `a`-`b` and `c`-`d` share a point
/// (crossing, touching or overlapping).
pub fn segments_intersect(a: P2, b: P2, c: P2, d: P2) -> bool {
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    if ((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0))
        && ((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0))
    {
        return true;
    }
    (o1 == 0.0 && on_box(a, b, c))
        || (o2 == 0.0 && on_box(a, b, d))
        || (o3 == 0.0 && on_box(c, d, a))
        || (o4 == 0.0 && on_box(c, d, b))
}

/// Least distance between the segments `a`-`b` and `c`-`d`, metres (0
/// when they intersect).
pub fn dist_segment_segment(a: P2, b: P2, c: P2, d: P2) -> f64 {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    dist_point_segment(a, c, d)
        .min(dist_point_segment(b, c, d))
        .min(dist_point_segment(c, a, b))
        .min(dist_point_segment(d, a, b))
}

/// The edges of a closed polygon (the last vertex joins the first).
pub fn edges(poly: &[P2]) -> impl Iterator<Item = (P2, P2)> + '_ {
    (0..poly.len()).map(move |i| (poly[i], poly[(i + 1) % poly.len()]))
}

/// Whether `p` is strictly inside the polygon (crossing-number rule; a
/// point on an edge may go either way, which the callers' margins cover).
pub fn point_in_polygon(p: P2, poly: &[P2]) -> bool {
    let mut inside = false;
    for (a, b) in edges(poly) {
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
            if p[0] < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `p` to the polygon's boundary, metres.
pub fn dist_to_boundary(p: P2, poly: &[P2]) -> f64 {
    edges(poly)
        .map(|(a, b)| dist_point_segment(p, a, b))
        .fold(f64::INFINITY, f64::min)
}

/// Whether the segment `a`-`b` touches or crosses any edge of the polygon.
pub fn segment_crosses_boundary(a: P2, b: P2, poly: &[P2]) -> bool {
    edges(poly).any(|(c, d)| segments_intersect(a, b, c, d))
}

/// Least distance between the segment `a`-`b` and the polygon's boundary, metres.
pub fn segment_dist_to_boundary(a: P2, b: P2, poly: &[P2]) -> f64 {
    edges(poly)
        .map(|(c, d)| dist_segment_segment(a, b, c, d))
        .fold(f64::INFINITY, f64::min)
}

/// Twice the signed area of a polygon, square metres (> 0 counter-clockwise).
pub fn twice_area(poly: &[P2]) -> f64 {
    // Taken about the first vertex: far from the origin (degrees of a
    // WGS84 position) the products would otherwise cancel.
    let o = poly.first().copied().unwrap_or([0.0, 0.0]);
    edges(poly).map(|(a, b)| cross(sub(a, o), sub(b, o))).sum()
}

/// How a polygon fails to be simple.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NotSimple {
    /// Fewer than three vertices.
    TooFewVertices(usize),
    /// Two vertices (0-based) at the same place.
    RepeatedVertex(usize, usize),
    /// Two edges (0-based: edge i runs from vertex i to vertex i + 1)
    /// that are not neighbours share a point, or neighbours overlap.
    EdgesCross(usize, usize),
    /// All vertices on one line.
    ZeroArea,
}

impl std::fmt::Display for NotSimple {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotSimple::TooFewVertices(n) => write!(f, "{n} vertices; a polygon needs at least 3"),
            NotSimple::RepeatedVertex(i, j) => {
                write!(f, "vertices {} and {} are the same point", i + 1, j + 1)
            }
            NotSimple::EdgesCross(i, j) => write!(
                f,
                "self-intersecting: edge {} (vertex {} to {}) meets edge {} (vertex {} to {})",
                i + 1,
                i + 1,
                i + 2,
                j + 1,
                j + 1,
                j + 2
            ),
            NotSimple::ZeroArea => write!(f, "all vertices lie on one line (no area)"),
        }
    }
}

/// Up to this many vertices, [`near_edge_pairs`] and
/// [`first_repeated_vertex`] look at every pair.
const ALL_PAIRS_UP_TO: usize = 64;

/// The pairs (i, j), i < j, of edges (edge i runs from vertex i to vertex
/// i + 1) that may share a point, in increasing order: every pair that
/// does is among them. Found through a uniform grid over the polygon, so
/// that a polygon of n short edges takes time about linear in n rather
/// than n squared.
pub(crate) fn near_edge_pairs(poly: &[P2]) -> Vec<(usize, usize)> {
    let n = poly.len();
    let finite = poly.iter().flatten().all(|v| v.is_finite());
    if n <= ALL_PAIRS_UP_TO || !finite {
        return (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .collect();
    }
    let (lo, hi) = poly.iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        },
    );
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
    let pad = 1e-9 * extent;
    let cells = (2 * n) as f64;
    let cell = ((hi[0] - lo[0] + 2.0 * pad) * (hi[1] - lo[1] + 2.0 * pad) / cells)
        .sqrt()
        .max(extent / cells.sqrt() / 4.0);
    let dims = |len: f64| ((len / cell).ceil() as usize).clamp(1, 1 << 15);
    let (nx, ny) = (
        dims(hi[0] - lo[0] + 2.0 * pad),
        dims(hi[1] - lo[1] + 2.0 * pad),
    );
    let at = |v: f64, o: f64, n: usize| (((v - o) / cell).floor().max(0.0) as usize).min(n - 1);
    let mut in_cell = Vec::new();
    for (k, (a, b)) in edges(poly).enumerate() {
        let i0 = at(a[0].min(b[0]) - pad, lo[0] - pad, nx);
        let i1 = at(a[0].max(b[0]) + pad, lo[0] - pad, nx);
        let j0 = at(a[1].min(b[1]) - pad, lo[1] - pad, ny);
        let j1 = at(a[1].max(b[1]) + pad, lo[1] - pad, ny);
        for j in j0..=j1 {
            for i in i0..=i1 {
                in_cell.push((j * nx + i, k));
            }
        }
    }
    in_cell.sort_unstable();
    let mut pairs = Vec::new();
    for group in in_cell.chunk_by(|x, y| x.0 == y.0) {
        for (u, x) in group.iter().enumerate() {
            for y in &group[u + 1..] {
                pairs.push((x.1.min(y.1), x.1.max(y.1)));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// The first pair (i, j), i < j, of vertices at the same place, in the
/// order of a scan over i then j.
fn first_repeated_vertex(poly: &[P2]) -> Option<(usize, usize)> {
    let n = poly.len();
    let finite = poly.iter().flatten().all(|v| v.is_finite());
    if n <= ALL_PAIRS_UP_TO || !finite {
        return (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .find(|&(i, j)| poly[i] == poly[j]);
    }
    // Equal values have equal bits once -0 is made 0.
    let key = |i: usize| ((poly[i][0] + 0.0).to_bits(), (poly[i][1] + 0.0).to_bits());
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_unstable_by_key(|&i| (key(i), i));
    order
        .windows(2)
        .filter(|w| key(w[0]) == key(w[1]))
        .map(|w| (w[0], w[1]))
        .min()
}

/// Check that a polygon is simple: at least three distinct vertices, no
/// two edges meeting except neighbours at their shared vertex, and some
/// area. Only edges that may meet are tested (see [`near_edge_pairs`]),
/// so a zone of many short edges is checked in about linear time.
pub fn check_simple(poly: &[P2]) -> Result<(), NotSimple> {
    let n = poly.len();
    if n < 3 {
        return Err(NotSimple::TooFewVertices(n));
    }
    if let Some((i, j)) = first_repeated_vertex(poly) {
        return Err(NotSimple::RepeatedVertex(i, j));
    }
    let edge = |i: usize| (poly[i], poly[(i + 1) % n]);
    for (i, j) in near_edge_pairs(poly) {
        let (a, b) = edge(i);
        let (c, d) = edge(j);
        let neighbours = j == i + 1 || (i == 0 && j == n - 1);
        if neighbours {
            // They share one vertex; they must not fold back on each other.
            let (shared, p, q) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
            let folds = orient(p, shared, q) == 0.0 && dot(sub(p, shared), sub(q, shared)) > 0.0;
            if folds {
                return Err(NotSimple::EdgesCross(i, j));
            }
        } else if segments_intersect(a, b, c, d) {
            return Err(NotSimple::EdgesCross(i, j));
        }
    }
    let (lo, hi) = poly.iter().fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        },
    );
    let extent2 = (hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2);
    if twice_area(poly).abs() <= 1e-12 * extent2 {
        return Err(NotSimple::ZeroArea);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: [P2; 4] = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];

    #[test]
    fn segment_distances() {
        assert_eq!(dist_point_segment([5.0, 3.0], [0.0, 0.0], [10.0, 0.0]), 3.0);
        assert_eq!(
            dist_point_segment([13.0, 4.0], [0.0, 0.0], [10.0, 0.0]),
            5.0
        );
        assert!(segments_intersect(
            [0.0, 0.0],
            [2.0, 2.0],
            [0.0, 2.0],
            [2.0, 0.0]
        ));
        assert!(segments_intersect(
            [0.0, 0.0],
            [2.0, 0.0],
            [2.0, 0.0],
            [3.0, 5.0]
        ));
        assert!(!segments_intersect(
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [3.0, 0.0]
        ));
        assert_eq!(
            dist_segment_segment([0.0, 1.0], [10.0, 1.0], [0.0, 4.0], [10.0, 4.0]),
            3.0
        );
    }

    #[test]
    fn polygon_tests() {
        assert!(point_in_polygon([5.0, 5.0], &SQUARE));
        assert!(!point_in_polygon([15.0, 5.0], &SQUARE));
        assert_eq!(dist_to_boundary([5.0, 3.0], &SQUARE), 3.0);
        // A segment through the square with both ends outside.
        assert!(segment_crosses_boundary([-5.0, 5.0], [15.0, 5.0], &SQUARE));
        assert!(!segment_crosses_boundary(
            [-5.0, 15.0],
            [15.0, 15.0],
            &SQUARE
        ));
        assert_eq!(
            segment_dist_to_boundary([-5.0, 15.0], [15.0, 15.0], &SQUARE),
            5.0
        );
        assert_eq!(twice_area(&SQUARE), 200.0);
    }

    #[test]
    fn simple_polygons_pass_and_bow_ties_fail() {
        assert_eq!(check_simple(&SQUARE), Ok(()));
        let bow_tie = [[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]];
        assert_eq!(check_simple(&bow_tie), Err(NotSimple::EdgesCross(0, 2)));
        assert_eq!(
            check_simple(&[[0.0, 0.0], [1.0, 0.0]]),
            Err(NotSimple::TooFewVertices(2))
        );
        assert_eq!(
            check_simple(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]),
            Err(NotSimple::EdgesCross(0, 2))
        );
        let spike = [[0.0, 0.0], [10.0, 0.0], [5.0, 0.0], [5.0, 5.0]];
        assert!(check_simple(&spike).is_err());
        let concave = [
            [0.0, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
            [5.0, 3.0],
            [0.0, 10.0],
        ];
        assert_eq!(check_simple(&concave), Ok(()));
        // A segment between the arms of the concave polygon crosses its notch.
        assert!(segment_crosses_boundary([1.0, 8.0], [9.0, 8.0], &concave));
    }

    /// The brute-force checks, every pair of vertices and of edges.
    fn simple_by_all_pairs(poly: &[P2]) -> Result<(), NotSimple> {
        let n = poly.len();
        for i in 0..n {
            for j in i + 1..n {
                if poly[i] == poly[j] {
                    return Err(NotSimple::RepeatedVertex(i, j));
                }
            }
        }
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (poly[i], poly[(i + 1) % n]);
                let (c, d) = (poly[j], poly[(j + 1) % n]);
                let neighbours = j == i + 1 || (i == 0 && j == n - 1);
                if neighbours {
                    let (shared, p, q) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                    if orient(p, shared, q) == 0.0 && dot(sub(p, shared), sub(q, shared)) > 0.0 {
                        return Err(NotSimple::EdgesCross(i, j));
                    }
                } else if segments_intersect(a, b, c, d) {
                    return Err(NotSimple::EdgesCross(i, j));
                }
            }
        }
        Ok(())
    }

    #[test]
    fn large_polygons_get_the_verdict_of_all_pairs() {
        let ring = |n: usize| -> Vec<P2> {
            (0..n)
                .map(|k| {
                    let a = k as f64 / n as f64 * std::f64::consts::TAU;
                    let r = 50.0 + 3.0 * (5.0 * a).sin();
                    [r * a.cos(), r * a.sin()]
                })
                .collect()
        };
        let good = ring(500);
        assert_eq!(check_simple(&good), Ok(()));
        assert_eq!(simple_by_all_pairs(&good), Ok(()));
        let mut crossed = good.clone();
        crossed.swap(100, 300);
        assert_eq!(check_simple(&crossed), simple_by_all_pairs(&crossed));
        assert!(check_simple(&crossed).is_err());
        let mut repeated = good.clone();
        repeated[400] = repeated[17];
        repeated[450] = repeated[3];
        assert_eq!(
            check_simple(&repeated),
            Err(NotSimple::RepeatedVertex(3, 450))
        );
        let mut folded = good;
        folded[201] = [
            (folded[200][0] + folded[202][0]) / 2.0,
            (folded[200][1] + folded[202][1]) / 2.0,
        ];
        folded.swap(201, 202);
        assert_eq!(check_simple(&folded), simple_by_all_pairs(&folded));
        // A 100 000-vertex zone is checked at once.
        let big = ring(100_000);
        let t = std::time::Instant::now();
        assert_eq!(check_simple(&big), Ok(()));
        assert!(t.elapsed().as_secs_f64() < 5.0, "{:?}", t.elapsed());
    }
}
