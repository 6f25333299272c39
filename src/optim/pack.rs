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
/// dropped, with the moves after it, and built again: the draws,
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
        // The window's move k (dhole i + k) after its choice, handed over
        // as soon as it is built.
        let build = |k: usize, hunts: bool, point: &mut [f64], rng: &mut Rng| {
            let decided = rng.clone();
            let reads = pack.build(i + k, hunts, f_prey, point, rng);
            let bound = pack.bound(i + k);
            ev.hand_over(k, point, bound);
            Built {
                hunts,
                reads,
                bound,
                decided,
                built: rng.clone(),
            }
        };
        let first = build(0, hunts, points[0], rng);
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
            plan[len] = build(len, hunts, points[len], rng);
            len += 1;
        }
        let mut bounds = [0.0; WINDOW];
        for (b, m) in bounds.iter_mut().zip(&plan[..len]) {
            *b = m.bound;
        }
        let mut costs = [0.0; WINDOW];
        ev.cost_handed(&mut points[..len], &bounds[..len], &mut costs[..len]);
        let mut j = 0;
        while j < len {
            let m = &plan[j];
            if j > 0 && m.hunts && pack.count_prey(ev, f_prey).is_none() {
                // One at a time the run stops at this prey count, before
                // the move's draws.
                *rng = m.decided.clone();
                return false;
            }
            if ev.record(points[j], costs[j]).is_none() {
                *rng = m.built.clone();
                return false;
            }
            if pack.select(i + j, points[j], costs[j]) {
                let row = Some(i + j);
                if let Some(k) = (j + 1..len).find(|&k| plan[k].reads.contains(&row)) {
                    len = k;
                }
            }
            j += 1;
        }
        *rng = plan[len - 1].built.clone();
        i += len;
    }
    true
}
