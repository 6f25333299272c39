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

use super::pack::{self, Pack};
use super::{argmin, uniform_point, Evaluator, Optimizer, Rng};
use crate::util::fastmath::{cos_turn, sin_turn};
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
pub(crate) fn hunting_time(form: PsForm, pmn: f64, ef: f64) -> f64 {
    let s = PS_C1 / (1.0 + (-PS_K * (pmn - PS_MU)).exp());
    match form {
        PsForm::Squared => s * s * ef,
        PsForm::Plain => s * ef,
    }
}

/// Eq. 25: Q = 3 rand f_i / f(prey) for a dhole of cost `f` (one draw).
pub(crate) fn prey_size(f: f64, f_prey: f64, rng: &mut Rng) -> f64 {
    3.0 * rng.random::<f64>() * f / f_prey.max(f64::MIN_POSITIVE)
}

/// Eq. 28, the small-prey step: (X - prey) ps + ps r X.
pub(crate) fn small_prey_step(x: &mut [f64], prey: &[f64], ps: f64, rng: &mut Rng) {
    for (xj, p) in x.iter_mut().zip(prey) {
        *xj = (*xj - p) * ps + ps * rng.random::<f64>() * *xj;
    }
}

/// Eqs. 26-27: the large-prey attack, a rotation-like shake of size ps * W.
pub(crate) fn large_prey_attack(x: &mut [f64], prey: &[f64], q: f64, ps: f64, rng: &mut Rng) {
    #[cfg(target_arch = "x86_64")]
    if crate::util::cpu::avx2() {
        // SAFETY: `cpu::avx2` is true only when the CPU reported AVX2, the
        // one feature the call needs.
        return unsafe { large_prey_attack_avx2(x, prey, q, ps, rng) };
    }
    shake(x, prey, q, ps, rng);
}

/// [`large_prey_attack`] compiled with AVX2: its cosines and sines four at
/// a time. The same operations in the same order as the baseline build,
/// so the same results to the bit (a test compares the two).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn large_prey_attack_avx2(x: &mut [f64], prey: &[f64], q: f64, ps: f64, rng: &mut Rng) {
    shake(x, prey, q, ps, rng);
}

#[inline(always)]
fn shake(x: &mut [f64], prey: &[f64], q: f64, ps: f64, rng: &mut Rng) {
    // A chunk's draws come first (in the order one coordinate at a time
    // would take them), so its cosines and sines are one loop that
    // vectorises.
    const CHUNK: usize = 16;
    let scale = (-1.0 / q).exp();
    let (mut cos, mut sin) = ([0.0; CHUNK], [0.0; CHUNK]);
    for (xs, prey) in x.chunks_mut(CHUNK).zip(prey.chunks(CHUNK)) {
        for (c, s) in cos.iter_mut().zip(&mut sin).take(xs.len().min(prey.len())) {
            *c = 2.0 * PI * rng.random::<f64>();
            *s = 2.0 * PI * rng.random::<f64>();
        }
        for (c, s) in cos.iter_mut().zip(&mut sin) {
            (*c, *s) = (cos_turn(*c), sin_turn(*s));
        }
        for (((xj, pj), c), s) in xs.iter_mut().zip(prey).zip(&cos).zip(&sin) {
            let w = scale * pj;
            *xj += c * w * ps - s * w * ps;
        }
    }
}

/// The original DOA.
pub struct Doa {
    n: usize,
    opts: DoaOptions,
    pop: Vec<Vec<f64>>,
    fit: Vec<f64>,
    cand_best: Vec<f64>,
    /// Buffers for the moves of a hunt.
    moves: pack::Moves,
    prey: Vec<f64>,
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
            moves: pack::Moves::default(),
            prey: Vec::new(),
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
        self.moves = pack::Moves::new(lo.len());
        self.prey = vec![0.0; lo.len()];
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
        let mut moves = std::mem::take(&mut self.moves);
        let mut round = Round {
            doa: self,
            c,
            pmn,
            ps,
            iter_best: f64::INFINITY,
        };
        pack::hunt(&mut round, ev, rng, &mut moves);
        self.moves = moves;
    }
}

/// One iteration: its settings and the best candidate so far.
struct Round<'a> {
    doa: &'a mut Doa,
    c: f64,
    pmn: f64,
    ps: f64,
    iter_best: f64,
}

/// The hunt loop (see [`pack::hunt`]). The prey is the same point all
/// iteration, so its cost is computed once and counted again at every
/// later hunt (the reference code evaluates it each time; the count, and
/// so the budget, is the same).
impl Pack for Round<'_> {
    fn size(&self) -> usize {
        self.doa.pop.len()
    }

    /// Vocalise with probability 0.5, else hunt.
    fn hunts(&self, rng: &mut Rng) -> bool {
        rng.random::<f64>() >= 0.5
    }

    fn prey(&self) -> &[f64] {
        &self.doa.prey
    }

    fn recount_prey(&mut self, ev: &mut Evaluator, prey: &[f64], f: f64) -> Option<f64> {
        match self.doa.opts.prey_eval {
            PreyEval::PerHunt => ev.record(prey, f),
            PreyEval::PerIteration => Some(f),
        }
    }

    fn build(&self, i: usize, hunts: bool, f_prey: Option<f64>, trial: &mut [f64], rng: &mut Rng) {
        let d = &*self.doa;
        trial.copy_from_slice(&d.pop[i]);
        if hunts {
            let fp = f_prey.expect("the prey is costed before a hunt");
            let q = prey_size(d.fit[i], fp, rng);
            if q > 2.0 {
                large_prey_attack(trial, &d.prey, q, self.ps, rng);
            } else {
                small_prey_step(trial, &d.prey, self.ps, rng);
            }
            return;
        }
        if self.pmn < 10.0 {
            for (x, p) in trial.iter_mut().zip(&d.prey) {
                *x += self.c * rng.random::<f64>() * (p - *x);
            }
            return;
        }
        let z = other_index(rng, d.pop.len(), i);
        for ((x, xz), p) in trial.iter_mut().zip(&d.pop[z]).zip(&d.prey) {
            *x = *x - xz + p;
        }
    }

    /// A move changes the dhole or the iteration's best candidate.
    fn bound(&self, i: usize) -> f64 {
        self.doa.fit[i].max(self.iter_best)
    }

    /// Greedy selection, and the iteration's best candidate.
    fn select(&mut self, i: usize, x: &[f64], f: f64) {
        let d = &mut *self.doa;
        if f < self.iter_best {
            self.iter_best = f;
            d.cand_best.copy_from_slice(x);
        }
        pack::replace_if_better(&mut d.pop, &mut d.fit, i, x, f)
    }
}

/// A uniformly chosen index in 0..n other than i (n >= 2).
pub(crate) fn other_index(rng: &mut Rng, n: usize, i: usize) -> usize {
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
    fn large_prey_attack_is_eqs_26_27_coordinate_by_coordinate() {
        // 1, 16 and 40 coordinates: one chunk, a full one, and a partial
        // last chunk; the draws must be taken in the order of the formula.
        for dim in [1, 16, 40] {
            let prey: Vec<f64> = (0..dim).map(|j| 10.0 + 3.0 * j as f64).collect();
            let start: Vec<f64> = (0..dim).map(|j| 50.0 - j as f64).collect();
            let (q, ps) = (3.7, 0.8);
            let mut x = start.clone();
            let mut r = rng(9);
            large_prey_attack(&mut x, &prey, q, ps, &mut r);
            let mut plain = rng(9);
            let scale = (-1.0 / q).exp();
            for ((xj, sj), pj) in x.iter().zip(&start).zip(&prey) {
                let w = scale * pj;
                let (r1, r2) = (plain.random::<f64>(), plain.random::<f64>());
                let want = sj + (2.0 * PI * r1).cos() * w * ps - (2.0 * PI * r2).sin() * w * ps;
                assert!(
                    (xj - want).abs() <= 1e-14 * want.abs(),
                    "{dim}: {xj} vs {want}"
                );
            }
            // The same number of draws as the formula took.
            assert_eq!(r.random::<u64>(), plain.random::<u64>(), "{dim}");
        }
    }

    #[test]
    fn large_prey_attack_avx2_build_equals_the_baseline_bit_for_bit() {
        if !crate::util::cpu::avx2() {
            return;
        }
        let mut draws = rng(4);
        for dim in [3, 24, 37] {
            let prey: Vec<f64> = (0..dim).map(|_| 200.0 * draws.random::<f64>()).collect();
            let start: Vec<f64> = (0..dim).map(|_| 200.0 * draws.random::<f64>()).collect();
            let (mut wide, mut plain) = (start.clone(), start);
            let (mut rw, mut rp) = (rng(dim as u64), rng(dim as u64));
            // SAFETY: the CPU reported AVX2 (checked above).
            unsafe { large_prey_attack_avx2(&mut wide, &prey, 2.5, 0.7, &mut rw) };
            shake(&mut plain, &prey, 2.5, 0.7, &mut rp);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&wide), bits(&plain), "{dim}");
        }
    }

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
        // that is a shortcut (the centre bias of docs/paper-reading.md), so DOA gets close.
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
    fn early_stops_change_nothing() {
        for n in [2, 3, 30] {
            for prey_eval in [PreyEval::PerHunt, PreyEval::PerIteration] {
                crate::optim::testing::check_early_stops_change_nothing(|| {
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
