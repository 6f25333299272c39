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

use super::fence::Fence;

/// Step added for a segment closer to a fence line than the margin: ten
/// times a sample outside the map (Eq. 10's boundary penalty).
const P_FENCE: f64 = 100_000.0;
/// Weight of the squared shortfall below the margin, per metre squared
/// (twenty times Eq. 4's).
const W_FENCE: f64 = 10_000.0;

/// The fence as the fitness sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct FencePenalty {
    fence: Fence,
    /// Margin the curve keeps, metres: the fence's margin plus what the
    /// mission's straight legs may stray from the curve.
    margin: f64,
}

impl FencePenalty {
    /// The penalty for `fence`, keeping the curve `margin_m` metres (at
    /// least the fence's own margin) from every line.
    pub fn new(fence: Fence, margin_m: f64) -> FencePenalty {
        let margin = margin_m.max(fence.margin_m);
        FencePenalty { fence, margin }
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
    pub fn segment(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        match self.fence.segment_clearance(a, b) {
            Some(n) if n.clearance < self.margin => {
                let short = self.margin - n.clearance;
                P_FENCE + W_FENCE * short * short
            }
            _ => 0.0,
        }
    }

    /// Add to `pen[i]` the penalty of the segment from sample i - 1 to
    /// sample i (sample 0 alone for i = 0). `xs`, `ys`: the samples' map
    /// coordinates, metres, as long as `pen`.
    pub fn add_to(&self, [xs, ys]: [&[f64]; 2], pen: &mut [f64]) {
        for i in 0..pen.len().min(xs.len()).min(ys.len()) {
            let j = i.saturating_sub(1);
            pen[i] += self.segment([xs[j], ys[j]], [xs[i], ys[i]]);
        }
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
}
