//! The hunt loop DOA and IDOA share: each dhole in turn chooses to explore
//! or to hunt (one draw), a hunt counts an evaluation of the prey, and the
//! dhole's move is built, costed, counted and selected. A move is costed
//! exactly only when it can change something (see [`Pack::bound`]).
//!
//! With a helper thread the moves of several dholes are built ahead, costed
//! together on both threads and counted in order (see [`hunt`]). Every
//! random draw, count and replacement happens as in a one-at-a-time run.

use super::{window_rows, Evaluator, Rng, WINDOW};

/// Rows of the population a move read besides its own.
pub type Reads = [Option<usize>; 2];

/// What one iteration of a dhole algorithm supplies to [`hunt`].
pub trait Pack {
    /// Number of dholes.
    fn size(&self) -> usize;
    /// A dhole's choice, one draw: true to hunt.
    fn hunts(&self, rng: &mut Rng) -> bool;
    /// Count an evaluation of the prey for a hunt, costing it when `known`
    /// is None; None once the budget is spent.
    fn count_prey(&mut self, ev: &mut Evaluator, known: Option<f64>) -> Option<f64>;
    /// Dhole i's move into `trial` after its choice (`f_prey` is known when
    /// it hunts), and the other rows it read.
    fn build(
        &self,
        i: usize,
        hunts: bool,
        f_prey: Option<f64>,
        trial: &mut [f64],
        rng: &mut Rng,
    ) -> Reads;
    /// The cost a move of dhole i must beat to change anything; a move
    /// costing at least this much is only counted.
    fn bound(&self, i: usize) -> f64;
    /// Greedy selection of move x of cost f for dhole i; true if x
    /// replaced the dhole.
    fn select(&mut self, i: usize, x: &[f64], f: f64) -> bool;
}

/// Greedy replacement of dhole i (row of `pop`, cost in `fit`) by move x of
/// cost f when it is better; true if it was.
pub fn replace_if_better(
    pop: &mut [Vec<f64>],
    fit: &mut [f64],
    i: usize,
    x: &[f64],
    f: f64,
) -> bool {
    if f < fit[i] {
        fit[i] = f;
        pop[i].copy_from_slice(x);
        true
    } else {
        false
    }
}

/// Buffers for the moves [`hunt`] builds ahead.
#[derive(Debug, Default)]
pub struct Moves {
    rows: Vec<f64>,
    dim: usize,
}

impl Moves {
    /// Room for the moves of points of dimension `dim`.
    pub fn new(dim: usize) -> Moves {
        Moves {
            rows: vec![0.0; WINDOW * dim],
            dim,
        }
    }
}

/// A move built ahead: its choice, what it read, its bound, and the
/// generator after its choice and after its build.
#[derive(Clone)]
struct Built {
    hunts: bool,
    reads: Reads,
    bound: f64,
    decided: Rng,
    built: Rng,
}

/// Every dhole of `pack` in turn; false when the budget ran out.
///
/// With a helper thread the moves of up to [`WINDOW`] dholes are built
/// first, each handed to the helper as it is built, and costed on both
/// threads, then counted and selected in order.
/// A move built from a row that an earlier move of the window replaced is
/// built again from the same draws when its turn comes, and costed alone;
/// should it then draw differently (its draws depended on what it read),
/// the moves after it are dropped and built again too. The draws,
/// evaluation counts and replacements are those of one move at a time.
pub fn hunt(pack: &mut impl Pack, ev: &mut Evaluator, rng: &mut Rng, moves: &mut Moves) -> bool {
    let n = pack.size();
    let window = if ev.has_helper() { WINDOW } else { 1 };
    let dim = moves.dim;
    let mut f_prey: Option<f64> = None;
    let mut i = 0;
    while i < n {
        // The first move's choice, and the prey's count for a hunt, come
        // before anything else, as one at a time.
        let hunts = pack.hunts(rng);
        if hunts {
            let Some(f) = pack.count_prey(ev, f_prey) else {
                return false;
            };
            f_prey = Some(f);
        }
        let mut points = window_rows(&mut moves.rows, dim);
        // The window's move k is dhole i + k's, point k of the batch.
        let first = build_move(pack, ev, [i, 0], hunts, f_prey, points[0], rng);
        let mut plan: [Built; WINDOW] = std::array::from_fn(|_| first.clone());
        let mut len = 1;
        // Further moves, up to one that would hunt before the prey is
        // costed (that count must come first).
        while len < window && i + len < n {
            let before = rng.clone();
            let hunts = pack.hunts(rng);
            if hunts && f_prey.is_none() {
                *rng = before;
                break;
            }
            plan[len] = build_move(pack, ev, [i + len, len], hunts, f_prey, points[len], rng);
            len += 1;
        }
        let mut bounds = [0.0; WINDOW];
        for (b, m) in bounds.iter_mut().zip(&plan[..len]) {
            *b = m.bound;
        }
        let mut costs = [0.0; WINDOW];
        ev.cost_handed(&mut points[..len], &bounds[..len], &mut costs[..len]);
        // Moves built from a row an earlier move of the window replaced.
        let mut stale = [false; WINDOW];
        let mut j = 0;
        while j < len {
            if j > 0 && plan[j].hunts && pack.count_prey(ev, f_prey).is_none() {
                // One at a time the run stops at this prey count, before
                // the move's draws.
                *rng = plan[j].decided.clone();
                return false;
            }
            if stale[j] {
                // Built again from the same draws over the rows as they are
                // now, and costed alone (the first costing is not counted).
                let mut decided = plan[j].decided.clone();
                let again = build_move(
                    &*pack,
                    ev,
                    [i + j, 0],
                    plan[j].hunts,
                    f_prey,
                    points[j],
                    &mut decided,
                );
                ev.cost_handed(&mut points[j..=j], &[again.bound], &mut costs[j..=j]);
                if again.built != plan[j].built {
                    // Its draws depended on what it read: the moves after
                    // it started from the wrong generator.
                    len = j + 1;
                }
                plan[j] = again;
            }
            if ev.record(points[j], costs[j]).is_none() {
                *rng = plan[j].built.clone();
                return false;
            }
            if pack.select(i + j, points[j], costs[j]) {
                let row = Some(i + j);
                for k in j + 1..len {
                    stale[k] |= plan[k].reads.contains(&row);
                }
            }
            j += 1;
        }
        *rng = plan[len - 1].built.clone();
        i += len;
    }
    true
}

/// Dhole `dhole`'s move into `point` after its choice, handed over as
/// point `slot` of the batch as soon as it is built.
fn build_move(
    pack: &impl Pack,
    ev: &Evaluator,
    [dhole, slot]: [usize; 2],
    hunts: bool,
    f_prey: Option<f64>,
    point: &mut [f64],
    rng: &mut Rng,
) -> Built {
    let decided = rng.clone();
    let reads = pack.build(dhole, hunts, f_prey, point, rng);
    let bound = pack.bound(dhole);
    ev.hand_over(slot, point, bound);
    Built {
        hunts,
        reads,
        bound,
        decided,
        built: rng.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::{uniform_point, Optimizer};
    use rand::Rng as _;

    /// A pack whose exploring moves make one or two draws per coordinate by
    /// the last bit of the row they read: a move built again over a
    /// replaced row then often changes the generator for every move after
    /// it.
    struct Greedy {
        pop: Vec<Vec<f64>>,
        fit: Vec<f64>,
        moves: Moves,
    }

    impl Pack for Greedy {
        fn size(&self) -> usize {
            self.pop.len()
        }
        fn hunts(&self, rng: &mut Rng) -> bool {
            rng.random::<f64>() < 0.3
        }
        fn count_prey(&mut self, ev: &mut Evaluator, known: Option<f64>) -> Option<f64> {
            if known.is_some() {
                return known;
            }
            let mut prey = self.pop[0].clone();
            ev.eval(&mut prey)
        }
        fn build(
            &self,
            i: usize,
            hunts: bool,
            f_prey: Option<f64>,
            trial: &mut [f64],
            rng: &mut Rng,
        ) -> Reads {
            trial.copy_from_slice(&self.pop[i]);
            if hunts {
                let step = f_prey.expect("costed").sqrt().min(1.0);
                for x in trial.iter_mut() {
                    *x -= step * rng.random::<f64>() * x.signum();
                }
                return [None, None];
            }
            let k = rng.random_range(0..self.pop.len());
            let draws = 1 + (self.pop[k][0].to_bits() & 1) as usize;
            for x in trial.iter_mut() {
                for _ in 0..draws {
                    *x += 0.5 * (self.pop[k][0] - *x) * rng.random::<f64>();
                }
            }
            [Some(k), None]
        }
        fn bound(&self, i: usize) -> f64 {
            self.fit[i]
        }
        fn select(&mut self, i: usize, x: &[f64], f: f64) -> bool {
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
            for _ in 0..5 {
                let mut x = uniform_point(rng, &lo, &hi);
                let Some(f) = ev.eval(&mut x) else { return };
                self.pop.push(x);
                self.fit.push(f);
            }
        }
        fn iterate(&mut self, _t: usize, ev: &mut Evaluator, rng: &mut Rng) {
            let mut moves = std::mem::take(&mut self.moves);
            hunt(self, ev, rng, &mut moves);
            self.moves = moves;
        }
    }

    #[test]
    fn moves_built_again_over_replaced_rows_change_nothing() {
        crate::optim::testing::check_shortcuts_change_nothing(|| {
            Box::new(Greedy {
                pop: Vec::new(),
                fit: Vec::new(),
                moves: Moves::default(),
            })
        });
    }
}
