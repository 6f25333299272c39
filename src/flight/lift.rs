//! Bringing an optimised curve to full clearance with the least change.
//!
//! The objective's penalties are soft, so an optimum may sit a little
//! below the required clearance where the terrain or an obstacle top is
//! steep. This step raises the free control points, never lowers them,
//! until the whole curve keeps the required clearance over the exact
//! terrain: each round finds the worst shortfall in each knot span and
//! raises that span's free control points by the least-squares change that
//! removes it (the change with the smallest sum of squares that lifts the
//! curve there by the shortfall, since the curve point is a fixed weighted
//! sum of them). Spans that share control points are not moved in the same
//! round. Raising a control point raises the curve wherever its weight is
//! non-zero and nowhere lowers it, so every round can only help the
//! clearance. Under an AGL ceiling, spans flying above it are lowered the
//! same way once they have no shortfall.

use super::curve;
use crate::path::bspline::{cubic_point, SpanPolynomials};
use crate::terrain::{Cylinder, Surface};
use rayon::prelude::*;

/// Arc spacing at which the lift looks for shortfalls, metres.
const LOOK_SPACING: f64 = 0.2;
/// Rounds before giving up.
const MAX_ROUNDS: usize = 400;
/// Overshoot per raise, metres: the raise clears the shortfall by this
/// much, so rounds do not creep towards it.
const OVERSHOOT: f64 = 0.02;
/// Largest raise of one control point in one round, metres.
const MAX_STEP: f64 = 10.0;
/// Cylinders are treated as this much wider (metres) while lifting, for
/// the rounding between the lift's chords and the verdict's.
const GRAZE: f64 = 0.01;

/// Least sum of squared free-point weights at a shortfall for the lift to
/// act on it.
const MIN_WEIGHT2: f64 = 0.01;

/// What the lift did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Lift {
    /// Largest raise of any control point, metres.
    pub max_raise_m: f64,
    /// Rounds used.
    pub rounds: usize,
    /// Whether the curve now keeps the required clearance everywhere the
    /// lift looked (false: a control point reached `z_max`, or the
    /// shortfall is where only fixed points have weight).
    pub cleared: bool,
}

/// Raise the free control points of `poly` (all but the first and last)
/// until the curve keeps `h_safe + buffer` metres above `surface` and
/// above the top of every cylinder it passes over, ramped near the
/// endpoints as [`curve::required`] does, without raising any point above
/// `z_max`.
///
/// With a finite `max_agl`, a span with no shortfall that flies higher
/// than `max_agl - buffer - BAND_MARGIN` above the terrain (obstacles do
/// not raise the ceiling) is lowered the same way; a span is never
/// lowered while it has a shortfall, so clearance always wins, and a band
/// the curve cannot keep leaves `cleared` false.
pub fn lift(
    poly: &mut [[f64; 3]],
    surface: &dyn Surface,
    cylinders: &[Cylinder],
    h_safe: f64,
    buffer: f64,
    z_max: f64,
    max_agl: f64,
) -> Lift {
    let ceiling = max_agl - buffer - super::BAND_MARGIN;
    let n = poly.len();
    let spans = SpanPolynomials::new(n);
    let clear_at = |p: [f64; 3]| p[2] - surface.height(p[0], p[1]);
    let start_clear = clear_at(poly[0]);
    let goal_clear = clear_at(poly[n - 1]);
    let original: Vec<f64> = poly.iter().map(|p| p[2]).collect();
    // The lift moves control points up and down only, so a span's samples
    // keep their horizontal positions from round to round as long as the
    // span is cut into the same number of steps: the ground and the
    // obstacle tops under them, the dear part of a round over a DEM, are
    // read once per span and step count and kept ([ground, top] per
    // sample, NaN at the curve's ends, which are not judged).
    let mut under: Vec<(usize, Vec<[f64; 2]>)> = vec![(0, Vec::new()); spans.len()];
    let mut out = Lift::default();
    for round in 0..MAX_ROUNDS {
        out.rounds = round;
        // Worst shortfall per span: (shortfall, span, t).
        let mut worst: Vec<(f64, usize, f64)> = Vec::new();
        let mut arc = 0.0;
        let mut prev = poly[0];
        let mut pieces = Vec::with_capacity(spans.len());
        let mut length = 0.0;
        for s in 0..spans.len() {
            let c = spans.coefficients(s, poly);
            let steps = (crate::path::bspline::cubic_speed_bound(&c) / LOOK_SPACING)
                .ceil()
                .clamp(1.0, 100_000.0) as usize;
            let mut p0 = cubic_point(&c, 0.0);
            for k in 1..=steps {
                let p1 = cubic_point(&c, k as f64 / steps as f64);
                length += dist(p0, p1);
                p0 = p1;
            }
            pieces.push((c, steps));
        }
        // The spans whose step count changed are read again, each on its
        // own, on the cores there are.
        let at_end =
            |s: usize, k: usize| (s == 0 && k == 0) || (s + 1 == pieces.len() && k == pieces[s].1);
        let read = |s: usize| -> Vec<[f64; 2]> {
            let (c, steps) = &pieces[s];
            let mut last = cubic_point(c, 0.0);
            (0..=*steps)
                .map(|k| {
                    let p = cubic_point(c, k as f64 / *steps as f64);
                    if at_end(s, k) {
                        last = p;
                        return [f64::NAN; 2];
                    }
                    let ground = surface.height(p[0], p[1]);
                    let mut top = ground;
                    // Cylinders on the chord from the last look sample, exactly.
                    for o in cylinders {
                        let wide = Cylinder {
                            radius: o.radius + GRAZE,
                            ..*o
                        };
                        if crate::terrain::obstacles::chord_inside(last, p, &wide).is_some() {
                            top = top.max(o.height);
                        }
                    }
                    last = p;
                    [ground, top]
                })
                .collect()
        };
        let stale: Vec<usize> = (0..pieces.len())
            .filter(|&s| under[s].0 != pieces[s].1)
            .collect();
        let fresh: Vec<Vec<[f64; 2]>> = stale.par_iter().map(|&s| read(s)).collect();
        for (s, r) in stale.into_iter().zip(fresh) {
            under[s] = (pieces[s].1, r);
        }
        for (s, (c, steps)) in pieces.iter().enumerate() {
            let mut w: Option<(f64, f64)> = None;
            let mut high: Option<(f64, f64)> = None;
            for (k, &[ground, top]) in under[s].1.iter().enumerate() {
                let t = k as f64 / *steps as f64;
                let p = cubic_point(c, t);
                arc += dist(prev, p);
                prev = p;
                if at_end(s, k) {
                    continue;
                }
                let over = p[2] - ground - ceiling;
                if over > 0.0 && high.is_none_or(|(wo, _)| over > wo) {
                    high = Some((over, t));
                }
                let need = curve::required(arc, length, h_safe, buffer, start_clear, goal_clear);
                let short = need - (p[2] - top);
                if short > 0.0 && w.is_none_or(|(ws, _)| short > ws) {
                    w = Some((short, t));
                }
            }
            // A negative entry asks for a lowering by its size.
            match (w, high) {
                (Some((short, t)), _) => worst.push((short, s, t)),
                (None, Some((over, t))) => worst.push((-over, s, t)),
                (None, None) => {}
            }
        }
        if worst.is_empty() {
            out.cleared = true;
            break;
        }
        // Largest change first, shortfalls before excesses of the same size.
        worst.sort_by(|a, b| b.0.abs().total_cmp(&a.0.abs()).then(b.0.total_cmp(&a.0)));
        let mut moved: Vec<usize> = Vec::new();
        let mut any = false;
        for (short, s, t) in worst {
            if moved.iter().any(|m| m.abs_diff(s) <= 3) {
                continue;
            }
            moved.push(s);
            let (first, w) = spans.weights(s, t);
            let free = |j: usize| first + j > 0 && first + j < n - 1;
            let norm: f64 = (0..4).filter(|&j| free(j)).map(|j| w[j] * w[j]).sum();
            if norm <= MIN_WEIGHT2 {
                // Only the fixed endpoints hold the curve here: lifting the
                // free points would move the rest of the curve far more
                // than this point.
                continue;
            }
            let need = short + OVERSHOOT.copysign(short);
            for j in (0..4).filter(|&j| free(j)) {
                let z = &mut poly[first + j][2];
                let step = (need * w[j] / norm).clamp(-MAX_STEP, MAX_STEP);
                let moved = (*z + step).min(z_max);
                if (moved - *z).abs() > 1e-12 {
                    any = true;
                }
                *z = moved;
            }
        }
        if !any {
            break;
        }
    }
    out.max_raise_m = poly
        .iter()
        .zip(&original)
        .map(|(p, z)| p[2] - z)
        .fold(0.0, f64::max);
    out
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A Gaussian hill 30 m high at x = 50.
    struct Hill;
    impl Surface for Hill {
        fn height(&self, x: f64, y: f64) -> f64 {
            30.0 * (-((x - 50.0) / 10.0).powi(2) - (y / 10.0).powi(2)).exp()
        }
    }

    #[test]
    fn a_curve_through_a_hill_is_raised_to_the_margin_and_no_more() {
        let mut poly: Vec<[f64; 3]> = (0..8)
            .map(|i| [i as f64 * 100.0 / 7.0, 0.0, 12.0])
            .collect();
        let before = poly.clone();
        let l = lift(&mut poly, &Hill, &[], 10.0, 0.0, 100.0, f64::INFINITY);
        assert!(l.cleared, "{l:?}");
        let v = curve::judge(&poly, &Hill, &[], 10.0, 0.05);
        assert!(v.margin_ok, "{v:?}");
        // Least change: the curve's lowest clearance over the hill is close
        // to the target, not far above it.
        assert!(v.min_clearance_m < 10.5, "{v:?}");
        // Never lowered, endpoints untouched.
        for (a, b) in poly.iter().zip(&before) {
            assert!(a[2] >= b[2]);
        }
        assert_eq!(poly[0], before[0]);
        assert_eq!(poly[7], before[7]);
    }

    #[test]
    fn the_ground_under_a_span_is_read_once_per_step_count() {
        // 600 m of curve of which only the first hundred cross the hill:
        // the lift needs several rounds there, and the spans it does not
        // move are not read again.
        struct Counting(std::sync::atomic::AtomicUsize);
        impl Surface for Counting {
            fn height(&self, x: f64, y: f64) -> f64 {
                self.0.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                Hill.height(x, y)
            }
        }
        let line = || -> Vec<[f64; 3]> {
            (0..43)
                .map(|i| [i as f64 * 600.0 / 42.0, 0.0, 12.0])
                .collect()
        };
        let mut poly = line();
        let counting = Counting(std::sync::atomic::AtomicUsize::new(0));
        let l = lift(&mut poly, &counting, &[], 10.0, 0.0, 100.0, f64::INFINITY);
        assert!(l.cleared && l.rounds >= 3, "{l:?}");
        // Without the memory every round reads every look sample.
        let samples = (600.0 / LOOK_SPACING) as usize;
        let reads = counting.0.into_inner();
        assert!(reads < samples * 3 / 2, "{reads} reads, {l:?}");
        // The same curve as the surface gives when read every time.
        let mut again = line();
        lift(&mut again, &Hill, &[], 10.0, 0.0, 100.0, f64::INFINITY);
        assert_eq!(poly, again);
    }

    #[test]
    fn a_curve_above_the_ceiling_comes_down_into_the_band() {
        // 60 m over the valley beside the hill, with a 40 m ceiling.
        let mut poly: Vec<[f64; 3]> = (0..10)
            .map(|i| {
                [
                    i as f64 * 200.0 / 9.0,
                    0.0,
                    if i == 0 || i == 9 { 25.0 } else { 60.0 },
                ]
            })
            .collect();
        let l = lift(&mut poly, &Hill, &[], 10.0, 0.5, 200.0, 40.0);
        assert!(l.cleared, "{l:?}");
        let spans = SpanPolynomials::new(poly.len());
        for s in 0..spans.len() {
            let c = spans.coefficients(s, &poly);
            for k in 0..=200 {
                let p = cubic_point(&c, k as f64 / 200.0);
                let agl = p[2] - Hill.height(p[0], p[1]);
                assert!(
                    agl <= 40.0 - 0.5 - crate::flight::BAND_MARGIN + 1e-6,
                    "{p:?}: {agl}"
                );
                assert!(
                    agl >= 10.0 - 1e-6 || s == 0 || s + 1 == spans.len(),
                    "{p:?}: {agl}"
                );
            }
        }
    }

    #[test]
    fn a_cylinder_top_is_cleared() {
        struct Flat;
        impl Surface for Flat {
            fn height(&self, _x: f64, _y: f64) -> f64 {
                0.0
            }
        }
        let c = Cylinder {
            x: 50.0,
            y: 0.0,
            radius: 4.0,
            height: 25.0,
        };
        let mut poly: Vec<[f64; 3]> = (0..8)
            .map(|i| [i as f64 * 100.0 / 7.0, 0.0, 12.0])
            .collect();
        let l = lift(&mut poly, &Flat, &[c], 10.0, 0.0, 100.0, f64::INFINITY);
        assert!(l.cleared);
        let v = curve::judge(&poly, &Flat, &[c], 10.0, 0.05);
        assert!(v.margin_ok && v.collision_free, "{v:?}");
    }

    #[test]
    fn the_ceiling_is_respected_and_reported() {
        let mut poly: Vec<[f64; 3]> = (0..8)
            .map(|i| [i as f64 * 100.0 / 7.0, 0.0, 12.0])
            .collect();
        let l = lift(&mut poly, &Hill, &[], 10.0, 0.0, 30.0, f64::INFINITY);
        assert!(!l.cleared);
        assert!(poly.iter().all(|p| p[2] <= 30.0));
    }
}
