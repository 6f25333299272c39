//! The safety terms of the fitness for one sample (Eqs. 4-10: terrain
//! clearance, obstacle cylinders, map boundary) and their batched form
//! over runs of samples.
//!
//! The batched form adds each sample's obstacle penalties in obstacle
//! order, as the one-sample form does, and skips an obstacle only where
//! all its terms are exactly zero, so both give the same sums bit for bit.

use super::{FitnessParams, PathProblem};
use super::{P_BOUNDARY, W_COLLIDE, W_HIGH, W_LOW, W_MARGIN, W_NEAR, W_OVER};
use crate::terrain::{Cylinder, Surface};
use crate::util::fastmath::{at_least, at_most};
use std::hint::select_unpredictable;

/// Samples whose bounding box is checked against each obstacle's reach:
/// short runs cull more finely, long ones test each obstacle fewer times.
/// With [`RUN_GROUP`], the paper's 100 samples are one group.
const OBSTACLE_RUN: usize = 16;
/// Runs of samples each obstacle is checked against at once (at most 32,
/// the bits of the mask of runs it touches).
const RUN_GROUP: usize = 8;

impl<S: Surface> PathProblem<S> {
    /// Safety penalty of one sample: Eqs. 4-9 and the boundary penalty;
    /// the one-sample form the batched passes are tested against.
    #[cfg(test)]
    pub(crate) fn point_penalty(&self, p: [f64; 3]) -> f64 {
        let ground = self.surface.height(p[0], p[1]);
        self.add_obstacle_penalties(p, self.terrain_penalty(p, ground))
    }

    /// Eqs. 4-6 for a sample above ground at `ground` metres, plus the
    /// boundary penalty. Written without branches: which of Eqs. 4-6
    /// applies changes from sample to sample (branches would be
    /// mispredicted); at most one of `low` and `margin` is non-zero, and the
    /// zero terms leave the sum bit for bit what the branches give.
    #[inline(always)]
    pub(super) fn terrain_penalty(&self, [x, y, z]: [f64; 3], ground: f64) -> f64 {
        let hs = self.params.h_safe;
        let delta = z - ground;
        let low = at_least(hs - delta, 0.0);
        let margin = select_unpredictable(delta >= hs, at_least(1.2 * hs - delta, 0.0), 0.0);
        let excess = at_least(delta - 1.5 * hs, 0.0);
        let mut pen = W_LOW * low * low + W_MARGIN * margin * margin;
        pen += W_HIGH * excess * excess;
        let [sx, sy] = self.params.size;
        let inside = (x >= 0.0) & (x <= sx) & (y >= 0.0) & (y <= sy);
        pen += select_unpredictable(inside, 0.0, P_BOUNDARY);
        pen
    }

    /// `pen` plus Eqs. 7-9 for each obstacle in turn.
    #[cfg(test)]
    fn add_obstacle_penalties(&self, p: [f64; 3], pen: f64) -> f64 {
        self.obstacles
            .iter()
            .fold(pen, |sum, o| sum + self.obstacle_penalty(o, p))
    }

    /// Eqs. 7-9 added to `pen[i]` for every sample, as
    /// [`PathProblem::add_obstacle_penalties`] adds them, a run of samples
    /// at a time: an obstacle whose reach misses the run's bounding box
    /// is skipped (its terms are all zero there), and the rest run over
    /// the run's samples in a loop without branches, which vectorises.
    /// Each obstacle is tested against the boxes of up to [`RUN_GROUP`]
    /// runs at once (straight-line code over the runs, which vectorises,
    /// then a loop over the runs it touches). Each sample still takes the
    /// obstacles' penalties in obstacle order, so the sums are the same.
    ///
    /// The skip is exact in floating point: rounding is monotone, so no
    /// sample's squared distance is below the box's.
    #[inline(always)]
    pub(super) fn add_obstacle_runs(&self, [xs, ys, zs]: [&[f64]; 3], pen: &mut [f64]) {
        let group_len = RUN_GROUP * OBSTACLE_RUN;
        for start in (0..xs.len()).step_by(group_len) {
            let end = (start + group_len).min(xs.len());
            // Run r's box [x0, x1] x [y0, y1]; runs past the end stay empty.
            let mut boxes = [[0.0; RUN_GROUP]; 4];
            let mut valid = 0u32;
            for (r, run) in runs(end - start, OBSTACLE_RUN).enumerate() {
                let run = start + run.start..start + run.end;
                (boxes[0][r], boxes[1][r]) = extent(&xs[run.clone()]);
                (boxes[2][r], boxes[3][r]) = extent(&ys[run]);
                valid |= 1 << r;
            }
            let [x0, x1, y0, y1] = &boxes;
            for o in &self.obstacles {
                let mut touched = 0u32;
                for r in 0..RUN_GROUP {
                    let ex = at_least(at_least(x0[r] - o.x, o.x - x1[r]), 0.0);
                    let ey = at_least(at_least(y0[r] - o.y, o.y - y1[r]), 0.0);
                    // Not `<=`: a run with a NaN coordinate is not skipped,
                    // so its penalties are NaN, as the one-sample form's.
                    let beyond = ex * ex + ey * ey > o.reach2;
                    touched |= u32::from(!beyond) << r;
                }
                touched &= valid;
                while touched != 0 {
                    let from = start + OBSTACLE_RUN * touched.trailing_zeros() as usize;
                    touched &= touched - 1;
                    for i in from..(from + OBSTACLE_RUN).min(end) {
                        pen[i] += self.obstacle_penalty(o, [xs[i], ys[i], zs[i]]);
                    }
                }
            }
        }
    }

    /// Eqs. 7-9 for one obstacle (zero beyond its reach, radius + band).
    #[inline(always)]
    fn obstacle_penalty(&self, o: &Obstacle, [x, y, z]: [f64; 3]) -> f64 {
        let (dx, dy) = (x - o.x, y - o.y);
        let d2 = dx * dx + dy * dy;
        let d = d2.sqrt();
        // All three terms, then the one that applies, without branches:
        // which one applies (and whether any does) changes from sample to
        // sample on paths that cross obstacles, and mispredicted branches
        // cost more than the arithmetic.
        let collide = W_COLLIDE * (o.top - z) * (o.top - z);
        let s = 1.0 - d * o.per_radius;
        let over = W_OVER * s * s;
        let s = 1.0 - (d - o.radius) * self.per_band;
        let near = W_NEAR * s * s;
        let above = select_unpredictable(z < o.top, collide, over);
        let beside = select_unpredictable(self.params.band > 0.0, near, 0.0);
        let pen = select_unpredictable(d < o.radius, above, beside);
        select_unpredictable(d2 > o.reach2, 0.0, pen)
    }
}

/// A cylinder with what Eqs. 7-9 need of it worked out once (products by
/// reciprocals instead of divisions on the hot path).
#[derive(Debug, Clone, Copy)]
pub(super) struct Obstacle {
    x: f64,
    y: f64,
    radius: f64,
    per_radius: f64,
    /// Top plus h_safe, metres.
    top: f64,
    /// Squared reach, (radius + band)^2.
    reach2: f64,
}

impl Obstacle {
    pub(super) fn new(c: &Cylinder, params: &FitnessParams) -> Obstacle {
        let reach = c.radius + params.band;
        Obstacle {
            x: c.x,
            y: c.y,
            radius: c.radius,
            per_radius: 1.0 / c.radius,
            top: c.height + params.h_safe,
            reach2: reach * reach,
        }
    }
}

/// 0..len in consecutive runs of `size` (the last may be shorter).
#[inline(always)]
pub(super) fn runs(len: usize, size: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    (0..len)
        .step_by(size)
        .map(move |start| start..(start + size).min(len))
}

/// The least and the largest of `v` (not empty).
#[inline(always)]
fn extent(v: &[f64]) -> (f64, f64) {
    v.iter().fold((v[0], v[0]), |(lo, hi), &x| {
        (at_most(x, lo), at_least(x, hi))
    })
}
