//! Decision variables in the frame of a guide polyline from start to goal
//! (the straight start–goal line when nothing is in the way, see
//! [`crate::flight::guide`]).
//!
//! Free control point i of n (i = 1..=n) is three numbers:
//! - `along`: a shift of its station along the guide, in units of the
//!   station spacing D/(n+1) (D the guide's length), bounded to
//!   (-1/2, 1/2), so the stations stay strictly in order from start to
//!   goal;
//! - `lateral`: its signed horizontal offset from the guide, across the
//!   guide's segment at that station, metres (left positive), in a band
//!   symmetric about the guide;
//! - `vertical`: its offset from the straight line's altitude at its
//!   nominal station, metres, bounded so the point stays within the
//!   mission's altitude bounds.
//!
//! Why: the all-zero vector is the guide, and every bound is symmetric
//! about it, so an optimizer's pull towards the origin or the box centre
//! favours no part of the map; the same scenario mirrored or rotated has
//! the same decision space. The stations are strictly increasing along the
//! guide, so the control points never go back along it: a path that must
//! first move away from the goal (out of a cup) is encodable when the
//! guide does so, and a loop is not. Along a straight guide the band
//! reaches the farthest map corner, and the curve's along-track coordinate
//! is monotone (a B-spline's coordinate function is monotone when its
//! control coefficients are). Along a bent guide the band is narrower
//! ([`bent_band`]): the guide already says which way round to go.

/// Largest station shift, in station spacings (strictly below one half, so
/// that neighbouring stations never meet).
pub(crate) const MAX_SHIFT: f64 = 0.45;

/// One segment of the guide.
#[derive(Debug, Clone, Copy)]
struct Seg {
    /// Its first vertex, metres.
    origin: [f64; 2],
    /// Unit vector along it.
    along: [f64; 2],
    /// Unit vector to its left.
    left: [f64; 2],
    /// Guide arc length at its first vertex, metres.
    s0: f64,
}

/// The guide's frame and the bounds of the decision variables.
#[derive(Debug, Clone)]
pub struct Encoding {
    start: [f64; 3],
    goal: [f64; 3],
    n_free: usize,
    /// The guide's segments, in order (one for the straight line).
    segs: Vec<Seg>,
    /// Horizontal length of the guide, metres.
    distance: f64,
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Altitude each free point's `vertical` is measured from, metres:
    /// the straight line's at its nominal station, or a reference profile
    /// ([`Encoding::with_reference`]).
    zref: Vec<f64>,
}

/// The lateral band of a bent guide, metres: twice the station spacing
/// D/(n+1), at least 5 m, and never wider than the straight line's band.
/// Wider offsets at a bend would let neighbouring control points cross
/// over each other's side of the guide.
pub(crate) fn bent_band(distance: f64, n_free: usize, straight_band: f64) -> f64 {
    (2.0 * distance / (n_free + 1) as f64)
        .max(5.0)
        .min(straight_band)
}

impl Encoding {
    /// The encoding for `n_free` free points between `start` and `goal`
    /// along the straight line between them, over a map [0, size_x] x
    /// [0, size_y] with altitudes in `z_bounds`.
    pub fn new(
        start: [f64; 3],
        goal: [f64; 3],
        n_free: usize,
        size: [f64; 2],
        z_bounds: [f64; 2],
    ) -> Encoding {
        Encoding::along(
            &[[start[0], start[1]], [goal[0], goal[1]]],
            start,
            goal,
            n_free,
            size,
            z_bounds,
        )
    }

    /// The encoding along `guide` (vertices in the plane, the first at
    /// the start and the last at the goal; repeated vertices are dropped).
    pub fn along(
        guide: &[[f64; 2]],
        start: [f64; 3],
        goal: [f64; 3],
        n_free: usize,
        size: [f64; 2],
        z_bounds: [f64; 2],
    ) -> Encoding {
        let mut pts: Vec<[f64; 2]> = vec![[start[0], start[1]]];
        let inner = guide.get(1..guide.len().saturating_sub(1)).unwrap_or(&[]);
        for p in inner.iter().chain([&[goal[0], goal[1]]]) {
            let q = pts[pts.len() - 1];
            if (p[0] - q[0]).hypot(p[1] - q[1]) > 1e-9 || pts.len() == 1 {
                pts.push(*p);
            }
        }
        let mut segs = Vec::with_capacity(pts.len() - 1);
        let mut s0 = 0.0;
        for w in pts.windows(2) {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let len = (dx * dx + dy * dy).sqrt();
            let along = if len > 1e-9 {
                [dx / len, dy / len]
            } else {
                [1.0, 0.0]
            };
            segs.push(Seg {
                origin: w[0],
                along,
                left: [-along[1], along[0]],
                s0,
            });
            s0 += len;
        }
        let distance = s0;
        // The straight line's band reaches the farthest map corner on
        // either side, the same width both ways.
        let left = segs[0].left;
        let straight_band = [[0.0, 0.0], [size[0], 0.0], [0.0, size[1]], size]
            .iter()
            .map(|c| ((c[0] - start[0]) * left[0] + (c[1] - start[1]) * left[1]).abs())
            .fold(0.0, f64::max)
            .max(1.0);
        let lateral = if segs.len() == 1 {
            straight_band
        } else {
            bent_band(distance, n_free, straight_band)
        };
        let mut lower = Vec::with_capacity(3 * n_free);
        let mut upper = Vec::with_capacity(3 * n_free);
        let mut zref = Vec::with_capacity(n_free);
        for i in 1..=n_free {
            let z_line = start[2] + station(i, n_free) * (goal[2] - start[2]);
            lower.extend([-MAX_SHIFT, -lateral, z_bounds[0] - z_line]);
            upper.extend([MAX_SHIFT, lateral, z_bounds[1] - z_line]);
            zref.push(z_line);
        }
        Encoding {
            start,
            goal,
            n_free,
            segs,
            distance,
            lower,
            upper,
            zref,
        }
    }

    /// The same encoding with each free point's `vertical` measured from
    /// `zref[i]` (one altitude per free point, metres) instead of the
    /// straight line, and bounded to `reach` metres either side of it
    /// within `z_bounds`; the lateral offsets narrow to [`bent_band`],
    /// since the reference holds only near the guide. The all-zero vector is then the guide flown at
    /// the reference altitudes. Used under an AGL band, whose reference
    /// follows the terrain (see [`crate::flight::band`]). Ignored when
    /// `zref` does not have one altitude per free point.
    pub fn with_reference(mut self, zref: &[f64], reach: f64, z_bounds: [f64; 2]) -> Encoding {
        if zref.len() != self.n_free || !zref.iter().all(|z| z.is_finite()) {
            return self;
        }
        let lateral = bent_band(self.distance, self.n_free, self.upper[1]);
        for (i, &z) in zref.iter().enumerate() {
            self.lower[3 * i + 1] = -lateral;
            self.upper[3 * i + 1] = lateral;
            let z = z.clamp(z_bounds[0], z_bounds[1]);
            self.lower[3 * i + 2] = (z - reach).max(z_bounds[0]) - z;
            self.upper[3 * i + 2] = (z + reach).min(z_bounds[1]) - z;
            self.zref[i] = z;
        }
        self
    }

    /// Number of decision variables (3 per free point).
    pub fn dim(&self) -> usize {
        3 * self.n_free
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Start, metres (local map frame).
    pub fn start(&self) -> [f64; 3] {
        self.start
    }

    /// Goal, metres (local map frame).
    pub fn goal(&self) -> [f64; 3] {
        self.goal
    }

    /// The guide's vertices in the plane, metres.
    pub fn guide(&self) -> Vec<[f64; 2]> {
        let mut v: Vec<[f64; 2]> = self.segs.iter().map(|s| s.origin).collect();
        v.push([self.goal[0], self.goal[1]]);
        v
    }

    /// The control polygon [start, C1..Cn, goal] for x, into `out` (n + 2
    /// points). x must lie within the bounds.
    #[inline]
    pub fn decode_into(&self, x: &[f64], out: &mut [[f64; 3]]) {
        let n = self.n_free;
        out[0] = self.start;
        out[n + 1] = self.goal;
        let spacing = 1.0 / (n + 1) as f64;
        // Stations increase with i, so the segment index only moves on.
        let mut k = 0;
        for (i, v) in x.chunks_exact(3).enumerate().take(n) {
            let f = station(i + 1, n);
            let a = (f + v[0] * spacing) * self.distance;
            while k + 1 < self.segs.len() && a >= self.segs[k + 1].s0 {
                k += 1;
            }
            let seg = &self.segs[k];
            let a = a - seg.s0;
            let l = v[1];
            out[i + 1] = [
                seg.origin[0] + a * seg.along[0] + l * seg.left[0],
                seg.origin[1] + a * seg.along[1] + l * seg.left[1],
                self.zref[i] + v[2],
            ];
        }
    }

    /// [`Encoding::decode_into`] into a new vector.
    pub fn decode(&self, x: &[f64]) -> Vec<[f64; 3]> {
        let mut out = vec![[0.0; 3]; self.n_free + 2];
        self.decode_into(x, &mut out);
        out
    }

    /// The decision vector of free control points `free` (n of them), when
    /// they can be encoded: None when their stations along the guide are
    /// not strictly in order within the allowed shifts, or a point is out
    /// of bounds. Each point is read in the frame of the segment its
    /// station falls on, as [`Encoding::decode_into`] places it.
    pub fn encode(&self, free: &[[f64; 3]]) -> Option<Vec<f64>> {
        if free.len() != self.n_free || self.distance <= 1e-9 {
            return None;
        }
        let n = self.n_free;
        let spacing = 1.0 / (n + 1) as f64;
        let mut x = Vec::with_capacity(3 * n);
        for (i, p) in free.iter().enumerate() {
            let f = station(i + 1, n);
            // The segment whose frame reads the point back onto itself.
            let found = self.segs.iter().enumerate().find_map(|(k, seg)| {
                let (dx, dy) = (p[0] - seg.origin[0], p[1] - seg.origin[1]);
                let a = dx * seg.along[0] + dy * seg.along[1];
                let l = dx * seg.left[0] + dy * seg.left[1];
                let end = self.segs.get(k + 1).map_or(f64::INFINITY, |s| s.s0);
                let s = seg.s0 + a;
                let first = k == 0 && s < seg.s0;
                ((s >= seg.s0 || first) && s < end).then_some((s, l))
            });
            let (s, l) = found?;
            let shift = (s / self.distance - f) / spacing;
            let v = p[2] - self.zref[i];
            x.extend([shift, l, v]);
        }
        let inside = x
            .iter()
            .zip(&self.lower)
            .zip(&self.upper)
            .all(|((v, lo), hi)| v.is_finite() && *v >= lo - 1e-9 && *v <= hi + 1e-9);
        inside.then_some(x)
    }
}

/// Nominal station of free point i of n, as a fraction of the line.
fn station(i: usize, n: usize) -> f64 {
    i as f64 / (n + 1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mirror_x(p: [f64; 3], size: f64) -> [f64; 3] {
        [size - p[0], p[1], p[2]]
    }

    #[test]
    fn zero_is_the_straight_line() {
        let e = Encoding::new(
            [10.0, 10.0, 10.0],
            [90.0, 90.0, 30.0],
            4,
            [100.0; 2],
            [0.0, 100.0],
        );
        let poly = e.decode(&vec![0.0; e.dim()]);
        for (i, p) in poly.iter().enumerate() {
            let f = i as f64 / 5.0;
            assert!((p[0] - (10.0 + 80.0 * f)).abs() < 1e-9);
            assert!((p[1] - (10.0 + 80.0 * f)).abs() < 1e-9);
            assert!((p[2] - (10.0 + 20.0 * f)).abs() < 1e-9);
        }
    }

    #[test]
    fn bounds_are_symmetric_about_the_line() {
        let e = Encoding::new(
            [10.0, 10.0, 10.0],
            [90.0, 90.0, 30.0],
            3,
            [100.0; 2],
            [0.0, 100.0],
        );
        for k in 0..e.dim() {
            if k % 3 != 2 {
                assert_eq!(e.lower()[k], -e.upper()[k]);
            }
        }
    }

    #[test]
    fn mirrored_scenario_decodes_to_the_mirrored_path() {
        // The same decision vector with the lateral offsets negated is the
        // mirror image: the decision space is the same for both.
        let size = [100.0, 100.0];
        let a = Encoding::new(
            [10.0, 10.0, 10.0],
            [90.0, 90.0, 30.0],
            3,
            size,
            [0.0, 100.0],
        );
        let b = Encoding::new(
            [90.0, 10.0, 10.0],
            [10.0, 90.0, 30.0],
            3,
            size,
            [0.0, 100.0],
        );
        assert_eq!(a.lower(), b.lower());
        assert_eq!(a.upper(), b.upper());
        let x = [0.2, 7.0, 3.0, -0.3, -12.0, 9.0, 0.1, 4.0, -2.0];
        let mut xm = x;
        for k in (1..9).step_by(3) {
            xm[k] = -xm[k];
        }
        for (p, q) in a.decode(&x).iter().zip(b.decode(&xm)) {
            let m = mirror_x(*p, 100.0);
            for c in 0..3 {
                assert!((m[c] - q[c]).abs() < 1e-9, "{m:?} vs {q:?}");
            }
        }
    }

    #[test]
    fn rotated_scenario_has_the_same_decision_space_and_path_shape() {
        // Rotating start and goal about the map centre by 90 degrees maps
        // every decoded point by the same rotation.
        let size = [100.0, 100.0];
        let rot = |p: [f64; 3]| [100.0 - p[1], p[0], p[2]];
        let (s, g) = ([10.0, 10.0, 10.0], [90.0, 90.0, 30.0]);
        let a = Encoding::new(s, g, 3, size, [0.0, 100.0]);
        let b = Encoding::new(rot(s), rot(g), 3, size, [0.0, 100.0]);
        assert_eq!(a.lower(), b.lower());
        let x = [0.2, 7.0, 3.0, -0.3, -12.0, 9.0, 0.1, 4.0, -2.0];
        for (p, q) in a.decode(&x).iter().zip(b.decode(&x)) {
            let r = rot(*p);
            for c in 0..3 {
                assert!((r[c] - q[c]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn encode_round_trips_and_refuses_a_loop() {
        let e = Encoding::new(
            [10.0, 10.0, 10.0],
            [90.0, 90.0, 30.0],
            3,
            [100.0; 2],
            [0.0, 100.0],
        );
        let x = vec![0.2, 7.0, 3.0, -0.3, -12.0, 9.0, 0.1, 4.0, -2.0];
        let poly = e.decode(&x);
        let back = e.encode(&poly[1..4]).expect("encodable");
        for (a, b) in x.iter().zip(&back) {
            assert!((a - b).abs() < 1e-9);
        }
        // Control points that go back towards the start (a loop around the
        // start) have stations out of order: they cannot be encoded.
        let looped = [[30.0, 30.0, 10.0], [15.0, 25.0, 10.0], [25.0, 12.0, 10.0]];
        assert!(e.encode(&looped).is_none());
    }

    #[test]
    fn any_encoded_curve_moves_monotonically_along_the_line() {
        use crate::path::BSpline;
        use nalgebra::Vector3;
        let e = Encoding::new(
            [10.0, 10.0, 10.0],
            [90.0, 90.0, 30.0],
            6,
            [100.0; 2],
            [0.0, 100.0],
        );
        // Extreme shifts alternating in sign: the worst case for order.
        let mut x = Vec::new();
        for i in 0..6 {
            let s = if i % 2 == 0 { MAX_SHIFT } else { -MAX_SHIFT };
            x.extend([s, if i % 2 == 0 { 40.0 } else { -40.0 }, 0.0]);
        }
        let poly: Vec<Vector3<f64>> = e.decode(&x).into_iter().map(Vector3::from).collect();
        let spline = BSpline::new(&poly);
        let dir = Vector3::new(1.0, 1.0, 0.0).normalize();
        let mut last = f64::NEG_INFINITY;
        for k in 0..=2000 {
            let a = spline.point(k as f64 / 2000.0).dot(&dir);
            assert!(a >= last - 1e-9, "turned back at u = {}", k as f64 / 2000.0);
            last = a;
        }
    }
}
