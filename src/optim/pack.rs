//! The hunt loop DOA and IDOA share: each dhole in turn chooses to explore
//! or to hunt (one draw), a hunt counts an evaluation of the prey, and the
//! dhole's move is built, costed, counted and selected. A move is costed
//! exactly only when it can change something (see [`Pack::bound`]).
//!
//! With a helper thread the next dhole's move is built and costed together
//! with this one's and counted after it, and built again when this one's
//! replacement changed a row it read. Every random draw, count and
//! replacement happens as in a one-at-a-time run.

use super::{Evaluator, Rng};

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

/// Every dhole of `pack` in turn, with `a` and `b` as move buffers; false
/// when the budget ran out.
pub fn hunt(
    pack: &mut impl Pack,
    ev: &mut Evaluator,
    rng: &mut Rng,
    a: &mut [f64],
    b: &mut [f64],
) -> bool {
    let n = pack.size();
    let mut f_prey: Option<f64> = None;
    let mut i = 0;
    while i < n {
        let hunts = pack.hunts(rng);
        if hunts {
            let Some(f) = pack.count_prey(ev, f_prey) else {
                return false;
            };
            f_prey = Some(f);
        }
        pack.build(i, hunts, f_prey, a, rng);
        let before = rng.clone();
        let ahead = ev.has_helper() && i + 1 < n;
        let b_hunts = ahead && pack.hunts(rng);
        if !ahead || (b_hunts && f_prey.is_none()) {
            *rng = before;
            let Some(f) = ev.eval_below(a, pack.bound(i)) else {
                return false;
            };
            pack.select(i, a, f);
            i += 1;
            continue;
        }
        let decided = rng.clone();
        let reads = pack.build(i + 1, b_hunts, f_prey, b, rng);
        let (fa, fb) = ev.cost_two(a, b, [pack.bound(i), pack.bound(i + 1)]);
        if ev.record(a, fa).is_none() {
            *rng = before;
            return false;
        }
        if pack.select(i, a, fa) && reads.contains(&Some(i)) {
            *rng = before;
            i += 1;
            continue;
        }
        if b_hunts && pack.count_prey(ev, f_prey).is_none() {
            // One at a time the run stops at this prey count, before the
            // rest of the move's draws.
            *rng = decided;
            return false;
        }
        let Some(fb) = ev.record(b, fb) else {
            return false;
        };
        pack.select(i + 1, b, fb);
        i += 2;
    }
    true
}
