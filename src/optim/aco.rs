//! Ant colony optimisation for continuous domains, ACO_R: Socha & Dorigo,
//! "Ant colony optimization for continuous domains", European Journal of
//! Operational Research 185(3), 1155-1173 (2008), section 3, with its
//! published defaults (k = 50, q = 1e-4, xi = 0.85). The paper's "ACO"
//! baseline on continuous control points can only be this family.
//!
//! Equations numbered here (A1-A5; the original numbers them differently):
//! - (A1) a solution archive of k solutions s_1..s_k sorted by cost, best
//!   first, filled with k uniform samples at the start;
//! - (A2) rank weights w_l = exp(-(l - 1)^2 / (2 q^2 k^2)) / (q k sqrt(2 pi)),
//!   l = 1..k;
//! - (A3) each ant picks a guiding solution l with probability
//!   p_l = w_l / sum_r w_r;
//! - (A4) and samples every variable j from the Gaussian N(s_l^j, sigma_l^j)
//!   with sigma_l^j = xi * sum_e |s_e^j - s_l^j| / (k - 1);
//! - (A5) after the m ants of an iteration, the archive keeps the k best of
//!   its k solutions and the m new ones.
//!
//! m (new samples per iteration) is set to the population size N of the
//! other algorithms, so that every algorithm spends the same budget N * T
//! in about the same number of iterations. A sample outside the box is
//! clamped onto it (the problem's repair). With q = 1e-4 and k = 50 the
//! weights of (A2) put essentially all probability on s_1: the published
//! setting makes ACO_R sample around its best solution with a spread set by
//! the whole archive, which shrinks as the archive converges.
//!
//! sigma_l (A4) depends only on the archive, which changes once per
//! iteration, so it is computed once per iteration for each guide actually
//! drawn; buffers are flat and reused, and the Gaussian draws use the
//! Marsaglia polar method (two normals per accepted pair, one kept spare).

use super::{Evaluator, Optimizer, Rng};
use rand::Rng as _;

/// ACO_R settings; `Default` is Socha & Dorigo's published setting with
/// m = 50 ants per iteration.
#[derive(Debug, Clone, Copy)]
pub struct AcoOptions {
    /// Archive size k (A1).
    pub archive: usize,
    /// New samples (ants) per iteration m; set to the others' population.
    pub samples: usize,
    /// Locality of the search q (A2).
    pub q: f64,
    /// Speed of convergence xi (A4).
    pub(crate) xi: f64,
}

impl Default for AcoOptions {
    fn default() -> Self {
        AcoOptions {
            archive: 50,
            samples: 50,
            q: 1e-4,
            xi: 0.85,
        }
    }
}

/// (A2): the k rank weights.
pub(crate) fn rank_weights(k: usize, q: f64) -> Vec<f64> {
    let qk = q * k as f64;
    let norm = 1.0 / (qk * (2.0 * std::f64::consts::PI).sqrt());
    (0..k)
        .map(|l| norm * (-((l * l) as f64) / (2.0 * qk * qk)).exp())
        .collect()
}

/// The ACO_R optimizer.
pub struct Aco {
    opts: AcoOptions,
    dim: usize,
    /// Archive rows, k x d, sorted by `arch_f` ascending.
    arch: Vec<f64>,
    arch_f: Vec<f64>,
    /// Cumulative selection probabilities (A3).
    cumulative: Vec<f64>,
    /// sigma_l per guide (k x d) and whether it is current.
    sigma: Vec<f64>,
    sigma_ok: Vec<bool>,
    /// This iteration's samples, m x d, and their costs.
    new: Vec<f64>,
    new_f: Vec<f64>,
    /// Merge scratch: indices into archive ++ new, and the merged rows.
    order: Vec<usize>,
    merged: Vec<f64>,
    merged_f: Vec<f64>,
    spare_normal: Option<f64>,
}

impl Aco {
    /// ACO_R with the given settings (k >= 2, m >= 1).
    pub fn new(opts: AcoOptions) -> Aco {
        Aco {
            opts: AcoOptions {
                archive: opts.archive.max(2),
                samples: opts.samples.max(1),
                ..opts
            },
            dim: 0,
            arch: Vec::new(),
            arch_f: Vec::new(),
            cumulative: Vec::new(),
            sigma: Vec::new(),
            sigma_ok: Vec::new(),
            new: Vec::new(),
            new_f: Vec::new(),
            order: Vec::new(),
            merged: Vec::new(),
            merged_f: Vec::new(),
            spare_normal: None,
        }
    }

    /// (A3): a guide index by roulette on the cumulative weights.
    fn pick(&self, rng: &mut Rng) -> usize {
        let total = *self.cumulative.last().unwrap_or(&0.0);
        let r = rng.random::<f64>() * total;
        self.cumulative
            .partition_point(|&c| c <= r)
            .min(self.arch_f.len() - 1)
    }

    /// (A3): sample a of this iteration around a guide drawn by weight.
    fn sample_into(&mut self, a: usize, rng: &mut Rng) {
        let d = self.dim;
        let l = self.pick(rng);
        self.sigma_of(l);
        for j in 0..d {
            let z = self.normal(rng);
            self.new[a * d + j] = self.arch[l * d + j] + self.sigma[l * d + j] * z;
        }
    }

    /// (A4): sigma of guide l, computed on first use in an iteration.
    fn sigma_of(&mut self, l: usize) {
        if self.sigma_ok[l] {
            return;
        }
        let (d, k) = (self.dim, self.arch_f.len());
        // k >= 2 here (iterate returns early otherwise).
        let scale = self.opts.xi / (k - 1) as f64;
        for j in 0..d {
            let sl = self.arch[l * d + j];
            let mut s = 0.0;
            for e in 0..k {
                s += (self.arch[e * d + j] - sl).abs();
            }
            self.sigma[l * d + j] = scale * s;
        }
        self.sigma_ok[l] = true;
    }

    /// A standard normal draw (Marsaglia polar method).
    fn normal(&mut self, rng: &mut Rng) -> f64 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        loop {
            let u = 2.0 * rng.random::<f64>() - 1.0;
            let v = 2.0 * rng.random::<f64>() - 1.0;
            let s = u * u + v * v;
            if s > 0.0 && s < 1.0 {
                let f = (-2.0 * s.ln() / s).sqrt();
                self.spare_normal = Some(v * f);
                return u * f;
            }
        }
    }

    /// The cost a new sample must beat to enter the archive: a full
    /// archive keeps its members on equal cost (see [`Aco::merge`]).
    fn entry_bound(&self) -> f64 {
        match self.arch_f.last() {
            Some(&worst) if self.arch_f.len() >= self.opts.archive => worst,
            _ => f64::INFINITY,
        }
    }

    /// (A5): keep the `archive` best of the current archive and the first
    /// `m` new samples (the archive may start empty).
    fn merge(&mut self, m: usize) {
        let d = self.dim;
        let k = self.arch_f.len();
        let keep = self.opts.archive.min(k + m);
        let (af, nf) = (&self.arch_f, &self.new_f);
        let cost = |i: usize| if i < k { af[i] } else { nf[i - k] };
        self.order.clear();
        self.order.extend(0..k + m);
        // On equal cost the older archive member stays ahead (index order);
        // the unstable sort with that tie-break is deterministic and, unlike
        // the stable one, needs no scratch allocation.
        self.order
            .sort_unstable_by(|&a, &b| cost(a).total_cmp(&cost(b)).then(a.cmp(&b)));
        self.merged.clear();
        self.merged_f.clear();
        for &i in &self.order[..keep] {
            let src = if i < k {
                &self.arch[i * d..(i + 1) * d]
            } else {
                &self.new[(i - k) * d..(i - k + 1) * d]
            };
            self.merged.extend_from_slice(src);
            self.merged_f.push(cost(i));
        }
        std::mem::swap(&mut self.arch, &mut self.merged);
        std::mem::swap(&mut self.arch_f, &mut self.merged_f);
        if self.sigma_ok.len() != keep {
            self.sigma = vec![0.0; keep * d];
            self.sigma_ok = vec![false; keep];
            self.cumulative = cumulative(&rank_weights(keep, self.opts.q));
        }
        self.sigma_ok.iter_mut().for_each(|s| *s = false);
    }
}

/// Running sums of `w`.
fn cumulative(w: &[f64]) -> Vec<f64> {
    let mut acc = 0.0;
    w.iter()
        .map(|x| {
            acc += x;
            acc
        })
        .collect()
}

impl Optimizer for Aco {
    fn name(&self) -> &'static str {
        "aco"
    }

    fn init(&mut self, ev: &mut Evaluator, rng: &mut Rng) {
        let lower = ev.problem().lower().to_vec();
        let upper = ev.problem().upper().to_vec();
        let d = lower.len();
        self.dim = d;
        let (k, m) = (self.opts.archive, self.opts.samples);
        let cap = k.max(m);
        self.new = vec![0.0; cap * d];
        self.new_f = Vec::with_capacity(cap);
        self.arch = Vec::with_capacity(k * d);
        self.merged = Vec::with_capacity(k * d);
        self.order = Vec::with_capacity(k + cap);
        // (A1): k uniform samples, sorted into the archive by the merge.
        for i in 0..k {
            let x = &mut self.new[i * d..(i + 1) * d];
            for (j, v) in x.iter_mut().enumerate() {
                *v = lower[j] + (upper[j] - lower[j]) * rng.random::<f64>();
            }
            let Some(f) = ev.eval(x) else { break };
            self.new_f.push(f);
        }
        let filled = self.new_f.len();
        self.merge(filled);
    }

    fn iterate(&mut self, _t: usize, ev: &mut Evaluator, rng: &mut Rng) {
        if self.arch_f.len() < 2 {
            return;
        }
        let d = self.dim;
        self.new_f.clear();
        let bound = self.entry_bound();
        for a in 0..self.opts.samples {
            self.sample_into(a, rng);
            let Some(f) = ev.eval_below(&mut self.new[a * d..(a + 1) * d], bound) else {
                break;
            };
            self.new_f.push(f);
        }
        let m = self.new_f.len();
        self.merge(m);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::check_on_spheres;

    #[test]
    fn converges_on_spheres_within_budget_and_bounds() {
        check_on_spheres(
            || {
                Box::new(Aco::new(AcoOptions {
                    samples: 30,
                    ..Default::default()
                }))
            },
            1e-6,
            1e-2,
        );
    }

    #[test]
    fn early_stops_change_nothing() {
        for samples in [3, 30] {
            crate::optim::testing::check_early_stops_change_nothing(|| {
                Box::new(Aco::new(AcoOptions {
                    samples,
                    ..Default::default()
                }))
            });
        }
    }

    #[test]
    fn weights_follow_the_gaussian_of_rank() {
        // q k = 0.5 for k = 5, q = 0.1: w_l = exp(-(l-1)^2 / 0.5) / (0.5 sqrt(2 pi)).
        let w = rank_weights(5, 0.1);
        let norm = 1.0 / (0.5 * (2.0 * std::f64::consts::PI).sqrt());
        for (l, wl) in w.iter().enumerate() {
            let expect = norm * (-((l * l) as f64) / 0.5).exp();
            assert!((wl - expect).abs() < 1e-15);
        }
        assert!(w.windows(2).all(|p| p[1] < p[0]));
    }

    #[test]
    fn archive_stays_sorted_and_keeps_the_best() {
        let p = crate::optim::testing::Sphere::new(3, 5.0, 10.0);
        let mut ev = Evaluator::new(&p, 1000);
        let mut rng = crate::optim::rng(9);
        let mut aco = Aco::new(AcoOptions {
            archive: 10,
            samples: 7,
            q: 0.5,
            xi: 0.85,
        });
        aco.init(&mut ev, &mut rng);
        for t in 0..50 {
            aco.iterate(t, &mut ev, &mut rng);
            assert_eq!(aco.arch_f.len(), 10);
            assert!(aco.arch_f.windows(2).all(|w| w[0] <= w[1]));
            assert_eq!(aco.arch_f[0], ev.best());
            let row0 = &aco.arch[..3];
            assert_eq!(row0, ev.best_x());
        }
    }

    #[test]
    fn sigma_is_xi_times_mean_distance() {
        let mut aco = Aco::new(AcoOptions {
            archive: 3,
            samples: 1,
            q: 0.1,
            xi: 0.5,
        });
        aco.dim = 1;
        aco.arch = vec![0.0, 1.0, 4.0];
        aco.arch_f = vec![0.0, 1.0, 2.0];
        aco.sigma = vec![0.0; 3];
        aco.sigma_ok = vec![false; 3];
        aco.sigma_of(1);
        // xi * (|0 - 1| + |1 - 1| + |4 - 1|) / (k - 1) = 0.5 * 4 / 2 = 1.
        assert!((aco.sigma[1] - 1.0).abs() < 1e-15);
    }
}
