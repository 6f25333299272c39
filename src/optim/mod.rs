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
pub mod idoa;
mod pack;
pub mod polish;
pub mod pso;
pub mod random;
pub(crate) mod testfns;

use rand::SeedableRng;

/// The seedable generator every run uses (PCG 64-bit MCG: fast, small
/// state, and stable across rand versions).
pub type Rng = rand_pcg::Pcg64Mcg;

/// A generator from a user seed.
pub fn rng(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// Scratch numbers for evaluations (see [`Problem::cost_below_in`]): a
/// run keeps one, so that no evaluation allocates or clears memory of its
/// own.
#[derive(Debug, Default)]
pub struct Workspace(Vec<f64>);

impl Workspace {
    /// The first `len` numbers, holding whatever the last evaluation left
    /// there (zeros on first use).
    pub(crate) fn scratch(&mut self, len: usize) -> &mut [f64] {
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

/// What an optimizer sees of a run: the problem, evaluations counted
/// against the budget, and the best point so far.
///
/// Six methods make the whole interface: [`problem`](Evaluator::problem)
/// for the bounds, [`eval`](Evaluator::eval) and
/// [`eval_below`](Evaluator::eval_below) to cost a candidate,
/// [`record`](Evaluator::record) to count one whose cost is already
/// known, [`progress`](Evaluator::progress) for schedules and
/// [`best_x`](Evaluator::best_x). Each of the first two returns None once
/// the budget is spent, and the optimizer then returns from its
/// iteration.
pub struct Evaluator<'a> {
    problem: &'a dyn Problem,
    budget: u64,
    evals: u64,
    best: f64,
    best_x: Vec<f64>,
    /// Best-so-far after each evaluation (len = evals).
    trace: Vec<f64>,
    /// Scratch for evaluations.
    work: Workspace,
}

impl<'a> Evaluator<'a> {
    fn new(problem: &'a dyn Problem, budget: u64) -> Self {
        Evaluator {
            problem,
            budget,
            evals: 0,
            best: f64::INFINITY,
            best_x: vec![0.0; problem.dim()],
            trace: Vec::with_capacity(budget as usize),
            work: Workspace::default(),
        }
    }

    /// The problem (bounds, dimension).
    pub fn problem(&self) -> &dyn Problem {
        self.problem
    }

    /// Repair x in place and return its cost; None once the budget is spent
    /// (x is then left as it was).
    pub(crate) fn eval(&mut self, x: &mut [f64]) -> Option<f64> {
        self.eval_below(x, f64::INFINITY)
    }

    /// [`Evaluator::eval`] for a candidate that matters only if it costs
    /// less than `bound`: the cost is exact when below it, otherwise some
    /// value from `bound` up (see [`Problem::cost_below`]). Such an
    /// evaluation counts like any other. The bound is raised to the best
    /// cost so far, so a cost cut short can never pass for a new best.
    pub(crate) fn eval_below(&mut self, x: &mut [f64], bound: f64) -> Option<f64> {
        if self.evals >= self.budget {
            return None;
        }
        self.problem.repair(x);
        let bound = crate::util::fastmath::at_least(bound, self.best);
        let f = self.problem.cost_below_in(x, bound, &mut self.work);
        // NaN counts as +inf: it must never become the best.
        let f = if f.is_nan() { f64::INFINITY } else { f };
        self.record(x, f)
    }

    /// Count an evaluation of (repaired) x whose cost f is already known,
    /// as an algorithm that evaluates the same point again would (the
    /// budget then matches the reference code's); None once the budget is
    /// spent.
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

    /// Share of the budget used, in [0, 1]: the run's notion of elapsed time
    /// t / T for schedules, so that algorithms that spend more than N
    /// evaluations per iteration still end their schedules at the budget.
    pub fn progress(&self) -> f64 {
        self.evals as f64 / self.budget as f64
    }

    /// Best point seen (repaired), zeros before the first evaluation.
    pub fn best_x(&self) -> &[f64] {
        &self.best_x
    }

    /// Best cost seen.
    pub(crate) fn best(&self) -> f64 {
        self.best
    }

    /// Evaluations used so far.
    fn evals(&self) -> u64 {
        self.evals
    }

    /// True once the budget is spent.
    fn exhausted(&self) -> bool {
        self.evals >= self.budget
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

/// Run `opt` on `problem` until `budget` evaluations are used, on the
/// calling thread. The same seed gives the same result, bit for bit.
pub fn run(
    opt: &mut dyn Optimizer,
    problem: &dyn Problem,
    budget: u64,
    rng: &mut Rng,
    observer: &mut dyn Observer,
) -> RunResult {
    let mut ev = Evaluator::new(problem, budget);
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
pub(crate) fn uniform_point(rng: &mut Rng, lower: &[f64], upper: &[f64]) -> Vec<f64> {
    use rand::Rng as _;
    lower
        .iter()
        .zip(upper)
        .map(|(lo, hi)| lo + (hi - lo) * rng.random::<f64>())
        .collect()
}

/// Index of the smallest value (the first on ties); 0 for an empty slice.
pub(crate) fn argmin(values: &[f64]) -> usize {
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
    pub(crate) struct Sphere {
        pub shift: f64,
        pub lower: Vec<f64>,
        pub upper: Vec<f64>,
        /// Whether `cost_below` stops summing once the sum reaches the bound.
        pub(crate) stops_early: bool,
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

    /// Runs `make()` on the plain sphere and on a sphere that stops
    /// costing a point once it is sure to lose, and checks that the
    /// traces, best points and generator states agree to the bit (odd
    /// budgets end runs part way through an iteration).
    pub(crate) fn check_early_stops_change_nothing(make: impl Fn() -> Box<dyn super::Optimizer>) {
        use rand::RngCore;
        let exact = Sphere::new(6, 23.7, 100.0);
        let stopping = Sphere {
            stops_early: true,
            ..exact.clone()
        };
        for budget in [301, 1000, 2001] {
            for seed in 1..=3 {
                let go = |p: &Sphere| {
                    let mut opt = make();
                    let mut r = super::rng(seed);
                    let res = super::run(
                        opt.as_mut(),
                        p,
                        budget,
                        &mut r,
                        &mut |_: usize, _: u64, _: f64| {},
                    );
                    (res, r.next_u64())
                };
                let (a, ra) = go(&exact);
                let (b, rb) = go(&stopping);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                let how = format!("{} budget {budget} seed {seed}", make().name());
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

    /// Runs `make()` on the sphere (shifted and not) and checks budget, bounds, tolerance.
    pub(crate) fn check_on_spheres(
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
