//! Clamped uniform B-splines evaluated with de Boor's algorithm (de Boor,
//! "On calculating with B-splines", J. Approx. Theory 6, 1972; Piegl &
//! Tiller, The NURBS Book, Alg. A3.1 and Eq. 3.3 for derivatives).
//!
//! The optimizer evaluates the same m parameters thousands of times for
//! different control points, so [`SampleTable`] precomputes the basis
//! weights once: each sample is then four multiply-adds per coordinate,
//! giving exactly the points de Boor's algorithm gives (tested).

use nalgebra::Vector3;
use std::ops::Range;

/// A clamped B-spline curve in 3D with a uniform interior knot vector.
#[derive(Debug, Clone, PartialEq)]
pub struct BSpline {
    degree: usize,
    knots: Vec<f64>,
    ctrl: Vec<Vector3<f64>>,
}

impl BSpline {
    /// The paper's curve: cubic (or lower when there are fewer than four
    /// control points), clamped, uniform, over `control` (at least 2 points).
    ///
    /// # Panics
    /// With fewer than 2 control points (a programming error: the mission
    /// file validation guarantees at least start, one free point and goal).
    pub fn new(control: &[Vector3<f64>]) -> BSpline {
        assert!(
            control.len() >= 2,
            "a B-spline needs at least 2 control points"
        );
        let degree = 3.min(control.len() - 1);
        BSpline {
            degree,
            knots: clamped_uniform_knots(control.len(), degree),
            ctrl: control.to_vec(),
        }
    }

    /// Polynomial degree.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// Control points.
    pub fn control(&self) -> &[Vector3<f64>] {
        &self.ctrl
    }

    /// Point at parameter u in [0, 1] (clamped into it), by de Boor.
    pub fn point(&self, u: f64) -> Vector3<f64> {
        de_boor(self.degree, &self.knots, &self.ctrl, u.clamp(0.0, 1.0))
    }

    /// [`BSpline::point`] at each of `u`, to the bit, handed to `out` with
    /// its index in order. The cubic case takes [`LANES`] parameters of
    /// one knot span at a time, in lanes the compiler vectorises (the
    /// mission sampler evaluates tens of thousands of points).
    pub fn each_point(&self, u: &[f64], mut out: impl FnMut(usize, Vector3<f64>)) {
        let (t, n) = (&self.knots, self.ctrl.len());
        let mut i = 0;
        while i < u.len() {
            if self.degree == 3 && i + LANES <= u.len() {
                let lanes: [f64; LANES] = std::array::from_fn(|l| u[i + l].clamp(0.0, 1.0));
                let k = span(3, t, n, lanes[0]);
                if lanes.iter().all(|&v| in_span(t, n, k, v)) {
                    let d = triangle_lanes(t, k, lanes, &self.ctrl[k - 3..=k]);
                    for (l, p) in d.into_iter().enumerate() {
                        out(i + l, Vector3::from(p));
                    }
                    i += LANES;
                    continue;
                }
            }
            out(i, de_boor(self.degree, t, &self.ctrl, u[i].clamp(0.0, 1.0)));
            i += 1;
        }
    }

    /// The derivative curve dP/du, one degree lower (Piegl & Tiller Eq. 3.3).
    pub fn derivative_curve(&self) -> BSpline {
        let p = self.degree;
        if p == 0 {
            return BSpline {
                degree: 0,
                knots: self.knots.clone(),
                ctrl: vec![Vector3::zeros(); self.ctrl.len()],
            };
        }
        let q: Vec<Vector3<f64>> = (0..self.ctrl.len() - 1)
            .map(|i| {
                let span = self.knots[i + p + 1] - self.knots[i + 1];
                (self.ctrl[i + 1] - self.ctrl[i]) * (p as f64 / span)
            })
            .collect();
        BSpline {
            degree: p - 1,
            knots: self.knots[1..self.knots.len() - 1].to_vec(),
            ctrl: q,
        }
    }

    /// dP/du at u.
    pub fn derivative(&self, u: f64) -> Vector3<f64> {
        self.derivative_curve().point(u)
    }

    /// Curvature kappa = |P' x P''| / |P'|^3 at u, 1/metres (0 where P' = 0).
    pub fn curvature(&self, u: f64) -> f64 {
        let d1 = self.derivative_curve();
        let d2 = d1.derivative_curve();
        curvature_of(d1.point(u), d2.point(u))
    }

    /// Curvature at each of `m` equally spaced parameters in [0, 1].
    pub fn curvatures(&self, m: usize) -> Vec<f64> {
        let d1 = self.derivative_curve();
        let d2 = d1.derivative_curve();
        params(m)
            .map(|u| curvature_of(d1.point(u), d2.point(u)))
            .collect()
    }

    /// Points at `m` equally spaced parameters u_i = i / (m - 1).
    pub fn sample(&self, m: usize) -> Vec<Vector3<f64>> {
        params(m).map(|u| self.point(u)).collect()
    }
}

fn curvature_of(d1: Vector3<f64>, d2: Vector3<f64>) -> f64 {
    let speed = d1.norm();
    if speed < 1e-12 {
        0.0
    } else {
        d1.cross(&d2).norm() / (speed * speed * speed)
    }
}

/// The m equally spaced parameters i / (m - 1), i = 0..m.
pub fn params(m: usize) -> impl Iterator<Item = f64> {
    let last = (m.max(2) - 1) as f64;
    (0..m).map(move |i| i as f64 / last)
}

/// Knots for n control points: degree+1 zeros, uniform interior, degree+1 ones.
fn clamped_uniform_knots(n: usize, degree: usize) -> Vec<f64> {
    let interior = n - degree - 1;
    let mut k = vec![0.0; degree + 1];
    k.extend((1..=interior).map(|i| i as f64 / (interior + 1) as f64));
    k.extend(std::iter::repeat_n(1.0, degree + 1));
    k
}

/// Index k of the knot span [t_k, t_{k+1}) holding u; u = 1 takes the last
/// non-empty span so the curve ends exactly at the last control point.
fn span(degree: usize, knots: &[f64], n: usize, u: f64) -> usize {
    if u >= knots[n] {
        return n - 1;
    }
    let mut k = degree;
    while k + 1 < n && knots[k + 1] <= u {
        k += 1;
    }
    k
}

/// Whether [`span`] gives k for u, without its search from the first span.
fn in_span(knots: &[f64], n: usize, k: usize, u: f64) -> bool {
    if u >= knots[n] {
        k == n - 1
    } else {
        knots[k] <= u && (k + 1 == n || u < knots[k + 1])
    }
}

/// Parameters [`BSpline::each_point`] evaluates together.
const LANES: usize = 4;

/// [`triangle`] of the cubic case for [`LANES`] parameters of span k at
/// once, from its working points `c` (control points k - 3..=k): each lane
/// takes the same operations as the scalar form, so the same points.
fn triangle_lanes(t: &[f64], k: usize, u: [f64; LANES], c: &[Vector3<f64>]) -> [[f64; 3]; LANES] {
    // d[j][axis][lane]
    let mut d: [[[f64; LANES]; 3]; 4] =
        std::array::from_fn(|j| std::array::from_fn(|q| [c[j][q]; LANES]));
    for r in 1..=3 {
        for j in (r..=3).rev() {
            let lo = t[j + k - 3];
            let hi = t[j + 1 + k - r];
            let a = u.map(|u| if hi > lo { (u - lo) / (hi - lo) } else { 0.0 });
            let (below, rest) = d.split_at_mut(j);
            let (prev, cur) = (&below[j - 1], &mut rest[0]);
            for (cur, prev) in cur.iter_mut().zip(prev) {
                for l in 0..LANES {
                    cur[l] = prev[l] * (1.0 - a[l]) + cur[l] * a[l];
                }
            }
        }
    }
    std::array::from_fn(|l| std::array::from_fn(|q| d[3][q][l]))
}

/// de Boor's algorithm (The NURBS Book, Alg. A3.1 in its triangular form).
fn de_boor(p: usize, t: &[f64], c: &[Vector3<f64>], u: f64) -> Vector3<f64> {
    let k = span(p, t, c.len(), u);
    if p == 3 {
        // The paper's degree, with its working points in registers (the
        // mission sampler calls this tens of thousands of times).
        let mut d = [c[k - 3], c[k - 2], c[k - 1], c[k]];
        triangle(t, k, u, &mut d);
        return d[3];
    }
    de_boor_any(p, t, c, k, u)
}

/// [`de_boor`] in span k for any degree p.
fn de_boor_any(p: usize, t: &[f64], c: &[Vector3<f64>], k: usize, u: f64) -> Vector3<f64> {
    // The working points on the stack for the usual degrees.
    let mut stack = [Vector3::zeros(); 8];
    let mut heap = Vec::new();
    let d: &mut [Vector3<f64>] = if p < stack.len() {
        &mut stack[..=p]
    } else {
        heap.resize(p + 1, Vector3::zeros());
        &mut heap
    };
    for (j, dj) in d.iter_mut().enumerate() {
        *dj = c[j + k - p];
    }
    triangle(t, k, u, d);
    d[p]
}

/// The triangle of de Boor's algorithm over the p + 1 working points `d`
/// of span k: `d[p]` ends as the curve point at u.
#[inline(always)]
fn triangle(t: &[f64], k: usize, u: f64, d: &mut [Vector3<f64>]) {
    let p = d.len() - 1;
    for r in 1..=p {
        for j in (r..=p).rev() {
            let lo = t[j + k - p];
            let hi = t[j + 1 + k - r];
            let a = if hi > lo { (u - lo) / (hi - lo) } else { 0.0 };
            d[j] = d[j - 1] * (1.0 - a) + d[j] * a;
        }
    }
}

/// Precomputed basis weights for evaluating many curves with the same knot
/// vector at the same m parameters.
#[derive(Debug, Clone)]
pub struct SampleTable {
    degree: usize,
    /// Per sample: index of the first of the (degree + 1) active control points.
    first: Vec<usize>,
    /// The (degree + 1) basis weights, padded to 4, by position: wj[j][i]
    /// weighs control point first[i] + j at sample i. Stored by position
    /// so that [`SampleTable::points`] runs over the samples in straight
    /// lines.
    wj: [Vec<f64>; 4],
    /// Runs of consecutive samples sharing their first control point:
    /// (first control point, first sample, one past the last sample).
    runs: Vec<(usize, usize, usize)>,
}

impl SampleTable {
    /// Weights for a clamped uniform spline over `n_ctrl` points (at least
    /// 2) at `m` equally spaced parameters.
    pub fn new(n_ctrl: usize, m: usize) -> SampleTable {
        let degree = 3.min(n_ctrl - 1);
        let knots = clamped_uniform_knots(n_ctrl, degree);
        let mut first = Vec::with_capacity(m);
        let mut weights = Vec::with_capacity(m);
        for u in params(m) {
            let k = span(degree, &knots, n_ctrl, u);
            let lo = k - degree;
            let mut w = [0.0; 4];
            // Basis weight of control point lo + j = de Boor on the unit impulse.
            for (j, wj) in w.iter_mut().enumerate().take(degree + 1) {
                let mut unit = vec![Vector3::zeros(); n_ctrl];
                unit[lo + j] = Vector3::new(1.0, 0.0, 0.0);
                *wj = de_boor(degree, &knots, &unit, u).x;
            }
            first.push(lo);
            weights.push(w);
        }
        let wj = std::array::from_fn(|j| weights.iter().map(|w| w[j]).collect());
        let mut runs: Vec<(usize, usize, usize)> = Vec::new();
        for (i, &lo) in first.iter().enumerate() {
            match runs.last_mut() {
                Some(run) if run.0 == lo => run.2 = i + 1,
                _ => runs.push((lo, i, i + 1)),
            }
        }
        SampleTable {
            degree,
            first,
            wj,
            runs,
        }
    }

    /// Number of samples m.
    pub fn len(&self) -> usize {
        self.first.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.first.is_empty()
    }

    /// The four basis weights of sample i (zero beyond degree + 1).
    fn weights(&self, i: usize) -> [f64; 4] {
        self.wj.each_ref().map(|w| w[i])
    }

    /// Sample i of the curve over the control polygon `poly` (the same
    /// number of points the table was built for).
    #[inline(always)]
    pub fn point(&self, i: usize, poly: &[[f64; 3]]) -> [f64; 3] {
        let lo = self.first[i];
        let w = self.weights(i);
        if self.degree == 3 {
            // The paper's cubic case, unrolled: one bounds check, 12 multiply-adds.
            let c: &[[f64; 3]; 4] = poly[lo..lo + 4].try_into().expect("4 points");
            let mut p = [0.0; 3];
            for k in 0..3 {
                p[k] = w[0] * c[0][k] + w[1] * c[1][k] + w[2] * c[2][k] + w[3] * c[3][k];
            }
            return p;
        }
        let mut p = [0.0; 3];
        for (wj, c) in w.iter().zip(&poly[lo..=lo + self.degree]) {
            p[0] += wj * c[0];
            p[1] += wj * c[1];
            p[2] += wj * c[2];
        }
        p
    }

    /// All samples at once into `out` = [x, y, z] (each m long): the
    /// points [`SampleTable::point`] gives, bit for bit, but computed a
    /// run of samples at a time over the same four control points, one
    /// coordinate at a time, which the compiler turns into vector code.
    #[inline(always)]
    pub fn points(&self, poly: &[[f64; 3]], out: [&mut [f64]; 3]) {
        self.points_in(poly, out, 0..self.len());
    }

    /// Samples `range` only, into the same places of `out` as
    /// [`SampleTable::points`] puts them (the same values, bit for bit).
    #[inline(always)]
    pub fn points_in(&self, poly: &[[f64; 3]], mut out: [&mut [f64]; 3], range: Range<usize>) {
        if self.degree != 3 {
            for i in range {
                let p = self.point(i, poly);
                for (o, v) in out.iter_mut().zip(p) {
                    o[i] = v;
                }
            }
            return;
        }
        let [w0, w1, w2, w3] = &self.wj;
        for &(lo, from, to) in &self.runs {
            let (from, to) = (from.max(range.start), to.min(range.end));
            if from >= to {
                continue;
            }
            let c: &[[f64; 3]; 4] = poly[lo..lo + 4].try_into().expect("4 points");
            for (k, o) in out.iter_mut().enumerate() {
                let (a, b, c2, d) = (c[0][k], c[1][k], c[2][k], c[3][k]);
                let w = w0[from..to]
                    .iter()
                    .zip(&w1[from..to])
                    .zip(&w2[from..to])
                    .zip(&w3[from..to]);
                for (o, (((w0, w1), w2), w3)) in o[from..to].iter_mut().zip(w) {
                    *o = w0 * a + w1 * b + w2 * c2 + w3 * d;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arr(c: &[Vector3<f64>]) -> Vec<[f64; 3]> {
        c.iter().map(|v| [v.x, v.y, v.z]).collect()
    }

    fn polygon() -> Vec<Vector3<f64>> {
        (0..12)
            .map(|i| {
                let t = i as f64;
                Vector3::new(
                    10.0 + 7.0 * t,
                    10.0 + 3.0 * t + (t * 0.9).sin() * 8.0,
                    10.0 + (t * 0.5).cos() * 15.0,
                )
            })
            .collect()
    }

    #[test]
    fn ends_at_first_and_last_control_point() {
        let c = polygon();
        let s = BSpline::new(&c);
        assert!((s.point(0.0) - c[0]).norm() < 1e-12);
        assert!((s.point(1.0) - c[11]).norm() < 1e-12);
    }

    #[test]
    fn cubic_de_boor_is_that_of_any_degree_to_the_bit() {
        let c = polygon();
        let t = clamped_uniform_knots(c.len(), 3);
        for i in 0..=1000 {
            let u = i as f64 / 1000.0;
            let k = span(3, &t, c.len(), u);
            let (a, b) = (de_boor(3, &t, &c, u), de_boor_any(3, &t, &c, k, u));
            assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "u {u}");
        }
    }

    #[test]
    fn each_point_is_point_to_the_bit() {
        let c = polygon();
        // Dense in order (most groups of four share a span, some straddle
        // a knot), a knot itself, both ends, outside [0, 1], NaN, and out
        // of order; odd lengths leave a tail of single points.
        let mut u: Vec<f64> = (0..=1001).map(|i| i as f64 / 1001.0).collect();
        u.extend([0.125, 0.125, 0.125, 0.125, 1.0, 1.0, 1.0, 1.0, -0.5, 2.0]);
        u.extend([0.3, 0.9, 0.1, 0.5, f64::NAN, 0.2, 0.2, 0.2, 0.2, 0.7, 0.71]);
        // Groups that reach an interior knot of 12 points (2 / 9) exactly.
        let knot = 2.0 / 9.0;
        u.extend([knot - 1e-12, knot, knot, knot, knot - 1e-12, knot - 1e-13]);
        for control in [&c[..], &c[..4], &c[..3]] {
            let s = BSpline::new(control);
            for len in [u.len(), 3, 1, 0] {
                let mut got = vec![None; len];
                s.each_point(&u[..len], |i, p| got[i] = Some(p.map(f64::to_bits)));
                for (i, g) in got.iter().enumerate() {
                    let want = s.point(u[i]).map(f64::to_bits);
                    assert_eq!(*g, Some(want), "u {} of {len}", u[i]);
                }
            }
        }
    }

    #[test]
    fn table_matches_de_boor() {
        let c = polygon();
        let s = BSpline::new(&c);
        let table = SampleTable::new(c.len(), 100);
        for (i, u) in params(100).enumerate() {
            let p = table.point(i, &arr(&c));
            let q = s.point(u);
            assert!((Vector3::from(p) - q).norm() < 1e-10, "sample {i}");
        }
    }

    #[test]
    fn c2_continuous_at_interior_knots() {
        let c = polygon();
        let s = BSpline::new(&c);
        let d1 = s.derivative_curve();
        let d2 = d1.derivative_curve();
        let interior = c.len() - 4;
        for i in 1..=interior {
            let u = i as f64 / (interior + 1) as f64;
            let e = 1e-9;
            assert!((s.point(u - e) - s.point(u + e)).norm() < 1e-6);
            assert!((d1.point(u - e) - d1.point(u + e)).norm() < 1e-5);
            assert!(
                (d2.point(u - e) - d2.point(u + e)).norm() < 1e-3,
                "P'' jumps at knot {u}"
            );
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let s = BSpline::new(&polygon());
        for u in [0.1, 0.37, 0.5, 0.81] {
            let h = 1e-6;
            let fd = (s.point(u + h) - s.point(u - h)) / (2.0 * h);
            assert!((fd - s.derivative(u)).norm() < 1e-4 * fd.norm().max(1.0));
        }
    }

    #[test]
    fn points_at_once_equal_point_by_point_to_the_bit() {
        for n_ctrl in [2, 3, 4, 5, 12] {
            let c = arr(&polygon()[..n_ctrl]);
            for m in [1, 2, 7, 100, 128] {
                let table = SampleTable::new(n_ctrl, m);
                let mut out = vec![vec![f64::NAN; m]; 3];
                let [x, y, z] = &mut out[..] else {
                    unreachable!()
                };
                table.points(&c, [x, y, z]);
                for (i, p) in (0..m).map(|i| table.point(i, &c)).enumerate() {
                    for (axis, v) in out.iter().zip(p) {
                        assert_eq!(axis[i].to_bits(), v.to_bits(), "n {n_ctrl} m {m} i {i}");
                    }
                }
            }
        }
    }

    #[test]
    fn inside_convex_hull_of_active_points() {
        // Cheap necessary check: each sample lies in the bounding box of its
        // (degree + 1) active control points.
        let c = polygon();
        let table = SampleTable::new(c.len(), 100);
        for i in 0..100 {
            let p = table.point(i, &arr(&c));
            let lo = table.first[i];
            let w = table.weights(i);
            assert!(w.iter().all(|x| *x >= -1e-12) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            for axis in 0..3 {
                let vals = (lo..=lo + 3).map(|j| c[j][axis]);
                let (mn, mx) = vals.fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
                assert!(p[axis] >= mn - 1e-9 && p[axis] <= mx + 1e-9);
            }
        }
    }

    #[test]
    fn straight_line_has_zero_curvature() {
        let line: Vec<_> = (0..6)
            .map(|i| Vector3::new(i as f64, 2.0 * i as f64, 0.0))
            .collect();
        assert!(BSpline::new(&line)
            .curvatures(50)
            .iter()
            .all(|k| k.abs() < 1e-9));
    }
}

/// The pieces of a clamped uniform spline over `n_ctrl` control points as
/// cubic polynomials: on each non-empty knot span, the curve is
/// `c0 + c1 t + c2 t^2 + c3 t^3` for the span's local parameter t in
/// [0, 1], with each `c` a fixed combination of four consecutive control
/// points. Sampling a span at any density is then a few multiply-adds per
/// point, and [`cubic_speed_bound`] bounds the curve's speed on the span,
/// so an arc-length spacing can be guaranteed without searching.
#[derive(Debug, Clone)]
pub struct SpanPolynomials {
    /// Per span: the first of its control points and the 4 x 4 matrix
    /// `m[p][j]` such that `c_p = sum_j m[p][j] * P[first + j]`.
    spans: Vec<(usize, [[f64; 4]; 4])>,
}

impl SpanPolynomials {
    /// The spans of the spline [`BSpline::new`] builds over `n_ctrl` (at
    /// least 2) control points, in order from the start.
    pub fn new(n_ctrl: usize) -> SpanPolynomials {
        let degree = 3.min(n_ctrl - 1);
        let knots = clamped_uniform_knots(n_ctrl, degree);
        let mut spans = Vec::new();
        for k in degree..n_ctrl {
            let (lo, hi) = (knots[k], knots[k + 1]);
            if hi <= lo {
                continue;
            }
            let first = k - degree;
            // Basis weights of the span's control points at t = 0, 1/3, 2/3, 1,
            // then the cubic through them (exact: each weight is a
            // polynomial of degree <= 3 in t).
            let ts = [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0];
            let mut m = [[0.0; 4]; 4];
            for j in 0..=degree {
                let mut unit = vec![Vector3::zeros(); n_ctrl];
                unit[first + j] = Vector3::new(1.0, 0.0, 0.0);
                let w: [f64; 4] = ts.map(|t| {
                    let u = lo + t * (hi - lo);
                    let k = span(degree, &knots, n_ctrl, u).min(k);
                    de_boor_any(degree, &knots, &unit, k, u).x
                });
                let c = cubic_through(w);
                for p in 0..4 {
                    m[p][j] = c[p];
                }
            }
            spans.push((first, m));
        }
        SpanPolynomials { spans }
    }

    /// Number of spans.
    pub fn len(&self) -> usize {
        self.spans.len()
    }

    /// True when there are no spans (never, for 2 or more control points).
    pub fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }

    /// The first control point of span `s` and the weights of its four
    /// control points at local parameter t (zero past the degree).
    pub fn weights(&self, s: usize, t: f64) -> (usize, [f64; 4]) {
        let (first, m) = &self.spans[s];
        let w = std::array::from_fn(|j| m[0][j] + t * (m[1][j] + t * (m[2][j] + t * m[3][j])));
        (*first, w)
    }

    /// Coefficients [c0, c1, c2, c3] of span `s` over the control polygon
    /// `poly` (as many points as the table was built for).
    #[inline(always)]
    pub fn coefficients(&self, s: usize, poly: &[[f64; 3]]) -> [[f64; 3]; 4] {
        let (first, m) = &self.spans[s];
        let mut c = [[0.0; 3]; 4];
        for (p, row) in m.iter().enumerate() {
            for (j, w) in row.iter().enumerate() {
                if let Some(q) = poly.get(first + j) {
                    for a in 0..3 {
                        c[p][a] += w * q[a];
                    }
                }
            }
        }
        c
    }
}

/// The cubic's coefficients through values at t = 0, 1/3, 2/3, 1.
fn cubic_through([y0, y1, y2, y3]: [f64; 4]) -> [f64; 4] {
    // Newton's divided differences on the equally spaced nodes, expanded.
    let c0 = y0;
    let c1 = (-11.0 * y0 + 18.0 * y1 - 9.0 * y2 + 2.0 * y3) / 2.0;
    let c2 = 9.0 * (2.0 * y0 - 5.0 * y1 + 4.0 * y2 - y3) / 2.0;
    let c3 = 27.0 * (-y0 + 3.0 * y1 - 3.0 * y2 + y3) / 6.0;
    [c0, c1, c2, c3]
}

/// A point of the cubic with coefficients `c` at t.
#[inline(always)]
pub(crate) fn cubic_point(c: &[[f64; 3]; 4], t: f64) -> [f64; 3] {
    std::array::from_fn(|a| c[0][a] + t * (c[1][a] + t * (c[2][a] + t * c[3][a])))
}

/// An upper bound of the speed `|dC/dt|` of the cubic over t in [0, 1]:
/// the derivative `c1 + 2 c2 t + 3 c3 t^2` is a quadratic Bézier curve with
/// control points `c1`, `c1 + c2` and `c1 + 2 c2 + 3 c3`, and a Bézier
/// curve stays within the convex hull of its control points, so no speed
/// exceeds the longest of the three.
#[inline]
pub(crate) fn cubic_speed_bound(c: &[[f64; 3]; 4]) -> f64 {
    let d0 = c[1];
    let d1: [f64; 3] = std::array::from_fn(|a| c[1][a] + c[2][a]);
    let d2: [f64; 3] = std::array::from_fn(|a| c[1][a] + 2.0 * c[2][a] + 3.0 * c[3][a]);
    let n2 = |v: [f64; 3]| v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
    n2(d0).max(n2(d1)).max(n2(d2)).sqrt()
}

#[cfg(test)]
mod span_tests {
    use super::*;

    #[test]
    fn span_polynomials_give_de_boor_points() {
        for n in [3usize, 4, 5, 12] {
            let ctrl: Vec<Vector3<f64>> = (0..n)
                .map(|i| {
                    let f = i as f64;
                    Vector3::new(f * 7.0, (f * 1.3).sin() * 20.0, 10.0 + f * f)
                })
                .collect();
            let poly: Vec<[f64; 3]> = ctrl.iter().map(|v| [v.x, v.y, v.z]).collect();
            let spline = BSpline::new(&ctrl);
            let table = SpanPolynomials::new(n);
            let spans = table.len() as f64;
            for s in 0..table.len() {
                let c = table.coefficients(s, &poly);
                for t in [0.0, 0.25, 0.5, 0.9, 1.0] {
                    let u = (s as f64 + t) / spans;
                    let want = spline.point(u);
                    let got = cubic_point(&c, t);
                    for a in 0..3 {
                        assert!((got[a] - want[a]).abs() < 1e-9, "n {n} span {s} t {t}");
                    }
                }
                // The speed bound holds (checked against central differences).
                let bound = cubic_speed_bound(&c);
                for k in 0..=100 {
                    let t = k as f64 / 100.0;
                    let h = 1e-6;
                    let (a, b) = (cubic_point(&c, t - h), cubic_point(&c, t + h));
                    let v = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2))
                        .sqrt()
                        / (2.0 * h);
                    assert!(
                        v <= bound * (1.0 + 1e-6) + 1e-9,
                        "speed {v} above bound {bound}"
                    );
                }
            }
        }
    }
}
