//! The Dhole Optimization Algorithm in its reference form: Mohammed,
//! Aghdasi, Salehpour, "Dhole optimization algorithm: a new metaheuristic
//! algorithm for solving optimization problems", Cluster Computing 28, 430
//! (2025), doi 10.1007/s10586-024-05005-1, as its public implementations
//! write it (the paper under study garbles Eqs. 18-28; see the reading
//! notes). Equation numbers below are the planning paper's.
//!
//! Per iteration: C = 1 - t/T (Eq. 22, "1 - 1/T" is a typo), PMN =
//! round(15 rand + 5) (Eq. 18), prey = (global best + best of the previous
//! candidate population) / 2 (Eq. 20), ps = (1 / (1 + exp(-k (PMN - mu))))^2
//! times EF (Eq. 19). Each dhole vocalises (rand < 0.5: search Eq. 21 when
//! PMN < 10, encircle Eq. 23 otherwise) or hunts (Q = 3 rand f_i / f(prey),
//! Eq. 25; Q > 2: large-prey attack Eqs. 26-27, else Eq. 28), then greedy
//! selection. t/T is measured in spent evaluations, because the hunt
//! evaluates the prey and an iteration costs more than N evaluations.

use super::{argmin, uniform_point, Evaluator, Optimizer, Rng};
use rand::Rng as _;
use std::f64::consts::PI;

/// How the hunting-time factor ps (Eq. 19) is scaled.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PsForm {
    /// (C1 / (1 + exp(-k (PMN - mu))))^2 * EF, the reference code (ps <= 0.006).
    Squared,
    /// C1 / (1 + exp(-k (PMN - mu))) * EF, as other implementations write it.
    Plain,
}

/// Which "best" joins the global best in the prey (Eq. 20).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PreyLocal {
    /// Best of the previous iteration's candidate positions (reference).
    PreviousCandidates,
    /// Best of the current population (prey = global best).
    Population,
}

/// When f(prey) is evaluated for the attack factor Q (Eq. 25).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PreyEval {
    /// Inside every hunt, as the reference code does (each costs one evaluation).
    PerHunt,
    /// Once per iteration, on first use.
    PerIteration,
}

/// DOA settings; `Default` is the reference form.
#[derive(Debug, Clone, Copy)]
pub struct DoaOptions {
    /// Eq. 19 scale.
    pub ps_form: PsForm,
    /// Eq. 20 local best.
    pub prey_local: PreyLocal,
    /// Eq. 25 prey evaluation.
    pub prey_eval: PreyEval,
}

impl Default for DoaOptions {
    fn default() -> Self {
        DoaOptions {
            ps_form: PsForm::Squared,
            prey_local: PreyLocal::PreviousCandidates,
            prey_eval: PreyEval::PerHunt,
        }
    }
}

/// Eq. 19 constants of the reference code.
const PS_C1: f64 = 1.0;
const PS_K: f64 = 0.5;
const PS_MU: f64 = 25.0;

/// Eq. 19: the hunting-time factor for this iteration's PMN and EF.
pub fn hunting_time(form: PsForm, pmn: f64, ef: f64) -> f64 {
    let s = PS_C1 / (1.0 + (-PS_K * (pmn - PS_MU)).exp());
    match form {
        PsForm::Squared => s * s * ef,
        PsForm::Plain => s * ef,
    }
}

/// Eqs. 26-27: the large-prey attack, a rotation-like shake of size ps * W.
pub fn large_prey_attack(x: &mut [f64], prey: &[f64], q: f64, ps: f64, rng: &mut Rng) {
    let scale = (-1.0 / q).exp();
    for (xj, pj) in x.iter_mut().zip(prey) {
        let w = scale * pj;
        let (r1, r2) = (rng.random::<f64>(), rng.random::<f64>());
        *xj += (2.0 * PI * r1).cos() * w * ps - (2.0 * PI * r2).sin() * w * ps;
    }
}

/// The original DOA.
pub struct Doa {
    n: usize,
    opts: DoaOptions,
    pop: Vec<Vec<f64>>,
    fit: Vec<f64>,
    cand_best: Vec<f64>,
    trial: Vec<f64>,
    /// The next dhole's move, built while `trial` is costed.
    ahead: Vec<f64>,
    prey: Vec<f64>,
    /// Scratch copy of the prey for its evaluation (repair changes it).
    prey_scratch: Vec<f64>,
}

impl Doa {
    /// N dholes with the given options.
    pub fn new(n: usize, opts: DoaOptions) -> Doa {
        Doa {
            n,
            opts,
            pop: Vec::new(),
            fit: Vec::new(),
            cand_best: Vec::new(),
            trial: Vec::new(),
            ahead: Vec::new(),
            prey: Vec::new(),
            prey_scratch: Vec::new(),
        }
    }
}

impl Optimizer for Doa {
    fn name(&self) -> &'static str {
        "doa"
    }

    fn init(&mut self, ev: &mut Evaluator, rng: &mut Rng) {
        let (lo, hi) = (ev.problem().lower().to_vec(), ev.problem().upper().to_vec());
        for _ in 0..self.n {
            let mut x = uniform_point(rng, &lo, &hi);
            let Some(f) = ev.eval(&mut x) else { break };
            self.pop.push(x);
            self.fit.push(f);
        }
        if self.pop.is_empty() {
            return;
        }
        self.cand_best = self.pop[argmin(&self.fit)].clone();
        self.trial = vec![0.0; lo.len()];
        self.ahead = vec![0.0; lo.len()];
        self.prey = vec![0.0; lo.len()];
        self.prey_scratch = vec![0.0; lo.len()];
    }

    fn iterate(&mut self, _t: usize, ev: &mut Evaluator, rng: &mut Rng) {
        if self.pop.len() < 2 {
            return;
        }
        let c = 1.0 - ev.progress();
        let pmn = (rng.random::<f64>() * 15.0 + 5.0).round();
        let ps = hunting_time(self.opts.ps_form, pmn, rng.random::<f64>());
        let local = match self.opts.prey_local {
            PreyLocal::PreviousCandidates => &self.cand_best,
            PreyLocal::Population => &self.pop[argmin(&self.fit)],
        };
        for ((p, g), l) in self.prey.iter_mut().zip(ev.best_x()).zip(local) {
            *p = 0.5 * (g + l);
        }
        let round = Round {
            n: self.pop.len(),
            c,
            pmn,
            ps,
        };
        let (mut a, mut b) = (
            std::mem::take(&mut self.trial),
            std::mem::take(&mut self.ahead),
        );
        self.hunt(&round, ev, rng, &mut a, &mut b);
        (self.trial, self.ahead) = (a, b);
    }
}

/// One iteration's settings, shared by every move in it.
struct Round {
    n: usize,
    c: f64,
    pmn: f64,
    ps: f64,
}

impl Doa {
    /// Every dhole in turn: vocalise or hunt, evaluate, select. The prey
    /// is the same point all iteration, so its cost is computed once and
    /// counted again at every later hunt (the reference code evaluates it
    /// each time; the count, and so the budget, is the same). With a
    /// helper thread the next dhole's move is built and costed together
    /// with this one's and counted after it, and built again when this
    /// one's replacement changed the row it read. Every random draw,
    /// count and replacement happens as in a one-at-a-time run.
    fn hunt(&mut self, r: &Round, ev: &mut Evaluator, rng: &mut Rng, a: &mut [f64], b: &mut [f64]) {
        let mut f_prey: Option<f64> = None;
        let mut iter_best = f64::INFINITY;
        let mut i = 0;
        while i < r.n {
            let hunts = rng.random::<f64>() >= 0.5;
            if hunts {
                let Some(f) = self.count_prey(ev, f_prey) else {
                    return;
                };
                f_prey = Some(f);
            }
            self.build(i, hunts, r, f_prey, a, rng);
            let before = rng.clone();
            let ahead = ev.has_helper() && i + 1 < r.n;
            let b_hunts = ahead && rng.random::<f64>() >= 0.5;
            if !ahead || (b_hunts && f_prey.is_none()) {
                *rng = before;
                let Some(f) = ev.eval(a) else { return };
                self.select(i, a, f, &mut iter_best);
                i += 1;
                continue;
            }
            let decided = rng.clone();
            let read = self.build(i + 1, b_hunts, r, f_prey, b, rng);
            let (fa, fb) = ev.cost_two(a, b);
            if ev.record(a, fa).is_none() {
                *rng = before;
                return;
            }
            if self.select(i, a, fa, &mut iter_best) && read == Some(i) {
                *rng = before;
                i += 1;
                continue;
            }
            if b_hunts && self.count_prey(ev, f_prey).is_none() {
                // One at a time the run stops at this prey count, before
                // the rest of the move's draws.
                *rng = decided;
                return;
            }
            let Some(fb) = ev.record(b, fb) else { return };
            self.select(i + 1, b, fb, &mut iter_best);
            i += 2;
        }
    }

    /// Count an evaluation of the prey (computing its cost the first
    /// time) as the hunt's Eq. 25 needs; None once the budget is spent.
    fn count_prey(&mut self, ev: &mut Evaluator, known: Option<f64>) -> Option<f64> {
        match (known, self.opts.prey_eval) {
            (None, _) => {
                self.prey_scratch.copy_from_slice(&self.prey);
                ev.eval(&mut self.prey_scratch)
            }
            (Some(f), PreyEval::PerHunt) => ev.record(&self.prey_scratch, f),
            (Some(f), PreyEval::PerIteration) => Some(f),
        }
    }

    /// Dhole i's move into `trial` after its vocalise/hunt choice (the
    /// prey's cost known when it hunts); the other row it read, if any.
    fn build(
        &self,
        i: usize,
        hunts: bool,
        r: &Round,
        f_prey: Option<f64>,
        trial: &mut [f64],
        rng: &mut Rng,
    ) -> Option<usize> {
        trial.copy_from_slice(&self.pop[i]);
        if hunts {
            let fp = f_prey.expect("the prey is costed before a hunt");
            let q = 3.0 * rng.random::<f64>() * self.fit[i] / fp.max(f64::MIN_POSITIVE);
            if q > 2.0 {
                large_prey_attack(trial, &self.prey, q, r.ps, rng);
            } else {
                for (x, p) in trial.iter_mut().zip(&self.prey) {
                    *x = (*x - p) * r.ps + r.ps * rng.random::<f64>() * *x;
                }
            }
            return None;
        }
        if r.pmn < 10.0 {
            for (x, p) in trial.iter_mut().zip(&self.prey) {
                *x += r.c * rng.random::<f64>() * (p - *x);
            }
            return None;
        }
        let z = other_index(rng, r.n, i);
        for ((x, xz), p) in trial.iter_mut().zip(&self.pop[z]).zip(&self.prey) {
            *x = *x - xz + p;
        }
        Some(z)
    }

    /// Greedy selection of dhole i's move x of cost f, and the iteration's
    /// best candidate; true if x replaced the dhole.
    fn select(&mut self, i: usize, x: &[f64], f: f64, iter_best: &mut f64) -> bool {
        if f < *iter_best {
            *iter_best = f;
            self.cand_best.copy_from_slice(x);
        }
        if f < self.fit[i] {
            self.fit[i] = f;
            self.pop[i].copy_from_slice(x);
            true
        } else {
            false
        }
    }
}

/// A uniformly chosen index in 0..n other than i (n >= 2).
pub fn other_index(rng: &mut Rng, n: usize, i: usize) -> usize {
    let z = rng.random_range(0..n - 1);
    if z >= i {
        z + 1
    } else {
        z
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::Sphere;
    use crate::optim::{rng, run};

    #[test]
    fn uses_exactly_its_budget_and_stays_in_bounds() {
        let p = Sphere::new(10, 23.7, 100.0);
        let r = run(
            &mut Doa::new(30, DoaOptions::default()),
            &p,
            3000,
            &mut rng(1),
            &mut |_: usize, _: u64, _: f64| {},
        );
        assert_eq!(r.evals, 3000);
        assert!(r.best_x.iter().all(|v| (-100.0..=100.0).contains(v)));
    }

    #[test]
    fn solves_the_unshifted_sphere_by_its_pull_to_the_origin() {
        // The reference hunt contracts towards 0: on an origin-centred sphere
        // that is a shortcut (the notes' centre bias), so DOA gets close.
        let p = Sphere::new(10, 0.0, 100.0);
        let r = run(
            &mut Doa::new(30, DoaOptions::default()),
            &p,
            5000,
            &mut rng(3),
            &mut |_: usize, _: u64, _: f64| {},
        );
        assert!(r.best < 1e-3, "best {}", r.best);
    }

    #[test]
    fn helper_thread_changes_nothing_but_the_time() {
        for n in [2, 3, 30] {
            for prey_eval in [PreyEval::PerHunt, PreyEval::PerIteration] {
                crate::optim::testing::check_helper_changes_nothing(|| {
                    Box::new(Doa::new(
                        n,
                        DoaOptions {
                            prey_eval,
                            ..Default::default()
                        },
                    ))
                });
            }
        }
    }

    #[test]
    fn hunting_time_reference_scale() {
        // PMN = 20, EF = 1: (1 / (1 + e^2.5))^2 = 0.0057544...
        assert!((hunting_time(PsForm::Squared, 20.0, 1.0) - 0.005_754_463).abs() < 1e-8);
    }
}
