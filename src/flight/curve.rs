//! The continuous curve: samples no more than a given arc length apart, and
//! verdicts on the whole curve rather than on a fixed set of parameters.
//!
//! Each knot span is a cubic (see [`SpanPolynomials`]) whose speed is
//! bounded by [`cubic_speed_bound`]; sampling a span at `ceil(bound /
//! spacing)` equal steps of its parameter therefore leaves no stretch of
//! curve longer than `spacing` between two samples, whatever the control
//! points. Cylinders are judged on the chords between samples exactly
//! (the chord's horizontal interval inside the disc), so a curve cannot
//! clip a cylinder's edge between two samples unseen.

use crate::path::bspline::{cubic_point, cubic_speed_bound, SpanPolynomials};
use crate::terrain::{Cylinder, Surface};

/// Most samples one curve is cut into; a curve longer than this many
/// spacings is sampled more coarsely (only absurd candidates reach it).
pub(crate) const MAX_SAMPLES: usize = 1 << 16;

/// Samples of the curve over `poly` no more than `spacing` metres of arc
/// apart, appended to `xs`, `ys`, `zs` (cleared first). Start and goal are
/// the first and last samples.
pub(crate) fn sample_into(
    spans: &SpanPolynomials,
    poly: &[[f64; 3]],
    spacing: f64,
    out: [&mut Vec<f64>; 3],
) {
    let [xs, ys, zs] = out;
    xs.clear();
    ys.clear();
    zs.clear();
    let mut coeffs = Vec::with_capacity(spans.len());
    let mut total = 0usize;
    for s in 0..spans.len() {
        let c = spans.coefficients(s, poly);
        let n = (cubic_speed_bound(&c) / spacing).ceil();
        let n = if n.is_finite() {
            n.max(1.0) as usize
        } else {
            1
        };
        total = total.saturating_add(n);
        coeffs.push((c, n));
    }
    let scale = if total > MAX_SAMPLES {
        MAX_SAMPLES as f64 / total as f64
    } else {
        1.0
    };
    let push = |p: [f64; 3], xs: &mut Vec<f64>, ys: &mut Vec<f64>, zs: &mut Vec<f64>| {
        xs.push(p[0]);
        ys.push(p[1]);
        zs.push(p[2]);
    };
    push(poly[0], xs, ys, zs);
    for (c, n) in &coeffs {
        let n = ((*n as f64 * scale).ceil() as usize).max(1);
        let dt = 1.0 / n as f64;
        for k in 1..=n {
            push(cubic_point(c, k as f64 * dt), xs, ys, zs);
        }
    }
    // The last sample is the goal to the bit.
    if let Some(last) = poly.last() {
        let i = xs.len() - 1;
        xs[i] = last[0];
        ys[i] = last[1];
        zs[i] = last[2];
    }
}

/// Points of the curve over `poly`, `spacing` metres of arc apart or less.
pub fn sample(poly: &[[f64; 3]], spacing: f64) -> Vec<[f64; 3]> {
    let spans = SpanPolynomials::new(poly.len());
    let (mut xs, mut ys, mut zs) = (Vec::new(), Vec::new(), Vec::new());
    sample_into(&spans, poly, spacing, [&mut xs, &mut ys, &mut zs]);
    (0..xs.len()).map(|i| [xs[i], ys[i], zs[i]]).collect()
}

/// The clearance a curve of length `length` must keep at arc position `s`
/// (metres): `h_safe + buffer`, except near an endpoint that sits lower.
/// Within `h_safe` metres of arc of such an endpoint the curve must keep
/// the endpoint's own clearance (plus up to `buffer`, gained one metre
/// per metre from the endpoint); beyond that the requirement ramps up by
/// one metre per metre of arc to `h_safe + buffer`. `start_clear` and
/// `goal_clear` are the endpoints' own heights above terrain and
/// obstacles. The verdicts use `buffer = 0`.
#[inline]
pub fn required(
    s: f64,
    length: f64,
    h_safe: f64,
    buffer: f64,
    start_clear: f64,
    goal_clear: f64,
) -> f64 {
    let near = |own: f64, d: f64| own.max(0.0) + d.clamp(0.0, buffer) + (d - h_safe).max(0.0);
    (h_safe + buffer)
        .min(near(start_clear, s))
        .min(near(goal_clear, length - s))
}

/// Verdicts of a whole curve against a terrain and obstacle cylinders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurveVerdict {
    /// Arc length, metres.
    pub length_m: f64,
    /// Least height above the terrain, or above the top of a cylinder
    /// the curve passes over or through, strictly between start and goal,
    /// metres.
    pub min_clearance_m: f64,
    /// Where that least clearance is, metres (local map frame).
    pub min_clearance_at: [f64; 3],
    /// Largest shortfall below the required clearance (see [`required`]),
    /// metres; zero when the curve keeps it everywhere.
    pub worst_shortfall_m: f64,
    /// The curve never goes below the terrain or through a cylinder.
    pub collision_free: bool,
    /// The curve keeps the required clearance everywhere.
    pub margin_ok: bool,
    /// Samples judged.
    pub samples: usize,
}

/// Judge the curve over `poly` every `spacing` metres of arc (terrain) and
/// on every chord between those samples exactly (cylinders). The endpoints
/// set their own clearance allowance (see [`required`]) and are not judged
/// themselves.
pub fn judge(
    poly: &[[f64; 3]],
    surface: &dyn Surface,
    cylinders: &[Cylinder],
    h_safe: f64,
    spacing: f64,
) -> CurveVerdict {
    let pts = sample(poly, spacing);
    let ceiling = |p: [f64; 3]| p[2] - surface.height(p[0], p[1]);
    let n = pts.len();
    let start_clear = ceiling(pts[0]);
    let goal_clear = ceiling(pts[n - 1]);
    let mut arc = Vec::with_capacity(n);
    let mut s = 0.0;
    arc.push(0.0);
    for w in pts.windows(2) {
        s += dist(w[0], w[1]);
        arc.push(s);
    }
    let length = s;
    let mut v = CurveVerdict {
        length_m: length,
        min_clearance_m: f64::INFINITY,
        min_clearance_at: pts[n / 2],
        worst_shortfall_m: 0.0,
        collision_free: true,
        margin_ok: true,
        samples: n,
    };
    let note = |clear: f64, at: [f64; 3], s: f64, v: &mut CurveVerdict| {
        // NaN never passes.
        if clear.is_nan() || clear < 0.0 {
            v.collision_free = false;
        }
        let need = required(s, length, h_safe, 0.0, start_clear, goal_clear);
        let short = need - clear;
        if short.is_nan() || short > 1e-9 {
            v.margin_ok = false;
            v.worst_shortfall_m =
                v.worst_shortfall_m
                    .max(if short.is_nan() { f64::INFINITY } else { short });
        }
        if clear.is_nan() || clear < v.min_clearance_m {
            v.min_clearance_m = clear;
            v.min_clearance_at = at;
        }
    };
    for i in 1..n.saturating_sub(1) {
        note(ceiling(pts[i]), pts[i], arc[i], &mut v);
    }
    for i in 0..n.saturating_sub(1) {
        for c in cylinders {
            if let Some((clear, at)) =
                crate::terrain::obstacles::chord_over_top(pts[i], pts[i + 1], c)
            {
                let s = arc[i] + dist(pts[i], at);
                note(clear, at, s, &mut v);
            }
        }
    }
    if n <= 2 && v.min_clearance_m.is_infinite() {
        v.min_clearance_m = start_clear.min(goal_clear);
    }
    v
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Flat(f64);
    impl Surface for Flat {
        fn height(&self, _x: f64, _y: f64) -> f64 {
            self.0
        }
    }

    /// A narrow ridge: zero except within 0.3 m of x = 50, where it is 30 m.
    struct Ridge;
    impl Surface for Ridge {
        fn height(&self, x: f64, _y: f64) -> f64 {
            if (x - 50.0).abs() < 0.3 {
                30.0
            } else {
                0.0
            }
        }
    }

    fn line(z: f64) -> Vec<[f64; 3]> {
        (0..6).map(|i| [i as f64 * 20.0, 0.0, z]).collect()
    }

    #[test]
    fn samples_are_no_farther_apart_than_the_spacing() {
        let poly = vec![
            [0.0, 0.0, 10.0],
            [5.0, 40.0, 30.0],
            [6.0, -30.0, 12.0],
            [90.0, 3.0, 50.0],
            [100.0, 100.0, 10.0],
        ];
        let spans = SpanPolynomials::new(poly.len());
        for spacing in [0.25, 1.0, 3.0] {
            for s in 0..spans.len() {
                let c = spans.coefficients(s, &poly);
                let n = (cubic_speed_bound(&c) / spacing).ceil().max(1.0) as usize;
                // Arc length of each step, by 200 chords per step.
                for k in 0..n {
                    let mut arc = 0.0;
                    for j in 0..200 {
                        let t = |j: usize| (k as f64 + j as f64 / 200.0) / n as f64;
                        arc += dist(cubic_point(&c, t(j)), cubic_point(&c, t(j + 1)));
                    }
                    assert!(
                        arc <= spacing + 1e-9,
                        "stretch of {arc} m at spacing {spacing}"
                    );
                }
            }
            let pts = sample(&poly, spacing);
            assert!(pts.windows(2).all(|w| dist(w[0], w[1]) <= spacing + 1e-9));
            assert_eq!(pts[0], poly[0]);
            assert_eq!(*pts.last().unwrap(), poly[4]);
        }
    }

    #[test]
    fn a_dip_between_paper_samples_is_caught() {
        // Straight line at 12 m over flat ground at 0 with h_safe 10 keeps
        // the margin; a ridge 0.6 m wide between two of 100 u-uniform
        // samples (1 m apart) is caught by the continuous verdict.
        let poly = line(12.0);
        let ok = judge(&poly, &Flat(0.0), &[], 10.0, 0.1);
        assert!(ok.collision_free && ok.margin_ok);
        assert!((ok.min_clearance_m - 12.0).abs() < 1e-9);
        let paper_samples: Vec<[f64; 3]> = crate::path::bspline::params(100)
            .map(|u| {
                let s = crate::path::BSpline::new(
                    &poly
                        .iter()
                        .map(|p| nalgebra::Vector3::from(*p))
                        .collect::<Vec<_>>(),
                );
                let p = s.point(u);
                [p.x, p.y, p.z]
            })
            .collect();
        // None of the 100 samples sees the ridge...
        assert!(paper_samples
            .iter()
            .all(|p| Ridge.height(p[0], p[1]) == 0.0));
        // ...the curve does.
        let hit = judge(&poly, &Ridge, &[], 10.0, 0.1);
        assert!(!hit.collision_free);
        assert!(!hit.margin_ok);
        assert!((hit.min_clearance_m + 18.0).abs() < 1e-9);
    }

    #[test]
    fn a_cylinder_edge_clipped_between_samples_is_caught() {
        // The chord from (0,0) to (100,0) passes 0.05 m inside a cylinder of
        // radius 2 centred 1.95 m off the line; samples every 3 m straddle it.
        let c = Cylinder {
            x: 50.5,
            y: 1.95,
            radius: 2.0,
            height: 40.0,
        };
        let v = judge(&line(12.0), &Flat(0.0), &[c], 10.0, 3.0);
        assert!(!v.collision_free);
        assert!((v.min_clearance_m + 28.0).abs() < 1e-9);
        let miss = Cylinder { y: 2.05, ..c };
        let v = judge(&line(12.0), &Flat(0.0), &[miss], 10.0, 3.0);
        assert!(v.collision_free && v.margin_ok);
    }

    #[test]
    fn endpoints_hold_the_curve_to_their_own_clearance() {
        // Start and goal 2 m above flat ground, the middle at 12 m: the
        // ramp from 2 m at one metre per metre is kept.
        let poly = vec![
            [0.0, 0.0, 2.0],
            [0.0, 0.0, 12.0],
            [50.0, 0.0, 12.0],
            [100.0, 0.0, 12.0],
            [100.0, 0.0, 2.0],
        ];
        let v = judge(&poly, &Flat(0.0), &[], 10.0, 0.1);
        assert!(v.margin_ok, "{v:?}");
        // A curve that stays at 2 m does not.
        let low = judge(&line(2.0), &Flat(0.0), &[], 10.0, 0.1);
        assert!(!low.margin_ok);
        assert!(low.collision_free);
    }
}
