//! The strip of ground a long route is planned over: every point within a
//! half-width of the start–goal segment, squared off at the ends.
//!
//! Why: the map of a DEM mission is the start–goal box plus a margin, and
//! the box of a diagonal route grows with the square of its length (a
//! 40 km diagonal boxes 800 km², most of it far from any path the planner
//! may take). The strip grows with the length: what is gridded, projected
//! and read from the DEM is the strip, so time and memory follow the
//! route. Along an east–west or north–south route the strip is the box.
//!
//! A strip has its own frame: u along the segment from a point
//! `half_width` behind the start, v across it from its right-hand edge,
//! both in metres. Map coordinates and (u, v) differ by a rotation and a
//! shift, so a grid in (u, v) is a plain grid in the map, turned.
//!
//! Here too, what follows from a route's length alone: the strip's
//! half-width ([`strip_half_width`]), the wall beyond it
//! ([`STRIP_WALL_M`]) and the planning resolution ([`route_resolution`]).

/// A rectangle in the map frame along the start–goal segment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Strip {
    /// Map (x, y) of the strip's corner at u = 0, v = 0, metres.
    pub origin: [f64; 2],
    /// Unit vector of the u axis (start towards goal) in the map.
    pub(crate) axis: [f64; 2],
    /// Extent along u and across (v), metres.
    pub size: [f64; 2],
}

impl Strip {
    /// The strip of the points within `half_width` metres of the segment
    /// from `a` to `b` (map x, y) measured across it, and up to
    /// `half_width` beyond either end along it. A segment shorter than a
    /// millimetre runs east.
    pub fn around(a: [f64; 2], b: [f64; 2], half_width: f64) -> Strip {
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = d[0].hypot(d[1]);
        let axis = if len > 1e-3 {
            [d[0] / len, d[1] / len]
        } else {
            [1.0, 0.0]
        };
        let perp = [-axis[1], axis[0]];
        Strip {
            origin: [
                a[0] - half_width * (axis[0] + perp[0]),
                a[1] - half_width * (axis[1] + perp[1]),
            ],
            axis,
            size: [len + 2.0 * half_width, 2.0 * half_width],
        }
    }

    /// (u, v) of map point (x, y), metres.
    #[inline(always)]
    pub(crate) fn to_uv(self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.origin[0], y - self.origin[1]);
        (
            dx * self.axis[0] + dy * self.axis[1],
            dy * self.axis[0] - dx * self.axis[1],
        )
    }

    /// Map (x, y) of strip point (u, v), metres.
    pub fn to_map(&self, u: f64, v: f64) -> [f64; 2] {
        [
            self.origin[0] + u * self.axis[0] - v * self.axis[1],
            self.origin[1] + u * self.axis[1] + v * self.axis[0],
        ]
    }

    /// Whether map point (x, y) is within the strip, up to `slack` metres
    /// beyond its edges.
    pub fn contains(&self, x: f64, y: f64, slack: f64) -> bool {
        let (u, v) = self.to_uv(x, y);
        u >= -slack && v >= -slack && u <= self.size[0] + slack && v <= self.size[1] + slack
    }

    /// This strip grown by `d` metres on every side.
    pub(crate) fn grown(&self, d: f64) -> Strip {
        let perp = [-self.axis[1], self.axis[0]];
        Strip {
            origin: [
                self.origin[0] - d * (self.axis[0] + perp[0]),
                self.origin[1] - d * (self.axis[1] + perp[1]),
            ],
            axis: self.axis,
            size: [self.size[0] + 2.0 * d, self.size[1] + 2.0 * d],
        }
    }

    /// The four corners in the map, counter-clockwise from the origin.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        [
            self.to_map(0.0, 0.0),
            self.to_map(self.size[0], 0.0),
            self.to_map(self.size[0], self.size[1]),
            self.to_map(0.0, self.size[1]),
        ]
    }

    /// Area, square metres.
    pub fn area(&self) -> f64 {
        self.size[0] * self.size[1]
    }
}

/// Horizontal distance per free control point, metres.
pub(crate) const CONTROL_POINT_SPACING_M: f64 = 300.0;
/// Horizontal distance per path sample, metres.
pub(crate) const SAMPLE_SPACING_M: f64 = 10.0;
/// Height of the grid beyond the planning strip, metres: above any
/// ground ([`super::dem::HIGHEST_M`]) plus any altitude bound, so the
/// corridor search closes it and the objective pays for entering it.
pub(crate) const STRIP_WALL_M: f64 = 20_000.0;

/// Widest the planning strip's room for detours grows, metres (see
/// [`strip_half_width`]).
pub(crate) const STRIP_DETOUR_MAX_M: f64 = 3000.0;

/// Half-width of the planning strip of a route `distance` metres long:
/// the margin, or a quarter of the distance up to
/// [`STRIP_DETOUR_MAX_M`] when that is wider, so a short route has room
/// to go round a zone across its line as it had in the start-goal box,
/// and a long one a strip of fixed width (its area grows with its
/// length).
pub(crate) fn strip_half_width(distance: f64, margin: f64) -> f64 {
    margin.max((distance / 4.0).min(STRIP_DETOUR_MAX_M))
}

/// Most free control points a DEM mission gets, whatever its length.
pub(crate) const MAX_CONTROL_POINTS: usize = 100;
/// Most path samples a DEM mission gets.
pub(crate) const MAX_SAMPLES: usize = 100_000;

/// How finely a route is planned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Resolution {
    /// Free control points of the spline.
    pub control_points: usize,
    /// Path samples the objective reads.
    pub samples: usize,
}

/// The resolution of a route `distance` metres long (horizontal,
/// start to goal): one free control point per
/// [`CONTROL_POINT_SPACING_M`] and one sample per [`SAMPLE_SPACING_M`],
/// never fewer than the planner section asks for (`control_points`,
/// `samples`), never more than [`MAX_CONTROL_POINTS`] and
/// [`MAX_SAMPLES`]. Beyond 30 km the control points are capped, so they
/// stand farther apart than [`CONTROL_POINT_SPACING_M`]: the curve
/// follows the terrain less closely, the lift and the check still keep
/// h_safe. This is the one place the planning resolution follows from the
/// route.
pub(crate) fn route_resolution(distance: f64, control_points: usize, samples: usize) -> Resolution {
    let per = |spacing: f64| (distance.max(0.0) / spacing).ceil() as usize;
    Resolution {
        control_points: control_points
            .max(per(CONTROL_POINT_SPACING_M))
            .min(MAX_CONTROL_POINTS),
        samples: samples.max(per(SAMPLE_SPACING_M)).min(MAX_SAMPLES),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_diagonal_strip_holds_its_segment_and_not_the_far_corners() {
        let s = Strip::around([1000.0, 1000.0], [31_000.0, 41_000.0], 500.0);
        assert!((s.size[0] - 51_000.0).abs() < 1e-6 && s.size[1] == 1000.0);
        for t in [0.0, 0.25, 0.5, 1.0] {
            let p = [1000.0 + 30_000.0 * t, 1000.0 + 40_000.0 * t];
            assert!(s.contains(p[0], p[1], 0.0), "{p:?}");
            let (u, v) = s.to_uv(p[0], p[1]);
            let q = s.to_map(u, v);
            assert!((q[0] - p[0]).abs() < 1e-9 && (q[1] - p[1]).abs() < 1e-9);
            assert!((v - 500.0).abs() < 1e-9);
        }
        // 499 m beside the segment is in; 501 m is not; the box's corners are far out.
        let perp = [-0.8, 0.6];
        let mid = [16_000.0, 21_000.0];
        assert!(s.contains(mid[0] + 499.0 * perp[0], mid[1] + 499.0 * perp[1], 0.0));
        assert!(!s.contains(mid[0] + 501.0 * perp[0], mid[1] + 501.0 * perp[1], 0.0));
        assert!(!s.contains(31_000.0, 1000.0, 0.0));
        assert!(s.area() < 0.05 * 31_000.0 * 41_000.0);
        assert!(s
            .grown(10.0)
            .contains(mid[0] + 505.0 * perp[0], mid[1] + 505.0 * perp[1], 0.0));
    }
}
