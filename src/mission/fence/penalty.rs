//! The fence term the fitness consults: a penalty on every piece of the
//! sampled curve that comes closer to a fence line than the margin.
//!
//! The penalty is taken over the straight segments between consecutive
//! samples, judged exactly against every zone (not at the samples only),
//! so a curve that threads between two samples through a zone still pays.
//! Like the map boundary of Eq. 10 it is a step plus a square of the
//! depth, so that the optimizer is drawn out of a zone, not only told it
//! is in one. Both are ten or more times the terrain terms' weights: a
//! path can climb out of a terrain penalty but never over a fence, so a
//! fence must outweigh every other term (with the terrain terms' weights,
//! some paper plans with a no-fly circle still cut into it; the plans of
//! tests/fence_plan.rs, with these weights, do not).
//!
//! Each polygon zone has an [`EdgeGrid`]: a chord is tested against the
//! edges near it only, and one far from every line on the right side is
//! told in a few cell look-ups. [`FencePenalty::chords`] tests a run of
//! chords against each zone by the run's box first. The penalty is the
//! same, to the bit, as judging every chord against every edge (tested
//! below).

use crate::mission::fence::{Fence, Nearest, Shape, Side, Zone};
use crate::util::plane::edge_grid::EdgeGrid;
use crate::util::plane::P2;

/// Step added for a segment closer to a fence line than the margin: ten
/// times a sample outside the map (Eq. 10's boundary penalty).
const P_FENCE: f64 = 100_000.0;
/// Weight of the squared shortfall below the margin, per metre squared
/// (twenty times Eq. 4's).
const W_FENCE: f64 = 10_000.0;

/// How far beyond the margin a zone must surely be to be passed over
/// without its exact clearance, metres: far more than rounding.
const MARGIN_SLACK_M: f64 = 1e-3;

/// Chords tested against a zone's box at once by [`FencePenalty::chords`]:
/// the flight objective's samples are a metre or so apart, and a run of
/// 16 is a box a zone's reach seldom meets.
const CHORD_RUN: usize = 16;

/// The fence as the fitness sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct FencePenalty {
    fence: Fence,
    /// Margin the curve keeps, metres: the fence's margin plus what the
    /// mission's straight legs may stray from the curve.
    margin: f64,
    /// The grid of each polygon zone, in the order of [`Fence::zones`].
    grids: Vec<Option<EdgeGrid>>,
}

impl FencePenalty {
    /// The penalty for `fence`, keeping the curve `margin_m` metres (at
    /// least the fence's own margin) from every line.
    pub fn new(fence: Fence, margin_m: f64) -> FencePenalty {
        let margin = margin_m.max(fence.margin_m);
        // Beyond the margin by a millimetre: far more than rounding, so a
        // chord the grid passes clears the margin however it is computed.
        let reach = margin + MARGIN_SLACK_M;
        let grids = fence
            .zones()
            .map(|(z, _)| match &z.shape {
                Shape::Polygon(v) => Some(EdgeGrid::new(v, reach)),
                Shape::Circle { .. } => None,
            })
            .collect();
        FencePenalty {
            fence,
            margin,
            grids,
        }
    }

    /// The margin the curve keeps, metres.
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// The fence.
    pub fn fence(&self) -> &Fence {
        &self.fence
    }

    /// Penalty of the segment from `a` to `b` (map metres): zero when it
    /// keeps the margin from every zone.
    pub(crate) fn segment(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        self.penalty(self.nearest(a, b).map_or(f64::INFINITY, |n| n.clearance))
    }

    /// The penalty of a least clearance `least`, metres.
    fn penalty(&self, least: f64) -> f64 {
        if least < self.margin {
            let short = self.margin - least;
            P_FENCE + W_FENCE * short * short
        } else {
            0.0
        }
    }

    /// The zone nearest to being broken by the segment a-b, its side and
    /// its clearance, metres, as [`Fence::segment_clearance`] has them
    /// where the clearance is below the margin; zones that surely clear
    /// the margin are passed over, so a clearance of at least the margin
    /// may be some other zone's, or `None`.
    pub fn nearest(&self, a: [f64; 2], b: [f64; 2]) -> Option<Nearest<'_>> {
        let mut least: Option<Nearest<'_>> = None;
        let mut clearance = f64::INFINITY;
        for ((zone, side), grid) in self.fence.zones().zip(&self.grids) {
            let Some(c) = self.zone_clearance(zone, side, grid.as_ref(), a, b) else {
                continue;
            };
            if c.total_cmp(&clearance).is_lt() {
                clearance = c;
                least = Some(Nearest {
                    zone,
                    side,
                    clearance,
                });
            }
        }
        least
    }

    /// The clearance of a-b from one zone, or `None` when it surely clears
    /// the margin (a zone the grid passes, a circle far off). Where the
    /// clearance is below the margin it is the shape's own, to the bit.
    #[inline]
    fn zone_clearance(
        &self,
        zone: &Zone,
        side: Side,
        grid: Option<&EdgeGrid>,
        a: P2,
        b: P2,
    ) -> Option<f64> {
        Some(match (&zone.shape, grid) {
            (Shape::Polygon(v), Some(g)) => {
                let inside = side == Side::Inside;
                if g.clear_of(a, b, inside) {
                    return None;
                }
                if inside {
                    inside_clearance(g, v, a, b)
                } else {
                    outside_clearance(g, v, a, b)
                }
            }
            (Shape::Circle { centre, radius }, _)
                if side == Side::Outside && circle_clear(*centre, *radius + self.margin, a, b) =>
            {
                return None
            }
            (shape, _) => match side {
                Side::Inside => shape.inside_clearance(a, b),
                Side::Outside => shape.outside_clearance(a, b),
            },
        })
    }

    /// Whether every segment within the box lo..hi surely clears the
    /// margin from the zone (false: it cannot tell at once).
    #[inline]
    fn box_clear(&self, zone: &Zone, side: Side, grid: Option<&EdgeGrid>, lo: P2, hi: P2) -> bool {
        match (&zone.shape, grid) {
            // The grid looks only at the cells of the segment's box.
            (Shape::Polygon(_), Some(g)) => g.clear_of(lo, hi, side == Side::Inside),
            (Shape::Polygon(_), None) => false,
            (Shape::Circle { centre, radius }, _) => {
                let [cx, cy] = *centre;
                match side {
                    Side::Outside => {
                        // The box's nearest point to the centre.
                        let ex = (lo[0] - cx).max(cx - hi[0]).max(0.0);
                        let ey = (lo[1] - cy).max(cy - hi[1]).max(0.0);
                        let r = *radius + self.margin + MARGIN_SLACK_M;
                        ex * ex + ey * ey > r * r
                    }
                    Side::Inside => {
                        // The box's farthest corner from the centre.
                        let fx = (cx - lo[0]).abs().max((hi[0] - cx).abs());
                        let fy = (cy - lo[1]).abs().max((hi[1] - cy).abs());
                        let r = *radius - self.margin - MARGIN_SLACK_M;
                        r > 0.0 && fx * fx + fy * fy < r * r
                    }
                }
            }
        }
    }

    /// The sum of [`FencePenalty::segment`] over the chords between
    /// consecutive samples (`xs`, `ys`: map metres, equally long, finite),
    /// added in chord order, to the bit. Runs of [`CHORD_RUN`] chords are
    /// tested against each zone by their bounding box first, so a run far
    /// from a zone costs one test, not one per chord; a zone a run's box
    /// clears adds nothing to any of its chords. Allocates nothing.
    pub(crate) fn chords(&self, xs: &[f64], ys: &[f64]) -> f64 {
        let m = xs.len().min(ys.len());
        let mut total = 0.0;
        let mut from = 0;
        while from + 1 < m {
            let to = (from + CHORD_RUN).min(m - 1);
            let (mut lo, mut hi) = ([xs[from], ys[from]], [xs[from], ys[from]]);
            for k in from + 1..=to {
                lo = [lo[0].min(xs[k]), lo[1].min(ys[k])];
                hi = [hi[0].max(xs[k]), hi[1].max(ys[k])];
            }
            let mut least = [f64::INFINITY; CHORD_RUN];
            let mut near = false;
            for ((zone, side), grid) in self.fence.zones().zip(&self.grids) {
                let grid = grid.as_ref();
                if self.box_clear(zone, side, grid, lo, hi) {
                    continue;
                }
                near = true;
                for (k, l) in (from..to).zip(&mut least) {
                    let (a, b) = ([xs[k], ys[k]], [xs[k + 1], ys[k + 1]]);
                    if let Some(c) = self.zone_clearance(zone, side, grid, a, b) {
                        if c.total_cmp(l).is_lt() {
                            *l = c;
                        }
                    }
                }
            }
            if near {
                for &l in &least[..to - from] {
                    total += self.penalty(l);
                }
            }
            from = to;
        }
        total
    }

    /// Add to `pen[i]` the penalty of the segment from sample i - 1 to
    /// sample i (sample 0 alone for i = 0). `xs`, `ys`: the samples' map
    /// coordinates, metres, as long as `pen`.
    pub(crate) fn add_to(&self, [xs, ys]: [&[f64]; 2], pen: &mut [f64]) {
        for i in 0..pen.len().min(xs.len()).min(ys.len()) {
            let j = i.saturating_sub(1);
            pen[i] += self.segment([xs[j], ys[j]], [xs[i], ys[i]]);
        }
    }
}

/// Whether the segment a-b surely stays more than `r` (the radius plus
/// the margin) and a millimetre from the centre `c`: its nearest point's
/// squared distance, without the square root the exact clearance takes.
fn circle_clear(c: P2, r: f64, a: P2, b: P2) -> bool {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ac = [c[0] - a[0], c[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ac[0] * ab[0] + ac[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [ac[0] - ab[0] * t, ac[1] - ab[1] * t];
    d[0] * d[0] + d[1] * d[1] > (r + MARGIN_SLACK_M) * (r + MARGIN_SLACK_M)
}

/// [`Shape::inside_clearance`] of a polygon through its grid: the same
/// value where it is below the grid's reach.
fn inside_clearance(g: &EdgeGrid, v: &[P2], a: P2, b: P2) -> f64 {
    if !(g.point_in_polygon(v, a) && g.point_in_polygon(v, b)) {
        // An end outside: the farther one's depth, as the shape has it.
        let out = g.signed_distance(v, a).max(g.signed_distance(v, b));
        if out >= 0.0 {
            return -out;
        }
    }
    // Both ends inside (an end on the line gives 0 either way).
    if g.crosses(v, a, b) {
        0.0
    } else {
        g.segment_dist_below_reach(v, a, b)
    }
}

/// [`Shape::outside_clearance`] of a polygon through its grid: the same
/// value where it is below the grid's reach.
fn outside_clearance(g: &EdgeGrid, v: &[P2], a: P2, b: P2) -> f64 {
    if g.point_in_polygon(v, a) || g.point_in_polygon(v, b) {
        let deepest = g.signed_distance(v, a).min(g.signed_distance(v, b));
        if deepest <= 0.0 {
            return deepest;
        }
    }
    if g.crosses(v, a, b) {
        0.0
    } else {
        g.segment_dist_below_reach(v, a, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::fence::FenceConfig;

    #[test]
    fn a_segment_through_a_zone_pays_even_with_its_ends_outside() {
        let cfg: FenceConfig =
            toml::from_str("[[no_fly]]\ncircle = { center = [50.0, 50.0], radius = 5.0 }").unwrap();
        let p = FencePenalty::new(cfg.fence([100.0, 100.0], 100.0).unwrap(), 2.5);
        assert_eq!(p.margin(), 2.5);
        let xs = [40.0, 60.0, 60.0];
        let ys = [50.0, 50.0, 80.0];
        let mut pen = [0.0; 3];
        p.add_to([&xs, &ys], &mut pen);
        assert_eq!(pen[0], 0.0);
        assert!(pen[1] >= P_FENCE + W_FENCE * 7.5 * 7.5 - 1e-6, "{}", pen[1]);
        assert_eq!(pen[2], 0.0);
    }

    /// The penalty of judging every chord against every edge.
    fn every_edge(p: &FencePenalty, a: P2, b: P2) -> f64 {
        match p.fence.segment_clearance(a, b) {
            Some(n) if n.clearance < p.margin => {
                let short = p.margin - n.clearance;
                P_FENCE + W_FENCE * short * short
            }
            _ => 0.0,
        }
    }

    #[test]
    fn the_grids_change_no_penalty_to_the_bit() {
        let cfg: FenceConfig = toml::from_str(
            "[[no_fly]]\ncircle = { center = [50.0, 50.0], radius = 10.0 }\n\
             [[no_fly]]\npolygon = [[15,45],[85,45],[85,15],[78,15],[78,40],[22,40],[22,15],[15,15]]",
        )
        .unwrap();
        let p = FencePenalty::new(cfg.fence([100.0, 100.0], 100.0).unwrap(), 2.5);
        let mut s = 99u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut paid = 0;
        for _ in 0..20_000 {
            let a = [next() * 120.0 - 10.0, next() * 120.0 - 10.0];
            let b = [a[0] + next() * 4.0 - 2.0, a[1] + next() * 4.0 - 2.0];
            let want = every_edge(&p, a, b);
            assert_eq!(p.segment(a, b).to_bits(), want.to_bits(), "{a:?} {b:?}");
            paid += usize::from(want > 0.0);
        }
        assert!(paid > 1000, "{paid}");
    }

    #[test]
    fn runs_of_chords_pay_what_each_chord_pays_to_the_bit() {
        let zones = "[[no_fly]]\ncircle = { center = [50.0, 50.0], radius = 10.0 }\n\
             [[no_fly]]\npolygon = [[15,45],[85,45],[85,15],[78,15],[78,40],[22,40],[22,15],[15,15]]";
        let circle =
            format!("inclusion_circle = {{ center = [50.0, 50.0], radius = 48.0 }}\n{zones}");
        let mut s = 7u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut paid = 0;
        for text in [zones.to_string(), circle] {
            let cfg: FenceConfig = toml::from_str(&text).unwrap();
            let p = FencePenalty::new(cfg.fence([100.0, 100.0], 100.0).unwrap(), 2.5);
            for _ in 0..400 {
                // A wandering curve of 1 to 120 samples about a metre apart.
                let m = 1 + (next() * 120.0) as usize;
                let (mut x, mut y) = (next() * 110.0 - 5.0, next() * 110.0 - 5.0);
                let (mut xs, mut ys) = (Vec::new(), Vec::new());
                for _ in 0..m {
                    xs.push(x);
                    ys.push(y);
                    x += next() * 2.0 - 1.0;
                    y += next() * 2.0 - 1.0;
                }
                let mut want = 0.0;
                for k in 0..m.saturating_sub(1) {
                    want += p.segment([xs[k], ys[k]], [xs[k + 1], ys[k + 1]]);
                }
                assert_eq!(
                    p.chords(&xs, &ys).to_bits(),
                    want.to_bits(),
                    "{xs:?} {ys:?}"
                );
                paid += usize::from(want > 0.0);
            }
        }
        assert!(paid > 100, "{paid}");
    }
}
