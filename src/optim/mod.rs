//! Optimizers and the loop that runs them.
//!
//! Three separate things, as in argmin: the [`Problem`] (bounds, repair,
//! cost), the [`Optimizer`] (one iteration at a time), and [`run`], which
//! owns the loop, the evaluation budget, the convergence trace and progress
//! reporting. Every cost evaluation goes through [`Evaluator`], which counts
//! it and refuses to go past the budget, so all algorithms are compared at
//! exactly the same number of evaluations.

pub mod aco;
pub mod doa;
pub mod ga;
pub mod helper;
pub mod idoa;
mod pack;
pub mod polish;
pub mod pso;
pub mod random;
pub mod testfns;

use helper::Helper;
use rand::SeedableRng;

/// The seedable generator every run uses (PCG 64-bit MCG: fast, small
/// state, and stable across rand versions).
pub type Rng = rand_pcg::Pcg64Mcg;

/// A generator from a user seed.
pub fn rng(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// Most candidates GA, ACO_R and PSO build ahead of their costs as one
/// batch, for a run with a helper thread (at most [`helper::MAX_BATCH`];
/// DOA and IDOA build ahead without batches, see [`pack::hunt`]). Longer windows
/// leave the threads waiting for each other less often; 16 rather than 8
/// took ACO_R's run from 35.1 to 32.7 ms and IDOA's from 27.2 to 26.3
/// once moves built over a replaced row were no longer dropped with all
/// those after them (see [`pack::hunt`]).
pub(crate) const WINDOW: usize = 16;

/// The first [`WINDOW`] rows of `rows` (each `dim` long), empty slices
/// past its end: the candidates of one window, for
/// [`Evaluator::cost_handed`].
fn window_rows(rows: &mut [f64], dim: usize) -> [&mut [f64]; WINDOW] {
    let mut it = rows.chunks_exact_mut(dim);
    std::array::from_fn(|_| it.next().unwrap_or_default())
}

/// Scratch numbers for evaluations (see [`Problem::cost_below_in`]): each
/// thread that evaluates keeps one, so that no evaluation allocates or
/// clears memory of its own.
#[derive(Debug, Default)]
pub struct Workspace(Vec<f64>);

impl Workspace {
    /// The first `len` numbers, holding whatever the last evaluation left
    /// there (zeros on first use).
    pub fn scratch(&mut self, len: usize) -> &mut [f64] {
        if self.0.len() < len {
            self.0.resize(len, 0.0);
        }
        &mut self.0[..len]
    }
}

/// A box-bounded minimisation problem.
pub trait Problem: Sync {
    /// Number of decision variables.
    fn dim(&self) -> usize;
    /// Lower bounds, one per variable.
    fn lower(&self) -> &[f64];
    /// Upper bounds, one per variable.
    fn upper(&self) -> &[f64];
    /// Make x feasible in place before evaluation (the kept vector is the
    /// repaired one). The default only clamps to the bounds.
    fn repair(&self, x: &mut [f64]) {
        clamp(x, self.lower(), self.upper());
    }
    /// Cost to minimise.
    fn cost(&self, x: &[f64]) -> f64;
    /// The cost of x when it is below `bound`; otherwise any value from
    /// `bound` up to the cost. An optimizer that keeps a candidate only if
    /// it beats a known cost passes that cost, so the problem may stop
    /// evaluating a candidate once it is sure to lose. The default
    /// computes the whole cost.
    fn cost_below(&self, x: &[f64], bound: f64) -> f64 {
        let _ = bound;
        self.cost(x)
    }
    /// [`Problem::cost_below`] with scratch memory the caller keeps from
    /// one evaluation to the next (the same result). The default does not
    /// use it.
    fn cost_below_in(&self, x: &[f64], bound: f64, work: &mut Workspace) -> f64 {
        let _ = work;
        self.cost_below(x, bound)
    }
}

/// Clamp each variable into its bounds.
pub fn clamp(x: &mut [f64], lower: &[f64], upper: &[f64]) {
    for ((v, lo), hi) in x.iter_mut().zip(lower).zip(upper) {
        // NaN from a degenerate move goes to the lower bound rather than
        // poisoning the population.
        *v = if v.is_nan() { *lo } else { v.clamp(*lo, *hi) };
    }
}

/// Repair x in place and return its cost below `bound` (see
/// [`Problem::cost_below`]), NaN counted as +inf.
fn repaired_cost(problem: &dyn Problem, x: &mut [f64], bound: f64, work: &mut Workspace) -> f64 {
    problem.repair(x);
    let f = problem.cost_below_in(x, bound, work);
    if f.is_nan() {
        f64::INFINITY
    } else {
        f
    }
}

/// Counts evaluations against a budget and tracks the best point.
pub struct Evaluator<'a> {
    problem: &'a dyn Problem,
    helper: Option<&'a Helper>,
    budget: u64,
    evals: u64,
    best: f64,
    best_x: Vec<f64>,
    /// Best-so-far after each evaluation (len = evals).
    trace: Vec<f64>,
    /// This thread's scratch for evaluations.
    work: Workspace,
    /// Scratch of a point's length, for points this thread costs for the
    /// helper.
    spare: Vec<f64>,
}

/// A point handed over with [`Evaluator::hand`], to take back with
/// [`Evaluator::take`].
#[derive(Debug, Clone, Copy)]
pub struct Handed {
    /// Its ticket with a helper thread.
    ticket: u64,
    /// The bound it is costed below, raised to the best cost then.
    bound: f64,
}

impl<'a> Evaluator<'a> {
    /// One without a helper, for the optimizers' unit tests.
    #[cfg(test)]
    fn new(problem: &'a dyn Problem, budget: u64) -> Self {
        Evaluator::helped(problem, budget, None)
    }

    fn helped(problem: &'a dyn Problem, budget: u64, helper: Option<&'a Helper>) -> Self {
        Evaluator {
            problem,
            helper,
            budget,
            evals: 0,
            best: f64::INFINITY,
            best_x: vec![0.0; problem.dim()],
            trace: Vec::with_capacity(budget as usize),
            work: Workspace::default(),
            spare: vec![0.0; problem.dim()],
        }
    }

    /// The problem (bounds, dimension).
    pub fn problem(&self) -> &dyn Problem {
        self.problem
    }

    /// Repair x in place and return its cost; None once the budget is spent
    /// (x is then left as it was).
    pub fn eval(&mut self, x: &mut [f64]) -> Option<f64> {
        self.eval_below(x, f64::INFINITY)
    }

    /// [`Evaluator::eval`] for a candidate that matters only if it costs
    /// less than `bound`: the cost is exact when below it, otherwise some
    /// value from `bound` up (see [`Problem::cost_below`]). Such an
    /// evaluation counts like any other.
    pub fn eval_below(&mut self, x: &mut [f64], bound: f64) -> Option<f64> {
        if self.evals >= self.budget {
            return None;
        }
        let f = self.cost_now(x, bound);
        self.record(x, f)
    }

    /// `bound` raised to the best cost so far, so that a cost cut short
    /// can never pass for a new best.
    fn bound(&self, bound: f64) -> f64 {
        crate::util::fastmath::at_least(bound, self.best)
    }

    /// True when [`Evaluator::cost_handed`] runs on two threads: building
    /// candidates ahead then pays.
    pub fn has_helper(&self) -> bool {
        self.helper.is_some()
    }

    /// Hand over point k of a batch (at most [`helper::MAX_BATCH`]; k = 0,
    /// 1, ... in turn, 0 starting a new batch) to be costed below `bound`
    /// as soon as a thread is free: with a helper thread it starts on the
    /// point while the optimizer builds the next. Without one this does
    /// nothing. [`Evaluator::cost_handed`] then gives the costs.
    pub fn hand_over(&self, k: usize, x: &[f64], bound: f64) {
        if let Some(h) = self.helper {
            h.hand_over(k, x, self.bound(bound));
        }
    }

    /// Hand x over to be costed below `bound` as soon as a thread is
    /// free, ahead of when its cost is needed: with a helper thread the
    /// helper starts on it while the optimizer builds the next. Up to
    /// [`helper::RING`] points may be out at once; each is to be taken
    /// back once with [`Evaluator::take`] (or all with
    /// [`Evaluator::settle`]).
    pub fn hand(&self, x: &[f64], bound: f64) -> Handed {
        let bound = self.bound(bound);
        let ticket = self.helper.map_or(0, |h| h.hand(x, bound));
        Handed { ticket, bound }
    }

    /// The cost of the point handed over as `h`, repaired into x (which
    /// holds the point as handed over), without counting it: as
    /// [`Evaluator::eval_below`] would cost it with the bound it was
    /// handed over with.
    pub fn take(&mut self, h: Handed, x: &mut [f64]) -> f64 {
        match self.helper {
            Some(hp) => hp.take(self.problem, h.ticket, x, &mut self.spare, &mut self.work),
            None => repaired_cost(self.problem, x, h.bound, &mut self.work),
        }
    }

    /// Drop the point handed over as `h` (see [`Helper::drop`]): it is not
    /// to be taken back.
    pub fn drop_handed(&mut self, h: Handed) {
        if let Some(hp) = self.helper {
            hp.drop(self.problem, h.ticket, &mut self.spare, &mut self.work);
        }
    }

    /// The cost of x below `bound` on this thread, repaired in place,
    /// without counting it.
    pub fn cost_now(&mut self, x: &mut [f64], bound: f64) -> f64 {
        let bound = self.bound(bound);
        repaired_cost(self.problem, x, bound, &mut self.work)
    }

    /// Drop every point handed over and not taken back, once no thread
    /// is still costing one.
    pub fn settle(&self) {
        if let Some(h) = self.helper {
            h.settle();
        }
    }

    /// Repair and cost the points handed over since the batch began
    /// (`points` and `bounds` the same ones, in the same order) into
    /// `costs`, on both threads when the run has a helper, without
    /// counting any: the optimizer then counts each with
    /// [`Evaluator::record`], in the order a one-at-a-time run would have
    /// evaluated them, or drops it. Results are those of
    /// [`Evaluator::eval_below`] with the bounds (infinite for exact
    /// costs).
    pub fn cost_handed(&mut self, points: &mut [&mut [f64]], bounds: &[f64], costs: &mut [f64]) {
        match self.helper {
            Some(h) => h.cost_handed(self.problem, points, costs, &mut self.spare, &mut self.work),
            None => {
                for ((x, &b), f) in points.iter_mut().zip(bounds).zip(costs) {
                    *f = self.cost_now(x, b);
                }
            }
        }
    }

    /// Cost the rows of `rows` (each `dim` long, at most `WINDOW` (16) of
    /// them, each handed over with [`Evaluator::hand_over`] as it was
    /// built) below `bound` into `costs`, then count them in order;
    /// returns how many were counted before the budget ran out.
    pub fn eval_handed(
        &mut self,
        rows: &mut [f64],
        dim: usize,
        bound: f64,
        costs: &mut [f64],
    ) -> usize {
        let n = rows.len() / dim;
        let mut points = window_rows(rows, dim);
        self.cost_handed(&mut points[..n], &[bound; WINDOW][..n], &mut costs[..n]);
        for (j, x) in points[..n].iter().enumerate() {
            if self.record(x, costs[j]).is_none() {
                return j;
            }
        }
        n
    }

    /// Count the evaluation of (repaired) x with cost f; None once the
    /// budget is spent.
    pub fn record(&mut self, x: &[f64], f: f64) -> Option<f64> {
        if self.evals >= self.budget {
            return None;
        }
        self.evals += 1;
        if f < self.best {
            self.best = f;
            self.best_x.copy_from_slice(x);
        }
        self.trace.push(self.best);
        Some(f)
    }

    /// Evaluations used so far.
    pub fn evals(&self) -> u64 {
        self.evals
    }

    /// True once the budget is spent.
    pub fn exhausted(&self) -> bool {
        self.evals >= self.budget
    }

    /// Share of the budget used, in [0, 1]: the run's notion of elapsed time
    /// t / T for schedules, so that algorithms that spend more than N
    /// evaluations per iteration still end their schedules at the budget.
    pub fn progress(&self) -> f64 {
        self.evals as f64 / self.budget as f64
    }

    /// Best cost seen.
    pub fn best(&self) -> f64 {
        self.best
    }

    /// Best point seen.
    pub fn best_x(&self) -> &[f64] {
        &self.best_x
    }
}

/// One population-based algorithm.
pub trait Optimizer {
    /// Lower-case name used in files and tables.
    fn name(&self) -> &'static str;
    /// Create and evaluate the initial population.
    fn init(&mut self, ev: &mut Evaluator, rng: &mut Rng);
    /// One iteration; `t` counts iterations from 0. Returns early when the
    /// evaluator's budget runs out.
    fn iterate(&mut self, t: usize, ev: &mut Evaluator, rng: &mut Rng);
}

/// What a run produced.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Best point found (repaired).
    pub best_x: Vec<f64>,
    /// Its cost.
    pub best: f64,
    /// Evaluations used (equals the budget unless the optimizer stalls).
    pub evals: u64,
    /// Iterations completed after initialisation.
    pub iterations: usize,
    /// Best cost after the initial population and after each iteration.
    pub convergence: Vec<f64>,
    /// Best cost after each evaluation.
    pub trace: Vec<f64>,
}

/// Called after initialisation and after each iteration with
/// (iteration, evaluations used, best cost).
pub trait Observer {
    /// Progress report.
    fn observe(&mut self, iteration: usize, evals: u64, best: f64);
}

impl<F: FnMut(usize, u64, f64)> Observer for F {
    fn observe(&mut self, iteration: usize, evals: u64, best: f64) {
        self(iteration, evals, best)
    }
}

/// [`run`] or [`run_with_helper`], for callers that pick one.
pub type RunFn =
    fn(&mut dyn Optimizer, &dyn Problem, u64, &mut Rng, &mut dyn Observer) -> RunResult;

/// Run `opt` on `problem` until `budget` evaluations are used.
pub fn run(
    opt: &mut dyn Optimizer,
    problem: &dyn Problem,
    budget: u64,
    rng: &mut Rng,
    observer: &mut dyn Observer,
) -> RunResult {
    run_on(opt, problem, budget, rng, observer, None)
}

/// [`run`] with a second thread evaluating candidates the optimizer looks
/// ahead to (all five do), when the machine has a second core: the same
/// result as [`run`], bit for bit, sooner. The helper spins while it waits,
/// so this is for a run that has the machine to itself (`dhole plan`), not
/// for runs side by side.
pub fn run_with_helper(
    opt: &mut dyn Optimizer,
    problem: &dyn Problem,
    budget: u64,
    rng: &mut Rng,
    observer: &mut dyn Observer,
) -> RunResult {
    if std::thread::available_parallelism().map_or(1, |n| n.get()) < 2 {
        return run(opt, problem, budget, rng, observer);
    }
    run_helped(opt, problem, budget, rng, observer)
}

/// [`run`] with a helper thread, however many cores there are.
pub(crate) fn run_helped(
    opt: &mut dyn Optimizer,
    problem: &dyn Problem,
    budget: u64,
    rng: &mut Rng,
    observer: &mut dyn Observer,
) -> RunResult {
    let helper = Helper::new(problem.dim());
    std::thread::scope(|s| {
        s.spawn(|| helper.serve(problem));
        // Stop the helper however the run ends, or the scope never does.
        let _stop = helper.stopper();
        run_on(opt, problem, budget, rng, observer, Some(&helper))
    })
}

fn run_on(
    opt: &mut dyn Optimizer,
    problem: &dyn Problem,
    budget: u64,
    rng: &mut Rng,
    observer: &mut dyn Observer,
    helper: Option<&Helper>,
) -> RunResult {
    let mut ev = Evaluator::helped(problem, budget, helper);
    opt.init(&mut ev, rng);
    let mut convergence = vec![ev.best()];
    observer.observe(0, ev.evals(), ev.best());
    let mut t = 0;
    while !ev.exhausted() {
        let before = ev.evals();
        opt.iterate(t, &mut ev, rng);
        if ev.evals() == before {
            break; // an optimizer that evaluates nothing would loop forever
        }
        t += 1;
        convergence.push(ev.best());
        observer.observe(t, ev.evals(), ev.best());
    }
    RunResult {
        best: ev.best,
        evals: ev.evals,
        iterations: t,
        convergence,
        trace: ev.trace,
        best_x: ev.best_x,
    }
}

/// A uniform random point inside the bounds.
pub fn uniform_point(rng: &mut Rng, lower: &[f64], upper: &[f64]) -> Vec<f64> {
    use rand::Rng as _;
    lower
        .iter()
        .zip(upper)
        .map(|(lo, hi)| lo + (hi - lo) * rng.random::<f64>())
        .collect()
}

/// Index of the smallest value (the first on ties); 0 for an empty slice.
pub fn argmin(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v < values[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
pub(crate) mod testing {
    //! Small problems for the optimizer unit tests.
    use super::Problem;

    /// Sphere function sum (x - shift)^2 on [-lim, lim]^n.
    #[derive(Clone)]
    pub struct Sphere {
        pub shift: f64,
        pub lower: Vec<f64>,
        pub upper: Vec<f64>,
        /// Whether `cost_below` stops summing once the sum reaches the bound.
        pub stops_early: bool,
    }

    impl Sphere {
        pub fn new(n: usize, shift: f64, lim: f64) -> Sphere {
            Sphere {
                shift,
                lower: vec![-lim; n],
                upper: vec![lim; n],
                stops_early: false,
            }
        }
    }

    impl Problem for Sphere {
        fn dim(&self) -> usize {
            self.lower.len()
        }
        fn lower(&self) -> &[f64] {
            &self.lower
        }
        fn upper(&self) -> &[f64] {
            &self.upper
        }
        fn cost(&self, x: &[f64]) -> f64 {
            x.iter().map(|v| (v - self.shift).powi(2)).sum()
        }
        fn cost_below(&self, x: &[f64], bound: f64) -> f64 {
            if !self.stops_early {
                return self.cost(x);
            }
            let mut sum = 0.0;
            for v in x {
                sum += (v - self.shift).powi(2);
                if sum >= bound {
                    break;
                }
            }
            sum
        }
    }

    /// Runs `make()` one point at a time on the plain sphere, then with a
    /// helper thread, with a sphere that stops costing a point once it is
    /// sure to lose, and with both, and checks that the traces, best
    /// points and generator states agree to the bit (odd budgets end runs
    /// inside a window of candidates built ahead).
    pub fn check_shortcuts_change_nothing(make: impl Fn() -> Box<dyn super::Optimizer>) {
        use rand::RngCore;
        let exact = Sphere::new(6, 23.7, 100.0);
        let stopping = Sphere {
            stops_early: true,
            ..exact.clone()
        };
        for budget in [301, 1000, 2001] {
            for seed in 1..=3 {
                let go = |p: &Sphere, helped: bool| {
                    let mut opt = make();
                    let mut r = super::rng(seed);
                    let run = if helped {
                        super::run_helped
                    } else {
                        super::run
                    };
                    let res = run(
                        opt.as_mut(),
                        p,
                        budget,
                        &mut r,
                        &mut |_: usize, _: u64, _: f64| {},
                    );
                    (res, r.next_u64())
                };
                let (a, ra) = go(&exact, false);
                for (p, helped) in [(&exact, true), (&stopping, false), (&stopping, true)] {
                    let (b, rb) = go(p, helped);
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    let name = make().name();
                    let how = format!(
                        "{name} budget {budget} seed {seed} helper {helped} early {}",
                        p.stops_early
                    );
                    assert_eq!(bits(&a.best_x), bits(&b.best_x), "{how}");
                    assert_eq!(bits(&a.trace), bits(&b.trace), "{how}");
                    assert_eq!(bits(&a.convergence), bits(&b.convergence), "{how}");
                    assert_eq!(
                        (a.evals, a.iterations, ra),
                        (b.evals, b.iterations, rb),
                        "{how}"
                    );
                }
            }
        }
    }

    /// Runs `make()` on the sphere (shifted and not) and checks budget, bounds, tolerance.
    pub fn check_on_spheres(
        make: impl Fn() -> Box<dyn super::Optimizer>,
        tol_2d: f64,
        tol_10d: f64,
    ) {
        for (n, tol) in [(2, tol_2d), (10, tol_10d)] {
            for shift in [0.0, 23.7] {
                let p = Sphere::new(n, shift, 100.0);
                let budget = 5_000;
                let mut rng = super::rng(7);
                let mut opt = make();
                let mut bounds_ok = true;
                let r = super::run(
                    opt.as_mut(),
                    &p,
                    budget,
                    &mut rng,
                    &mut |_: usize, _: u64, _: f64| {},
                );
                bounds_ok &= r.best_x.iter().all(|v| (-100.0..=100.0).contains(v));
                assert_eq!(r.evals, budget, "{} uses exactly its budget", opt.name());
                assert_eq!(r.trace.len() as u64, budget);
                assert!(bounds_ok);
                eprintln!("{} {n}D shift {shift}: {}", opt.name(), r.best);
                assert!(
                    r.best < tol,
                    "{} on {n}D sphere shifted by {shift}: {} >= {tol}",
                    opt.name(),
                    r.best
                );
            }
        }
    }
}
