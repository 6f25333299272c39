//! The hunt loop DOA and IDOA share: each dhole in turn chooses to explore
//! or to hunt (one draw), a hunt counts an evaluation of the prey, and the
//! dhole's move is built, costed, counted and selected. A move is costed
//! exactly only when it can change something (see [`Pack::bound`]).

use super::{Evaluator, Rng};

/// What one iteration of a dhole algorithm supplies to [`hunt`].
pub(crate) trait Pack {
    /// Number of dholes.
    fn size(&self) -> usize;
    /// A dhole's choice, one draw: true to hunt.
    fn hunts(&self, rng: &mut Rng) -> bool;
    /// The point the iteration's hunts go after (the same all iteration).
    fn prey(&self) -> &[f64];
    /// Count the evaluation of a hunt after the first of the iteration,
    /// whose prey (`prey`, repaired) was costed f at the first; None once
    /// the budget is spent. (The first hunt's is counted as any other.)
    fn recount_prey(&mut self, ev: &mut Evaluator, prey: &[f64], f: f64) -> Option<f64>;
    /// Dhole i's move into `trial` after its choice (`f_prey` is known when
    /// it hunts).
    fn build(&self, i: usize, hunts: bool, f_prey: Option<f64>, trial: &mut [f64], rng: &mut Rng);
    /// The cost a move of dhole i must beat to change anything; a move
    /// costing at least this much is only counted.
    fn bound(&self, i: usize) -> f64;
    /// Greedy selection of move x of cost f for dhole i.
    fn select(&mut self, i: usize, x: &[f64], f: f64);
}

/// Greedy replacement of dhole i (row of `pop`, cost in `fit`) by move x of
/// cost f when it is better.
pub(crate) fn replace_if_better(
    pop: &mut [Vec<f64>],
    fit: &mut [f64],
    i: usize,
    x: &[f64],
    f: f64,
) {
    if f < fit[i] {
        fit[i] = f;
        pop[i].copy_from_slice(x);
    }
}

/// The buffers of [`hunt`]: a dhole's move and the repaired prey.
#[derive(Debug, Default)]
pub(crate) struct Moves {
    trial: Vec<f64>,
    prey: Vec<f64>,
}

impl Moves {
    /// Room for points of dimension `dim`.
    pub fn new(dim: usize) -> Moves {
        Moves {
            trial: vec![0.0; dim],
            prey: vec![0.0; dim],
        }
    }
}

/// Every dhole of `pack` in turn; false when the budget ran out. The prey
/// is evaluated at the iteration's first hunt (and counted again at each
/// later one as [`Pack::recount_prey`] says); nothing is evaluated for it
/// if nobody hunts.
pub(crate) fn hunt(
    pack: &mut impl Pack,
    ev: &mut Evaluator,
    rng: &mut Rng,
    moves: &mut Moves,
) -> bool {
    let mut f_prey: Option<f64> = None;
    for i in 0..pack.size() {
        let hunts = pack.hunts(rng);
        if hunts {
            let counted = match f_prey {
                None => {
                    moves.prey.copy_from_slice(pack.prey());
                    let f = ev.eval(&mut moves.prey);
                    f_prey = f;
                    f
                }
                Some(f) => pack.recount_prey(ev, &moves.prey, f),
            };
            if counted.is_none() {
                return false;
            }
        }
        pack.build(i, hunts, f_prey, &mut moves.trial, rng);
        let Some(f) = ev.eval_below(&mut moves.trial, pack.bound(i)) else {
            return false;
        };
        pack.select(i, &moves.trial, f);
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{uniform_point, Optimizer};
    use rand::Rng as _;

    /// A pack whose exploring moves make one or two draws per coordinate by
    /// the last bit of the row they read, so the draws depend on earlier
    /// replacements.
    struct Greedy {
        size: usize,
        pop: Vec<Vec<f64>>,
        fit: Vec<f64>,
        prey: Vec<f64>,
        moves: Moves,
    }

    impl Pack for Greedy {
        fn size(&self) -> usize {
            self.pop.len()
        }
        fn hunts(&self, rng: &mut Rng) -> bool {
            rng.random::<f64>() < 0.3
        }
        fn prey(&self) -> &[f64] {
            &self.prey
        }
        fn recount_prey(&mut self, _: &mut Evaluator, _: &[f64], f: f64) -> Option<f64> {
            Some(f)
        }
        fn build(
            &self,
            i: usize,
            hunts: bool,
            f_prey: Option<f64>,
            trial: &mut [f64],
            rng: &mut Rng,
        ) {
            trial.copy_from_slice(&self.pop[i]);
            if hunts {
                let step = f_prey.expect("costed").sqrt().min(1.0);
                for x in trial.iter_mut() {
                    *x -= step * rng.random::<f64>() * x.signum();
                }
                return;
            }
            let k = rng.random_range(0..self.pop.len());
            let draws = 1 + (self.pop[k][0].to_bits() & 1) as usize;
            for x in trial.iter_mut() {
                for _ in 0..draws {
                    *x += 0.5 * (self.pop[k][0] - *x) * rng.random::<f64>();
                }
            }
        }
        fn bound(&self, i: usize) -> f64 {
            self.fit[i]
        }
        fn select(&mut self, i: usize, x: &[f64], f: f64) {
            replace_if_better(&mut self.pop, &mut self.fit, i, x, f)
        }
    }

    impl Optimizer for Greedy {
        fn name(&self) -> &'static str {
            "greedy"
        }
        fn init(&mut self, ev: &mut Evaluator, rng: &mut Rng) {
            let (lo, hi) = (ev.problem().lower().to_vec(), ev.problem().upper().to_vec());
            self.moves = Moves::new(lo.len());
            for _ in 0..self.size {
                let mut x = uniform_point(rng, &lo, &hi);
                let Some(f) = ev.eval(&mut x) else { return };
                self.pop.push(x);
                self.fit.push(f);
            }
        }
        fn iterate(&mut self, _t: usize, ev: &mut Evaluator, rng: &mut Rng) {
            self.prey.clone_from(&self.pop[0]);
            let mut moves = std::mem::take(&mut self.moves);
            hunt(self, ev, rng, &mut moves);
            self.moves = moves;
        }
    }

    fn greedy_pack(size: usize) -> Greedy {
        Greedy {
            size,
            pop: Vec::new(),
            fit: Vec::new(),
            prey: Vec::new(),
            moves: Moves::default(),
        }
    }

    fn greedy(size: usize) -> Box<dyn Optimizer> {
        Box::new(greedy_pack(size))
    }

    #[test]
    fn early_stops_change_nothing() {
        crate::optim::testing::check_early_stops_change_nothing(|| greedy(5));
    }

    #[test]
    fn an_iteration_counts_each_move_and_the_prey_once() {
        let p = crate::optim::testing::Sphere::new(3, 1.0, 10.0);
        let mut ev = Evaluator::new(&p, 1000);
        let mut rng = crate::optim::rng(3);
        let mut g = greedy_pack(7);
        g.init(&mut ev, &mut rng);
        let before = ev.evals();
        g.iterate(0, &mut ev, &mut rng);
        // Seven moves, and the prey once if anybody hunted.
        let used = ev.evals() - before;
        assert!(used == 7 || used == 8, "{used}");
    }
}
