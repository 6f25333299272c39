//! The staged evaluation of the fitness: passes over the m samples in the
//! caller's workspace, the early stop against a bound, and the AVX2 build.
//!
//! Guarantees: with an infinite bound the terms are exact; with a finite
//! bound, the fitness when it is below the bound, else a lower bound of it
//! no less than the bound. Every sum is a [`PairSum`] in sample order, so
//! the result equals a one-pass evaluation summing the same way, and the
//! AVX2 build equals the baseline, bit for bit.

use super::safety::runs;
use super::{dist, FitnessTerms, PathProblem};
use super::{COS_SHARP_TURN, SHARP_TURN_SHARE, W_LOOP, W_TURN};
use crate::optim::Workspace;
use crate::terrain::Surface;
use crate::util::fastmath::at_most;
use std::hint::select_unpredictable;

/// Samples whose terrain penalties are added up before the next check
/// against the bound (even, for [`PairSum`]): shorter runs check too
/// often, longer ones stop too late.
const CHUNK: usize = 32;

impl<S: Surface> PathProblem<S> {
    /// The fitness of x and each of its terms (x as given: no repair). It
    /// makes scratch of its own; evaluations in a loop use
    /// [`Problem::cost_below_in`](crate::optim::Problem::cost_below_in)
    /// with a kept [`Workspace`].
    pub fn terms(&self, x: &[f64]) -> FitnessTerms {
        self.terms_below(x, f64::INFINITY, &mut Workspace::default())
    }

    /// The terms of x, or, as soon as its fitness is sure to reach `bound`,
    /// the terms known by then with the rest at their least (`total` is
    /// then a lower bound of the fitness, no less than `bound`). An
    /// infinite bound never stops early.
    ///
    /// Where the CPU has AVX2 this runs the AVX2 build of the passes over
    /// the samples, four lanes at a time instead of two. The operations
    /// and their order are the same (Rust never fuses a multiply and an
    /// add, or reorders a sum, on its own), so the result is the same to
    /// the bit; a test compares the two builds.
    pub(super) fn terms_below(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FitnessTerms {
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is true only when the CPU reported AVX2
            // (`cpu::avx2`), the one feature the call needs.
            return unsafe { self.terms_below_avx2(x, bound, work) };
        }
        self.terms_below_baseline(x, bound, work)
    }

    /// [`PathProblem::terms_in`] for the x86-64 baseline, a function of its
    /// own as the AVX2 build is, so that the dispatch in
    /// [`PathProblem::terms_below`] holds two calls and neither body.
    #[inline(never)]
    fn terms_below_baseline(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FitnessTerms {
        self.terms_in(x, bound, work)
    }

    /// [`PathProblem::terms_in`] compiled with AVX2. Everything it calls
    /// is inlined into it, the split of the workspace too: the passes
    /// need to see that their arrays are all m long, or every index is
    /// checked again.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn terms_below_avx2(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FitnessTerms {
        self.terms_in(x, bound, work)
    }

    /// [`PathProblem::terms_below`] in whichever build calls it.
    #[inline(always)]
    fn terms_in(&self, x: &[f64], bound: f64, work: &mut Workspace) -> FitnessTerms {
        let m = self.table.len();
        let corners = 3 * (self.n_free + 2);
        let (poly, rest) = work.scratch(corners + 5 * m).split_at_mut(corners);
        let poly = self.fill_polygon(x, poly.as_chunks_mut().0);
        let bound = if self.can_stop_early {
            bound
        } else {
            f64::INFINITY
        };
        let (xs, rest) = rest.split_at_mut(m);
        let (ys, rest) = rest.split_at_mut(m);
        let (zs, rest) = rest.split_at_mut(m);
        let (a, b) = rest.split_at_mut(m);
        match self.terms_over(poly, [xs, ys, zs, a, b], bound) {
            Ok(terms) | Err(terms) => terms,
        }
    }

    /// The terms over the control polygon `poly`, with five m-long scratch
    /// arrays [x, y, z, a, b]. Each pass runs over all samples before the
    /// next and does one short thing, so the work on neighbouring samples
    /// overlaps (a single pass would be bound by the latency of its chain
    /// of lookups), and every sum is a [`PairSum`] in sample order: the
    /// result is bit for bit that of a single pass summing the same way.
    ///
    /// With a bound, the first run of samples and a floor for the length
    /// ([`PathProblem::least_length`]), then the length, then the terrain
    /// penalties as they are added up, then the obstacle penalties give
    /// lower bounds of the fitness (the terms still to come are never
    /// negative); once one reaches `bound` the rest is not computed, and
    /// Err holds that bound. The turns are not checked a run at a time:
    /// few paths that get that far are sure to lose before the end.
    #[inline(always)]
    fn terms_over(
        &self,
        poly: &[[f64; 3]],
        [xs, ys, zs, a, b]: [&mut [f64]; 5],
        bound: f64,
    ) -> Result<FitnessTerms, FitnessTerms> {
        let m = xs.len();
        let stop = |sums: Sums| {
            if bound < f64::INFINITY {
                let least = self.lower_bound(m, sums);
                if least.total >= bound {
                    return Err(least);
                }
            }
            Ok(())
        };
        let mut sums = Sums {
            length: 0.0,
            safety: 0.0,
            turn_sum: 0.0,
            sharp: 0,
        };
        let mut safety = PairSum::default();
        // a: ground height, then the safety penalty, per sample, a run of
        // samples at a time so that a path sure to lose stops early.
        let chunk = if bound < f64::INFINITY {
            CHUNK
        } else {
            m.max(1)
        };
        // With a bound, the first run of samples comes first, with a
        // floor for the length: many moves are sure to lose by then, and
        // need neither the rest of the curve nor its lengths.
        let head = if bound < f64::INFINITY && m > chunk {
            self.table
                .points_in(poly, [&mut *xs, &mut *ys, &mut *zs], 0..chunk);
            segment_lengths([xs, ys, zs], b, 1..chunk);
            sums.length = self.least_length([xs, ys, zs], b, poly, chunk);
            safety = self.terrain_run([xs, ys, zs], a, 0..chunk, safety);
            sums.safety = safety.total();
            stop(sums)?;
            chunk
        } else {
            0
        };
        self.table
            .points_in(poly, [&mut *xs, &mut *ys, &mut *zs], head..m);
        // b[i]: length of the segment from sample i - 1 to sample i.
        segment_lengths([xs, ys, zs], b, head.max(1)..m);
        sums.length = PairSum::of(b.get(1..).unwrap_or_default());
        stop(sums)?;
        for run in runs(m - head, chunk).map(|r| r.start + head..r.end + head) {
            safety = self.terrain_run([xs, ys, zs], a, run, safety);
            if bound < f64::INFINITY {
                sums.safety = safety.total();
                stop(sums)?;
            }
        }
        self.add_obstacle_runs([&*xs, &*ys, &*zs], a);
        if let Some(fence) = &self.fence {
            fence.add_to([&*xs, &*ys], a);
        }
        sums.safety = PairSum::of(a);
        stop(sums)?;
        // a[i]: cosine of the turn at sample i - 1 (Eq. 12), from the
        // steps into and out of it, the same differences the lengths were
        // taken from (worked out again: cheaper than keeping them); NaN
        // where a segment has zero length (no direction: contributes
        // nothing).
        for i in 2..m {
            let (x0, x1) = (xs[i - 1] - xs[i - 2], xs[i] - xs[i - 1]);
            let (y0, y1) = (ys[i - 1] - ys[i - 2], ys[i] - ys[i - 1]);
            let (z0, z1) = (zs[i - 1] - zs[i - 2], zs[i] - zs[i - 1]);
            let dot = x0 * x1 + y0 * y1 + z0 * z1;
            let cos = (dot / (b[i - 1] * b[i])).clamp(-1.0, 1.0);
            a[i] = if b[i - 1] > 0.0 && b[i] > 0.0 {
                cos
            } else {
                f64::NAN
            };
        }
        // b[i]: 50 theta^2 of the turn where it is under 60 degrees (the
        // common case, in a loop without branches that vectorises), then
        // the general acos for the rest; zero where there is no turn.
        let mut wide = false;
        for i in 2..m {
            let cos = a[i];
            let theta = crate::util::fastmath::acos_upper(cos);
            let upper = (0.5..1.0).contains(&cos);
            b[i] = select_unpredictable(upper, W_TURN * theta * theta, 0.0);
            sums.sharp += usize::from(cos < COS_SHARP_TURN);
            wide |= cos < 0.5;
        }
        // Most paths have no turn of 60 degrees or more: the test above
        // rides along in the vector loop and spares them this one.
        if wide {
            for i in 2..m {
                if a[i] < 0.5 {
                    let theta = crate::util::fastmath::acos(a[i]);
                    b[i] = W_TURN * theta * theta;
                }
            }
        }
        sums.turn_sum = PairSum::of(b.get(2..).unwrap_or_default());
        Ok(self.combine(m, sums))
    }

    /// The terrain penalties of samples `run` into `a` (ground heights
    /// first), and `safety` with them added.
    #[inline(always)]
    fn terrain_run(
        &self,
        [xs, ys, zs]: [&[f64]; 3],
        a: &mut [f64],
        run: std::ops::Range<usize>,
        safety: PairSum,
    ) -> PairSum {
        self.surface
            .heights(&xs[run.clone()], &ys[run.clone()], &mut a[run.clone()]);
        // Zipped, not indexed, so that the loop has no bounds checks.
        let points = xs[run.clone()]
            .iter()
            .zip(&ys[run.clone()])
            .zip(&zs[run.clone()]);
        for (a, ((&x, &y), &z)) in a[run.clone()].iter_mut().zip(points) {
            *a = self.terrain_penalty([x, y, z], *a);
        }
        safety.add(&a[run])
    }

    /// A floor for the path length when only samples 0..k are known
    /// (b[1..k] their segment lengths): those segments, then a straight
    /// line from sample k - 1 to the last sample (worked out alone). The
    /// curve through the samples between is no shorter; the margin covers
    /// the rounding of this sum and of the whole one (a sum of n rounded
    /// lengths is within about (n + 3) epsilon of the exact sum), with
    /// room to spare.
    #[inline(always)]
    fn least_length(
        &self,
        [xs, ys, zs]: [&[f64]; 3],
        b: &[f64],
        poly: &[[f64; 3]],
        k: usize,
    ) -> f64 {
        let last = self.table.point(xs.len() - 1, poly);
        let rest = dist([xs[k - 1], ys[k - 1], zs[k - 1]], last);
        let margin = 4.0 * (xs.len() + 8) as f64 * f64::EPSILON;
        (PairSum::of(&b[1..k]) + rest) * (1.0 - margin)
    }

    /// A lower bound of the fitness from sums over part of the samples (no
    /// larger than the whole ones): [`PathProblem::combine`] with the loop
    /// penalty at its least while the turns may still make the path a
    /// loop. Every operation is monotone in the sums, so the bound holds
    /// in floating point too.
    #[inline(always)]
    fn lower_bound(&self, m: usize, sums: Sums) -> FitnessTerms {
        let sure = self.combine(m, sums);
        if sure.loop_penalty != 0.0 {
            return sure;
        }
        // A loop still to come is penalised by the stretch, which is
        // negative when rounding makes the path shorter than the straight
        // line.
        let least = at_most(W_LOOP * (sure.length / self.straight - 1.0), 0.0);
        FitnessTerms {
            total: sure.total + least,
            loop_penalty: least,
            ..sure
        }
    }

    /// Eqs. 2, 10, 13 and 14 from the sums over m samples.
    #[inline(always)]
    pub(super) fn combine(&self, m: usize, sums: Sums) -> FitnessTerms {
        let Sums {
            length,
            safety,
            turn_sum,
            sharp,
        } = sums;
        let safety = safety / m as f64;
        let smoothness = if m > 2 {
            turn_sum / (m - 2) as f64
        } else {
            0.0
        };
        let ratio = length / self.straight;
        let looping = ratio > self.params.r_max || sharp as f64 > SHARP_TURN_SHARE * m as f64;
        let loop_penalty = if looping { W_LOOP * (ratio - 1.0) } else { 0.0 };
        let w = self.params.weights;
        FitnessTerms {
            total: w[0] * length + w[1] * safety + w[2] * smoothness + loop_penalty,
            length,
            safety,
            smoothness,
            loop_penalty,
        }
    }
}

/// A sum over two alternating accumulators (elements 0, 2, 4, ... and 1,
/// 3, 5, ...): half the chain of dependent additions of a sum in order,
/// and the pair of additions is one vector instruction. Adding a sequence
/// run by run, each run but the last of even length, gives the sum of the
/// whole; each accumulator only grows with non-negative terms, so the
/// total of a part is no more than that of the whole.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct PairSum {
    even: f64,
    odd: f64,
}

impl PairSum {
    /// The sum of `v`.
    #[inline(always)]
    pub(super) fn of(v: &[f64]) -> f64 {
        PairSum::default().add(v).total()
    }

    /// With the terms `v` added, `v[0]` in the even accumulator.
    #[inline(always)]
    fn add(self, v: &[f64]) -> PairSum {
        let pairs = v.chunks_exact(2);
        let last = pairs.remainder().first().copied();
        let (mut even, mut odd) = (self.even, self.odd);
        for p in pairs {
            even += p[0];
            odd += p[1];
        }
        if let Some(last) = last {
            even += last;
        }
        PairSum { even, odd }
    }

    #[inline(always)]
    fn total(self) -> f64 {
        self.even + self.odd
    }
}

/// The sums an evaluation folds over the samples.
#[derive(Clone, Copy)]
pub(super) struct Sums {
    /// Path length (Eq. 3).
    pub(super) length: f64,
    /// Safety penalties (Eq. 10, before the mean).
    pub(super) safety: f64,
    /// 50 theta^2 over the turns (Eq. 13, before the mean).
    pub(super) turn_sum: f64,
    /// Turns sharper than 120 degrees (Eq. 14).
    pub(super) sharp: usize,
}

/// b[i] = the length of the segment from sample i - 1 to sample i, for i
/// in `range` (which starts at 1 or later).
#[inline(always)]
fn segment_lengths([xs, ys, zs]: [&[f64]; 3], b: &mut [f64], range: std::ops::Range<usize>) {
    let (from, to) = (range.start, range.end);
    if from >= to {
        return;
    }
    // Slices of one length, so that the loop needs no index checks and
    // vectorises.
    let b = &mut b[from..to];
    let n = b.len();
    let (x0, x1) = (&xs[from - 1..to - 1], &xs[from..to]);
    let (y0, y1) = (&ys[from - 1..to - 1], &ys[from..to]);
    let (z0, z1) = (&zs[from - 1..to - 1], &zs[from..to]);
    assert!([x0, x1, y0, y1, z0, z1].iter().all(|v| v.len() == n));
    for i in 0..n {
        let (dx, dy, dz) = (x1[i] - x0[i], y1[i] - y0[i], z1[i] - z0[i]);
        b[i] = (dx * dx + dy * dy + dz * dz).sqrt();
    }
}
