//! Plane geometry of fence zones: exact tests of a straight segment
//! against polygon edges and circles, in map metres (x east, y north).
//!
//! A fence is a vertical column, so only the horizontal position matters.
//! Every function here is exact up to floating-point rounding: a segment
//! is judged over its whole length, not at sample points. Orientation
//! tests follow the usual cross-product form (O'Rourke, "Computational
//! Geometry in C", 2nd ed., section 1.5); point-in-polygon is the crossing
//! number test (same book, section 7.4).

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

/// Check that a polygon is simple: at least three distinct vertices, no
/// two edges meeting except neighbours at their shared vertex, and some
/// area. O(n^2) in the vertex count, which fences keep small.
pub fn check_simple(poly: &[P2]) -> Result<(), NotSimple> {
    let n = poly.len();
    if n < 3 {
        return Err(NotSimple::TooFewVertices(n));
    }
    for i in 0..n {
        for j in i + 1..n {
            if poly[i] == poly[j] {
                return Err(NotSimple::RepeatedVertex(i, j));
            }
        }
    }
    let edge = |i: usize| (poly[i], poly[(i + 1) % n]);
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = edge(i);
            let (c, d) = edge(j);
            let neighbours = j == i + 1 || (i == 0 && j == n - 1);
            if neighbours {
                // They share one vertex; they must not fold back on each other.
                let (shared, p, q) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                let folds =
                    orient(p, shared, q) == 0.0 && dot(sub(p, shared), sub(q, shared)) > 0.0;
                if folds {
                    return Err(NotSimple::EdgesCross(i, j));
                }
            } else if segments_intersect(a, b, c, d) {
                return Err(NotSimple::EdgesCross(i, j));
            }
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
}
