//! The hunt loop DOA and IDOA share: each dhole in turn chooses to explore
//! or to hunt (one draw), a hunt counts an evaluation of the prey, and the
//! dhole's move is built, costed, counted and selected. A move is costed
//! exactly only when it can change something (see [`Pack::bound`]).
//!
//! With a helper thread the moves of several dholes are built ahead and
//! costed on both threads while more are built, then counted and selected
//! in order (see [`hunt`]). Every
//! random draw, count and replacement happens as in a one-at-a-time run.

use super::helper::RING;
use super::{Evaluator, Handed, Rng};

/// Most moves built ahead of the one being selected (with a helper
/// thread): enough that the helper rarely runs out of moves to cost, few
/// enough that few are built from rows replaced meanwhile.
const AHEAD: usize = 24;
const _: () = assert!(AHEAD <= RING);

/// Rows of the population a move read besides its own.
pub type Reads = [Option<usize>; 2];

/// What one iteration of a dhole algorithm supplies to [`hunt`].
pub trait Pack {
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

/// Buffers for the moves [`hunt`] builds ahead, and the prey.
#[derive(Debug, Default)]
pub struct Moves {
    rows: Vec<f64>,
    prey: Vec<f64>,
    dim: usize,
}

impl Moves {
    /// Room for the moves of points of dimension `dim`.
    pub fn new(dim: usize) -> Moves {
        Moves {
            rows: vec![0.0; AHEAD * dim],
            prey: vec![0.0; dim],
            dim,
        }
    }

    /// The row of dhole i's move (rows are reused every [`AHEAD`] dholes).
    fn row(&mut self, i: usize) -> &mut [f64] {
        let k = i % AHEAD * self.dim;
        &mut self.rows[k..k + self.dim]
    }
}

/// A move built ahead: its choice, what it read, where it was handed
/// over, and the generator after its choice and after its build.
struct Built {
    hunts: bool,
    reads: Reads,
    handed: Handed,
    decided: Rng,
    built: Rng,
}

/// Every dhole of `pack` in turn; false when the budget ran out.
///
/// With a helper thread the moves of up to [`AHEAD`] dholes are built
/// ahead of the one being selected, each handed to the helper as it is
/// built, so that the helper costs them while the next are built; they
/// are counted and selected in order as their costs come back. A move
/// built from a row that an earlier move replaced is built again from the
/// same draws when its turn comes, and costed alone; should it then draw
/// differently (its draws depended on what it read), the moves after it
/// are dropped and built again too. The prey is handed over first, and
/// its cost taken back for the first hunt's build (then counted in that
/// hunt's turn; dropped if nobody hunts). The draws, evaluation counts and
/// replacements are those of one move at a time.
pub fn hunt(pack: &mut impl Pack, ev: &mut Evaluator, rng: &mut Rng, moves: &mut Moves) -> bool {
    let done = hunt_all(pack, ev, rng, moves);
    if !done {
        // Moves built ahead of the end are not needed.
        ev.settle();
    }
    done
}

fn hunt_all(pack: &mut impl Pack, ev: &mut Evaluator, rng: &mut Rng, moves: &mut Moves) -> bool {
    let n = pack.size();
    let prey = ev.hand(pack.prey(), f64::INFINITY);
    let ahead = if ev.has_helper() { AHEAD } else { 1 };
    let mut f_prey: Option<f64> = None;
    // Whether a hunt was selected (the first counts the prey's costing).
    let mut prey_counted = false;
    // Dhole i's move is plan[i % AHEAD] while i is in sel..built (None
    // otherwise).
    let mut plan: [Option<Built>; AHEAD] = std::array::from_fn(|_| None);
    let mut stale = [false; AHEAD];
    let (mut sel, mut built) = (0, 0);
    while sel < n {
        while built < n && built - sel < ahead {
            let hunts = pack.hunts(rng);
            if hunts && f_prey.is_none() {
                moves.prey.copy_from_slice(pack.prey());
                f_prey = Some(ev.take(prey, &mut moves.prey));
            }
            let m = build_move(pack, ev, built, hunts, f_prey, moves.row(built), rng);
            plan[built % AHEAD] = Some(m);
            stale[built % AHEAD] = false;
            built += 1;
        }
        let q = sel % AHEAD;
        let m = plan[q]
            .take()
            .expect("a move built for every dhole selected");
        if m.hunts {
            let f = f_prey.expect("costed for the first hunt");
            let counted = if !prey_counted {
                prey_counted = true;
                ev.record(&moves.prey, f)
            } else {
                pack.recount_prey(ev, &moves.prey, f)
            };
            if counted.is_none() {
                // One at a time the run stops at this prey count, before
                // the move's draws.
                *rng = m.decided;
                return false;
            }
        }
        // The cost, and the generator after the move's draws.
        let (cost, after) = if stale[q] {
            // Built again from the same draws over the rows as they are
            // now, and costed alone (the first costing is not counted).
            ev.drop_handed(m.handed);
            let mut again = m.decided.clone();
            pack.build(sel, m.hunts, f_prey, moves.row(sel), &mut again);
            let cost = ev.cost_now(moves.row(sel), pack.bound(sel));
            if again != m.built {
                // Its draws depended on what it read: the moves after it
                // started from the wrong generator.
                for d in sel + 1..built {
                    ev.drop_handed(plan[d % AHEAD].take().expect("built").handed);
                }
                built = sel + 1;
                *rng = again.clone();
            }
            (cost, again)
        } else {
            (ev.take(m.handed, moves.row(sel)), m.built)
        };
        if ev.record(moves.row(sel), cost).is_none() {
            *rng = after;
            return false;
        }
        if pack.select(sel, moves.row(sel), cost) {
            for d in sel + 1..built {
                let k = d % AHEAD;
                let p = plan[k].as_ref().expect("built");
                stale[k] |= p.reads.contains(&Some(sel));
            }
        }
        sel += 1;
    }
    if f_prey.is_none() {
        ev.drop_handed(prey);
    }
    true
}

/// Dhole `dhole`'s move into `point` after its choice, handed over as soon
/// as it is built.
fn build_move(
    pack: &impl Pack,
    ev: &Evaluator,
    dhole: usize,
    hunts: bool,
    f_prey: Option<f64>,
    point: &mut [f64],
    rng: &mut Rng,
) -> Built {
    let decided = rng.clone();
    let reads = pack.build(dhole, hunts, f_prey, point, rng);
    let handed = ev.hand(point, pack.bound(dhole));
    Built {
        hunts,
        reads,
        handed,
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

    fn greedy(size: usize) -> Box<dyn Optimizer> {
        Box::new(Greedy {
            size,
            pop: Vec::new(),
            fit: Vec::new(),
            prey: Vec::new(),
            moves: Moves::default(),
        })
    }

    #[test]
    fn moves_built_again_over_replaced_rows_change_nothing() {
        crate::optim::testing::check_shortcuts_change_nothing(|| greedy(5));
    }

    /// A pack larger than the moves built ahead, so that building waits for
    /// selection and rows are reused within an iteration.
    #[test]
    fn moves_built_further_ahead_than_fit_change_nothing() {
        crate::optim::testing::check_shortcuts_change_nothing(|| greedy(3 * AHEAD + 1));
    }
}
