//! A real-coded genetic algorithm, the paper's GA baseline (Table 1:
//! single-point crossover p_c = 0.8, uniform mutation p_m = 0.1), in the
//! textbook form of Michalewicz, "Genetic Algorithms + Data Structures =
//! Evolution Programs" (3rd ed., Springer 1996, ch. 6-7) and Goldberg & Deb,
//! "A comparative analysis of selection schemes used in genetic
//! algorithms" (FOGA 1991) for tournament selection.
//!
//! Equations numbered here (G1-G4), one generation:
//! - (G1) tournament selection: each parent is the fitter of `tournament`
//!   individuals drawn uniformly with replacement;
//! - (G2) single-point crossover, with probability p_c: a cut c uniform in
//!   1..d, child_a = (a_1..a_c, b_{c+1}..b_d), child_b the mirror; otherwise
//!   the children are copies of the parents;
//! - (G3) uniform mutation: each gene, with probability p_m, is replaced by a
//!   value drawn uniformly in [L_j, U_j];
//! - (G4) elitism: the best individual of the generation passes unchanged
//!   (and is not evaluated again), the other N - 1 places are children.
//!
//! With d = 1 there is no cut point and (G2) copies: the search is then
//! selection plus mutation, as with any single-point GA.
//!
//! Populations live in two flat buffers (N x d) swapped each generation, so
//! the hot loop allocates nothing.

use super::{argmin, Evaluator, Optimizer, Rng};
use rand::Rng as _;

/// GA settings; `Default` is the paper's Table 1 with N = 50.
#[derive(Debug, Clone, Copy)]
pub struct GaOptions {
    /// Population size N (>= 2).
    pub population: usize,
    /// Crossover probability p_c (G2).
    pub(crate) crossover: f64,
    /// Per-gene mutation probability p_m (G3).
    pub(crate) mutation: f64,
    /// Tournament size (G1); 2 is the binary tournament.
    pub(crate) tournament: usize,
}

impl Default for GaOptions {
    fn default() -> Self {
        GaOptions {
            population: 50,
            crossover: 0.8,
            mutation: 0.1,
            tournament: 2,
        }
    }
}

/// The genetic algorithm.
pub struct Ga {
    opts: GaOptions,
    dim: usize,
    /// Current generation, N x d, row-major.
    pop: Vec<f64>,
    fit: Vec<f64>,
    /// Next generation being built.
    next: Vec<f64>,
    next_fit: Vec<f64>,
    /// Bounds, copied at init so the evaluator can be borrowed mutably.
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Scratch row for the unused sibling of an odd last child.
    spare: Vec<f64>,
}

impl Ga {
    /// A GA with the given settings (population at least 2).
    pub fn new(opts: GaOptions) -> Ga {
        Ga {
            opts: GaOptions {
                population: opts.population.max(2),
                tournament: opts.tournament.max(1),
                ..opts
            },
            dim: 0,
            pop: Vec::new(),
            fit: Vec::new(),
            next: Vec::new(),
            next_fit: Vec::new(),
            spare: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
        }
    }

    /// (G1): index of the tournament winner.
    fn select(&self, rng: &mut Rng) -> usize {
        let n = self.fit.len();
        let mut best = rng.random_range(0..n);
        for _ in 1..self.opts.tournament {
            let c = rng.random_range(0..n);
            if self.fit[c] < self.fit[best] {
                best = c;
            }
        }
        best
    }
}

/// (G3) on one child.
fn mutate(x: &mut [f64], p_m: f64, lo: &[f64], hi: &[f64], rng: &mut Rng) {
    for j in 0..x.len() {
        if rng.random::<f64>() < p_m {
            x[j] = lo[j] + (hi[j] - lo[j]) * rng.random::<f64>();
        }
    }
}

impl Optimizer for Ga {
    fn name(&self) -> &'static str {
        "ga"
    }

    fn init(&mut self, ev: &mut Evaluator, rng: &mut Rng) {
        self.lower = ev.problem().lower().to_vec();
        self.upper = ev.problem().upper().to_vec();
        self.dim = self.lower.len();
        let n = self.opts.population;
        self.pop = vec![0.0; n * self.dim];
        self.fit = Vec::with_capacity(n);
        for i in 0..n {
            let x = &mut self.pop[i * self.dim..(i + 1) * self.dim];
            for (j, v) in x.iter_mut().enumerate() {
                *v = self.lower[j] + (self.upper[j] - self.lower[j]) * rng.random::<f64>();
            }
            let Some(f) = ev.eval(x) else { break };
            self.fit.push(f);
        }
        self.pop.truncate(self.fit.len() * self.dim);
        self.next = self.pop.clone();
        self.next_fit = self.fit.clone();
        self.spare = vec![0.0; self.dim];
    }

    fn iterate(&mut self, _t: usize, ev: &mut Evaluator, rng: &mut Rng) {
        let n = self.fit.len();
        if n < 2 {
            return;
        }
        let d = self.dim;
        let (lo, hi) = (&self.lower, &self.upper);
        // (G4): the elite keeps slot 0 and its known fitness.
        let elite = argmin(&self.fit);
        self.next[..d].copy_from_slice(&self.pop[elite * d..(elite + 1) * d]);
        self.next_fit[0] = self.fit[elite];
        // Children come in pairs from two parents; an odd last child's
        // sibling goes to the spare buffer and is dropped.
        let mut at = 1;
        while at < n {
            let (pa, pb) = (self.select(rng), self.select(rng));
            let (head, tail) = self.next.split_at_mut((at + 1) * d);
            let ca = &mut head[at * d..];
            let pair = at + 1 < n;
            let cb = if pair {
                &mut tail[..d]
            } else {
                &mut self.spare[..]
            };
            ca.copy_from_slice(&self.pop[pa * d..(pa + 1) * d]);
            cb.copy_from_slice(&self.pop[pb * d..(pb + 1) * d]);
            if d > 1 && rng.random::<f64>() < self.opts.crossover {
                single_point(ca, cb, rng.random_range(1..d));
            }
            mutate(ca, self.opts.mutation, lo, hi, rng);
            let Some(f) = ev.eval(ca) else { return };
            self.next_fit[at] = f;
            at += 1;
            if pair {
                mutate(cb, self.opts.mutation, lo, hi, rng);
                let Some(f) = ev.eval(cb) else { return };
                self.next_fit[at] = f;
                at += 1;
            }
        }
        std::mem::swap(&mut self.pop, &mut self.next);
        std::mem::swap(&mut self.fit, &mut self.next_fit);
    }
}

/// (G2): swap the tails of two children after the cut (1 <= cut < d).
pub(crate) fn single_point(a: &mut [f64], b: &mut [f64], cut: usize) {
    a[cut..].swap_with_slice(&mut b[cut..]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::check_on_spheres;

    #[test]
    fn converges_on_spheres_within_budget_and_bounds() {
        // Uniform mutation resets a gene anywhere in [-100, 100], so the GA
        // has no fine-grained step: on 5 000 evaluations it gets the 2D
        // sphere to about 0.1-0.3 and the 10D one to about 50-120. The
        // tolerances say what this operator set can do; the next test
        // checks that it is still far better than blind sampling.
        check_on_spheres(
            || {
                Box::new(Ga::new(GaOptions {
                    population: 30,
                    ..Default::default()
                }))
            },
            1.0,
            250.0,
        );
    }

    #[test]
    fn early_stops_change_nothing() {
        for population in [3, 30] {
            crate::optim::testing::check_early_stops_change_nothing(|| {
                Box::new(Ga::new(GaOptions {
                    population,
                    ..Default::default()
                }))
            });
        }
    }

    #[test]
    fn beats_random_search_tenfold_in_10d() {
        let p = crate::optim::testing::Sphere::new(10, 23.7, 100.0);
        let quiet = &mut |_: usize, _: u64, _: f64| {};
        let ga = crate::optim::run(
            &mut Ga::new(GaOptions::default()),
            &p,
            5000,
            &mut crate::optim::rng(11),
            quiet,
        );
        let rs = crate::optim::run(
            &mut crate::optim::random::RandomSearch::new(50),
            &p,
            5000,
            &mut crate::optim::rng(11),
            quiet,
        );
        assert!(
            ga.best * 10.0 < rs.best,
            "ga {} random {}",
            ga.best,
            rs.best
        );
    }

    #[test]
    fn single_point_crossover_swaps_tails() {
        let mut a = [1.0, 2.0, 3.0, 4.0];
        let mut b = [5.0, 6.0, 7.0, 8.0];
        single_point(&mut a, &mut b, 2);
        assert_eq!(a, [1.0, 2.0, 7.0, 8.0]);
        assert_eq!(b, [5.0, 6.0, 3.0, 4.0]);
    }

    #[test]
    fn elite_survives_every_generation() {
        let p = crate::optim::testing::Sphere::new(4, 3.0, 10.0);
        let mut ev = Evaluator::new(&p, 3000);
        let mut rng = crate::optim::rng(2);
        let mut ga = Ga::new(GaOptions::default());
        ga.init(&mut ev, &mut rng);
        let mut prev = ga.fit[argmin(&ga.fit)];
        for t in 0..40 {
            ga.iterate(t, &mut ev, &mut rng);
            let now = ga.fit[argmin(&ga.fit)];
            assert!(now <= prev, "generation {t}: {now} > {prev}");
            // The population's best is the run's best: nothing is lost.
            assert_eq!(now, ev.best());
            prev = now;
        }
    }
}
