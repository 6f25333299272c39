//! The Improved Dhole Optimization Algorithm of the planning paper
//! (section 3.2, Algorithm 1), read as docs/paper-reading.md fixes it:
//!
//! 1. Logistic-map initialisation (Eqs. 29-30): z' = 4 z (1 - z), a distinct
//!    seed per individual avoiding the map's fixed and pre-periodic points,
//!    500 discarded iterations, x = L + (U - L) z.
//! 2. Each iteration t: alpha_t = alpha0 * lambda^t; C = 1 - t/T; the
//!    exploration probability p_e of the stage table (Eq. 32: 0.8 / 0.6 /
//!    0.4 / 0.2 for the four quarters; piecewise constant).
//! 3. Chaotic prey (Eq. 31): prey = clip((X_best + X_L)/2 + alpha_t (2 xi -
//!    1)(U - L)) with xi the next vector of one running logistic sequence per
//!    dimension and X_L a random entry of the archive of per-iteration bests.
//! 4. Per individual: exploration (rand < p_e) towards a target, the prey
//!    with probability 0.6, else a random individual's historical best, with
//!    DOA's vocalisation (the search move X + C r (T - X) of Eq. 21 when
//!    PMN < 10, else the encircling move X - X_z + T of Eq. 23);
//!    exploitation: the DOA hunt, Q = 3 rand f_i / f(prey) (Eq. 25), Q > 2
//!    the large-prey attack (Eqs. 26-27), else Eq. 28.
//! 5. Clip, evaluate, greedy replacement; archive the iteration's best.
//!
//! Where the reading leaves a choice, the defaults were picked by measuring
//! on missions/paper.toml (terrain seeds 1-5, 12 500 evaluations;
//! `IdoaOptions` keeps the alternatives): the literal "search move only"
//! exploration and a "local step around the prey" for Q <= 2 both collapse
//! the population onto the prey and end in looping paths (median fitness
//! above 2000, against about 110 for DOA); keeping DOA's encircling move and
//! hunt, as "IDOA builds upon DOA" says, and drawing X_L from the last 5
//! iteration bests gave the best results there.
//!
//! Those results lean on DOA's pull towards the origin (Eq. 28 contracts
//! towards 0, and on the paper's map the origin is the corner next to the
//! start). On missions/paper-mirrored.toml, the same scenario mirrored
//! east-west, IDOA and DOA are an order of magnitude worse while PSO is not
//! (docs/reproducing.md). Translation-equivariant replacements for Eq. 28
//! (a local step around the prey or around X) removed the dependence but
//! were worse on both maps, so the reference form stays and the bias is
//! reported rather than hidden.
//!
//! f(prey) is evaluated once per iteration, on first use, and counted.

use super::doa::{hunting_time, large_prey_attack, prey_size, small_prey_step, PsForm};
use super::pack::{self, Pack};
use super::{argmin, Evaluator, Optimizer, Rng};
use rand::Rng as _;

/// The exploitation step when Q <= 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SmallPrey {
    /// prey + C (2 r - 1) (X - prey): a box around the prey that shrinks with
    /// the population's spread and with C ("a local step towards the prey";
    /// default).
    LocalStep,
    /// DOA's Eq. 28, (X - prey) ps + ps r X, which contracts towards the
    /// origin (kept for comparison; see the centre bias in
    /// docs/paper-reading.md).
    DoaReference,
}

/// The exploration move towards the chosen target (prey or another
/// individual's historical best).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExploreMove {
    /// DOA's search move X + C r (target - X) (Eq. 21).
    Search,
    /// DOA's vocalisation: the search move when PMN < 10, else the encircling
    /// move X - X_z + target (Eq. 23) with z a random other individual.
    Vocalise,
}

/// IDOA settings.
#[derive(Debug, Clone, Copy)]
pub struct IdoaOptions {
    /// Population size N.
    pub population: usize,
    /// Chaotic perturbation amplitude alpha0 (Table 3: 0.05).
    pub(crate) alpha0: f64,
    /// Its decay per iteration lambda (Table 3: 0.98; Table 1 says 0.96).
    pub(crate) lambda: f64,
    /// Probability of moving towards the prey when exploring (0.6).
    pub(crate) toward_prey: f64,
    /// Exploration probability per quarter of the run (Eq. 32).
    pub(crate) stages: [f64; 4],
    /// Exploitation step for small prey.
    pub small_prey: SmallPrey,
    /// Exploration move.
    pub explore_move: ExploreMove,
    /// Initialise with the logistic map (true, Eq. 30) or uniformly (false).
    pub(crate) chaotic_init: bool,
    /// X_L is drawn from the last `archive_window` per-iteration bests
    /// (0: the whole history).
    pub(crate) archive_window: usize,
    /// Logistic-map iterations discarded before use (500).
    pub(crate) burn_in: usize,
}

impl Default for IdoaOptions {
    fn default() -> Self {
        IdoaOptions {
            population: 50,
            alpha0: 0.05,
            lambda: 0.98,
            toward_prey: 0.6,
            stages: [0.8, 0.6, 0.4, 0.2],
            small_prey: SmallPrey::DoaReference,
            explore_move: ExploreMove::Vocalise,
            chaotic_init: true,
            archive_window: 5,
            burn_in: 500,
        }
    }
}

/// Eq. 32: the exploration probability at run progress p in [0, 1].
pub(crate) fn explore_probability(stages: &[f64; 4], p: f64) -> f64 {
    match p {
        p if p <= 0.25 => stages[0],
        p if p <= 0.5 => stages[1],
        p if p <= 0.75 => stages[2],
        _ => stages[3],
    }
}

/// One logistic-map sequence z' = 4 z (1 - z) (Eq. 29 with mu = 4).
#[derive(Debug, Clone)]
pub(crate) struct Logistic {
    z: f64,
}

/// Seeds at (or within 1e-3 of) these points reach the fixed point 0 or
/// the fixed point 3/4 in a few steps, or are fixed points themselves.
const BAD_SEEDS: [f64; 5] = [0.0, 0.25, 0.5, 0.75, 1.0];

impl Logistic {
    /// A sequence from a random seed in (0, 1) away from the bad points,
    /// with `burn_in` iterations discarded.
    pub fn new(rng: &mut Rng, burn_in: usize) -> Logistic {
        let mut l = Logistic { z: good_seed(rng) };
        for _ in 0..burn_in {
            l.step(rng);
        }
        l
    }

    /// The next value in (0, 1). In floating point an orbit can collapse
    /// onto a fixed point; it is then reseeded so the sequence stays chaotic.
    pub fn step(&mut self, rng: &mut Rng) -> f64 {
        self.z = 4.0 * self.z * (1.0 - self.z);
        if BAD_SEEDS.iter().any(|b| (self.z - b).abs() < 1e-12) {
            self.z = good_seed(rng);
        }
        self.z
    }
}

fn good_seed(rng: &mut Rng) -> f64 {
    loop {
        let z: f64 = rng.random();
        if BAD_SEEDS.iter().all(|b| (z - b).abs() > 1e-3) {
            return z;
        }
    }
}

/// The IDOA optimizer.
pub struct Idoa {
    opts: IdoaOptions,
    pop: Vec<Vec<f64>>,
    fit: Vec<f64>,
    chaos: Vec<Logistic>,
    /// Per-iteration bests, flat (dimension d each), oldest first.
    archive: Vec<f64>,
    /// Buffers for the moves of a hunt.
    moves: pack::Moves,
    prey: Vec<f64>,
    span: Vec<f64>,
}

impl Idoa {
    /// IDOA with the given settings.
    pub fn new(opts: IdoaOptions) -> Idoa {
        Idoa {
            opts,
            pop: Vec::new(),
            fit: Vec::new(),
            chaos: Vec::new(),
            archive: Vec::new(),
            moves: pack::Moves::default(),
            prey: Vec::new(),
            span: Vec::new(),
        }
    }
}

/// One iteration: the pack and its settings.
struct Round<'a> {
    idoa: &'a mut Idoa,
    c: f64,
    p_explore: f64,
    pmn: f64,
    ps: f64,
}

/// Steps 4-5, the hunt loop (see [`pack::hunt`]); f(prey) is evaluated
/// on the iteration's first hunt.
impl Pack for Round<'_> {
    fn size(&self) -> usize {
        self.idoa.pop.len()
    }

    /// Explore with probability p_e, else hunt.
    fn hunts(&self, rng: &mut Rng) -> bool {
        rng.random::<f64>() >= self.p_explore
    }

    fn prey(&self) -> &[f64] {
        &self.idoa.prey
    }

    /// f(prey) is evaluated once per iteration.
    fn recount_prey(&mut self, _: &mut Evaluator, _: &[f64], f: f64) -> Option<f64> {
        Some(f)
    }

    fn build(&self, i: usize, hunts: bool, f_prey: Option<f64>, trial: &mut [f64], rng: &mut Rng) {
        let d = &*self.idoa;
        let n = d.pop.len();
        trial.copy_from_slice(&d.pop[i]);
        if !hunts {
            let target = if rng.random::<f64>() < d.opts.toward_prey {
                &d.prey
            } else {
                let k = rng.random_range(0..n);
                &d.pop[k]
            };
            if d.opts.explore_move == ExploreMove::Vocalise && self.pmn >= 10.0 {
                let z = super::doa::other_index(rng, n, i);
                for ((x, xz), p) in trial.iter_mut().zip(&d.pop[z]).zip(target) {
                    *x = *x - xz + p;
                }
            } else {
                for (x, p) in trial.iter_mut().zip(target) {
                    *x += self.c * rng.random::<f64>() * (p - *x);
                }
            }
            return;
        }
        let fp = f_prey.expect("the prey is costed before a hunt");
        let q = prey_size(d.fit[i], fp, rng);
        if q > 2.0 {
            large_prey_attack(trial, &d.prey, q, self.ps, rng);
        } else {
            match d.opts.small_prey {
                SmallPrey::LocalStep => {
                    for (x, p) in trial.iter_mut().zip(&d.prey) {
                        *x = p + self.c * (2.0 * rng.random::<f64>() - 1.0) * (*x - p);
                    }
                }
                SmallPrey::DoaReference => small_prey_step(trial, &d.prey, self.ps, rng),
            }
        }
    }

    /// A move changes only the dhole it would replace.
    fn bound(&self, i: usize) -> f64 {
        self.idoa.fit[i]
    }

    /// Greedy replacement.
    fn select(&mut self, i: usize, x: &[f64], f: f64) {
        let d = &mut *self.idoa;
        pack::replace_if_better(&mut d.pop, &mut d.fit, i, x, f)
    }
}

impl Optimizer for Idoa {
    fn name(&self) -> &'static str {
        "idoa"
    }

    fn init(&mut self, ev: &mut Evaluator, rng: &mut Rng) {
        let lo = ev.problem().lower().to_vec();
        let hi = ev.problem().upper().to_vec();
        let d = lo.len();
        self.span = lo.iter().zip(&hi).map(|(l, h)| h - l).collect();
        for _ in 0..self.opts.population {
            // Eq. 30 with one chaotic sequence per individual, seeded apart.
            let mut seq = Logistic::new(rng, self.opts.burn_in);
            let mut x: Vec<f64> = if self.opts.chaotic_init {
                (0..d)
                    .map(|j| lo[j] + self.span[j] * seq.step(rng))
                    .collect()
            } else {
                super::uniform_point(rng, &lo, &hi)
            };
            let Some(f) = ev.eval(&mut x) else { break };
            self.pop.push(x);
            self.fit.push(f);
        }
        if self.pop.is_empty() {
            return;
        }
        self.chaos = (0..d)
            .map(|_| Logistic::new(rng, self.opts.burn_in))
            .collect();
        self.archive.extend_from_slice(&self.pop[argmin(&self.fit)]);
        self.moves = pack::Moves::new(d);
        self.prey = vec![0.0; d];
    }

    fn iterate(&mut self, t: usize, ev: &mut Evaluator, rng: &mut Rng) {
        if self.pop.len() < 2 {
            return;
        }
        let progress = ev.progress();
        let alpha = self.opts.alpha0 * self.opts.lambda.powi(t as i32);
        let c = 1.0 - progress;
        let p_explore = explore_probability(&self.opts.stages, progress);
        let pmn = (rng.random::<f64>() * 15.0 + 5.0).round();
        let ps = hunting_time(PsForm::Squared, pmn, rng.random::<f64>());

        let d = self.prey.len();
        let len = self.archive.len() / d;
        let from = match self.opts.archive_window {
            0 => 0,
            w => len.saturating_sub(w),
        };
        let k = rng.random_range(from..len);
        let local = &self.archive[k * d..(k + 1) * d];
        let best = ev.best_x();
        for (j, prey) in self.prey.iter_mut().enumerate() {
            let xi = self.chaos[j].step(rng);
            *prey = 0.5 * (best[j] + local[j]) + alpha * (2.0 * xi - 1.0) * self.span[j];
        }
        super::clamp(&mut self.prey, ev.problem().lower(), ev.problem().upper());

        let mut moves = std::mem::take(&mut self.moves);
        let mut round = Round {
            idoa: self,
            c,
            p_explore,
            pmn,
            ps,
        };
        let finished = pack::hunt(&mut round, ev, rng, &mut moves);
        self.moves = moves;
        if !finished {
            return;
        }
        let best = argmin(&self.fit);
        self.archive.extend_from_slice(&self.pop[best]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::check_on_spheres;

    #[test]
    fn converges_on_spheres_within_budget_and_bounds() {
        // From ~3e4 at the start; the shifted 10D sphere is the harder case
        // (the DOA family converges faster towards the origin: its centre bias).
        check_on_spheres(
            || {
                Box::new(Idoa::new(IdoaOptions {
                    population: 30,
                    ..Default::default()
                }))
            },
            1e-3,
            5.0,
        );
    }

    #[test]
    fn stage_table_is_piecewise_constant() {
        let s = [0.8, 0.6, 0.4, 0.2];
        assert_eq!(explore_probability(&s, 0.0), 0.8);
        assert_eq!(explore_probability(&s, 0.25), 0.8);
        assert_eq!(explore_probability(&s, 0.26), 0.6);
        assert_eq!(explore_probability(&s, 0.74), 0.4);
        assert_eq!(explore_probability(&s, 0.9), 0.2);
    }

    /// Small populations too, where a move often reads the row just
    /// replaced.
    #[test]
    fn early_stops_change_nothing() {
        for population in [2, 3, 5, 50] {
            crate::optim::testing::check_early_stops_change_nothing(|| {
                Box::new(Idoa::new(IdoaOptions {
                    population,
                    ..Default::default()
                }))
            });
        }
    }

    #[test]
    fn logistic_sequence_stays_in_open_unit_interval() {
        let mut rng = crate::optim::rng(5);
        let mut l = Logistic::new(&mut rng, 500);
        for _ in 0..100_000 {
            let z = l.step(&mut rng);
            assert!(z > 0.0 && z < 1.0);
        }
    }
}
