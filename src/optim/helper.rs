//! A second thread that costs points alongside the optimizer's thread, for
//! optimizers that can build several candidates before they need any of
//! their costs (see [`super::Evaluator::hand_over`]).
//!
//! The caller hands over the points of a batch one by one as it builds
//! them, and the helper starts on the first while the caller builds the
//! next; then both threads take the next uncosted one until none is left,
//! so the work is shared however long each evaluation takes (a candidate
//! that stops early is quick). An evaluation takes microseconds, far less
//! than waking a parked thread, so the helper spins while it waits
//! (yielding the core after a while). Points are claimed through one atomic
//! word that also names the batch, so a helper that was descheduled can
//! never take a point of a later batch, and the caller waits only for
//! points the helper has actually started: a busy machine costs time, never
//! results. Each point is repaired and costed exactly as
//! [`super::Evaluator::eval_below`] would, on whichever thread.

use super::{repaired_cost, Problem, Workspace};
use std::any::Any;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Mutex;

/// Most points in one batch.
pub const MAX_BATCH: usize = 16;

/// One point of a batch, costed below its bound, repaired by the helper.
/// Its numbers are atomics read and written one by one without ordering
/// of their own (plain loads and stores on x86-64): the claim word and the
/// done count order them, and no lock is taken per point.
struct Slot {
    x: Vec<AtomicU64>,
    bound: AtomicU64,
    cost: AtomicU64,
}

/// The batch being costed, shared by the caller and the helper thread.
pub struct Helper {
    slots: Vec<Slot>,
    /// Batch number (high 32 bits), its size (next 16) and the next point
    /// to claim (low 16).
    work: AtomicU64,
    /// Points of the current batch costed so far.
    done: AtomicUsize,
    quit: AtomicBool,
    /// What the helper's evaluation panicked with, for the caller to raise.
    failure: Mutex<Option<Box<dyn Any + Send>>>,
    failed: AtomicBool,
}

/// Batch number, size and next point packed into a claim word.
fn word(batch: u64, len: usize, next: usize) -> u64 {
    batch << 32 | (len as u64) << 16 | next as u64
}

/// The batch's size and next point from a claim word.
fn len_next(w: u64) -> (usize, usize) {
    ((w >> 16) as usize & 0xffff, w as usize & 0xffff)
}

impl Helper {
    /// A helper for points of dimension `dim`; start it with [`Helper::serve`].
    pub fn new(dim: usize) -> Helper {
        let slot = || Slot {
            x: (0..dim).map(|_| AtomicU64::new(0)).collect(),
            bound: AtomicU64::new(0),
            cost: AtomicU64::new(0),
        };
        Helper {
            slots: (0..MAX_BATCH).map(|_| slot()).collect(),
            work: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            quit: AtomicBool::new(false),
            failure: Mutex::new(None),
            failed: AtomicBool::new(false),
        }
    }

    /// The helper thread's loop: cost points of each batch handed over
    /// until [`Helper::stop`].
    pub fn serve(&self, problem: &dyn Problem) {
        let mut idle = Backoff::default();
        let mut work = Workspace::default();
        let mut x = vec![0.0; self.slots.first().map_or(0, |s| s.x.len())];
        while !self.quit.load(Ordering::Acquire) {
            let Some(k) = self.claim() else {
                idle.wait();
                continue;
            };
            let job = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                self.cost_slot(problem, k, &mut x, &mut work)
            }));
            if let Err(e) = job {
                // The caller raises it rather than wait forever.
                *self.failure.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
                self.failed.store(true, Ordering::Release);
                return;
            }
            idle = Backoff::default();
        }
    }

    /// Ask the helper thread to return from [`Helper::serve`].
    pub fn stop(&self) {
        self.quit.store(true, Ordering::Release);
    }

    /// A guard that calls [`Helper::stop`] when dropped.
    pub fn stopper(&self) -> Stopper<'_> {
        Stopper(self)
    }

    /// Hand point k of a batch to be costed below `bound` as soon as a
    /// thread is free (k = 0 starts a new batch; then k = 1, 2, ... in
    /// turn), so the helper starts on it while the caller builds the next.
    ///
    /// # Panics
    /// When k is not the batch's next point or not below [`MAX_BATCH`].
    pub fn hand_over(&self, k: usize, x: &[f64], bound: f64) {
        if k == 0 {
            // The last batch is done: cost_handed waited for all of it.
            let batch = self.work.load(Ordering::Relaxed) >> 32;
            self.done.store(0, Ordering::Relaxed);
            self.work.store(word(batch + 1, 0, 0), Ordering::Release);
        }
        // Only this thread changes the batch's size.
        let (len, _) = len_next(self.work.load(Ordering::Relaxed));
        assert!(
            k == len && k < MAX_BATCH,
            "point {k} handed over as point {len}"
        );
        let slot = &self.slots[k];
        slot.store(x);
        slot.bound.store(bound.to_bits(), Ordering::Relaxed);
        // Publishes the slot: the helper claims with an acquiring exchange.
        self.work.fetch_add(1 << 16, Ordering::Release);
    }

    /// Cost the points handed over since the batch began (`points`, in
    /// order, the same ones) on this thread too, wait for the helper's,
    /// and write the repaired points back and their costs into `costs`.
    /// This thread repairs and costs the points it takes in `points`
    /// itself; only the helper's come back through the slots.
    ///
    /// # Panics
    /// With the panic of an evaluation on either thread.
    pub fn cost_handed(
        &self,
        problem: &dyn Problem,
        points: &mut [&mut [f64]],
        costs: &mut [f64],
        work: &mut Workspace,
    ) {
        let n = points.len();
        let (handed, _) = len_next(self.work.load(Ordering::Relaxed));
        assert!(
            costs.len() == n && n == handed,
            "{n} points, {handed} handed over"
        );
        let mut mine = [false; MAX_BATCH];
        while let Some(k) = self.claim() {
            costs[k] = repaired_cost(problem, points[k], self.slots[k].bound(), work);
            mine[k] = true;
        }
        let helped = n - mine.iter().filter(|&&m| m).count();
        let mut late = Backoff::default();
        while self.done.load(Ordering::Acquire) < helped {
            if self.failed.load(Ordering::Acquire) {
                let e = self
                    .failure
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .take();
                std::panic::resume_unwind(e.unwrap_or_else(|| Box::new("helper failed")));
            }
            late.wait();
        }
        for k in (0..n).filter(|&k| !mine[k]) {
            let slot = &self.slots[k];
            slot.load(points[k]);
            costs[k] = f64::from_bits(slot.cost.load(Ordering::Relaxed));
        }
    }

    /// Take the next uncosted point of the current batch, if any.
    fn claim(&self) -> Option<usize> {
        let mut w = self.work.load(Ordering::Acquire);
        loop {
            let (len, next) = len_next(w);
            if next >= len {
                return None;
            }
            match self
                .work
                .compare_exchange_weak(w, w + 1, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Some(next),
                Err(now) => w = now,
            }
        }
    }

    /// Repair and cost point k of the batch in `x` (scratch of the
    /// point's length), put it back and count it done.
    fn cost_slot(&self, problem: &dyn Problem, k: usize, x: &mut [f64], work: &mut Workspace) {
        let slot = &self.slots[k];
        slot.load(x);
        let f = repaired_cost(problem, x, slot.bound(), work);
        slot.store(x);
        slot.cost.store(f.to_bits(), Ordering::Relaxed);
        self.done.fetch_add(1, Ordering::Release);
    }
}

impl Slot {
    /// Put `x` in the slot (ordered by the claim word or the done count).
    fn store(&self, x: &[f64]) {
        for (n, v) in self.x.iter().zip(x) {
            n.store(v.to_bits(), Ordering::Relaxed);
        }
    }

    /// The bound the point was handed over with.
    fn bound(&self) -> f64 {
        f64::from_bits(self.bound.load(Ordering::Relaxed))
    }

    /// The slot's point into `x`.
    fn load(&self, x: &mut [f64]) {
        for (v, n) in x.iter_mut().zip(&self.x) {
            *v = f64::from_bits(n.load(Ordering::Relaxed));
        }
    }
}

/// Waiting that spins first and then yields: work arrives every few
/// microseconds while a run goes on, but on a busy machine the other
/// thread may not be running at all, and spinning would keep it off the
/// core.
#[derive(Default)]
struct Backoff(u32);

impl Backoff {
    /// Spins before yielding: microseconds to tens of microseconds,
    /// depending on the processor's pause instruction.
    const SPINS: u32 = 1000;

    fn wait(&mut self) {
        if self.0 < Self::SPINS {
            self.0 += 1;
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }
}

/// Stops a helper when dropped (see [`Helper::stopper`]).
pub struct Stopper<'a>(&'a Helper);

impl Drop for Stopper<'_> {
    fn drop(&mut self) {
        self.0.stop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::Sphere;

    /// Costs `points` as one batch with infinite bounds.
    fn cost_all(h: &Helper, p: &dyn Problem, points: &mut [Vec<f64>]) -> Vec<f64> {
        for (k, x) in points.iter().enumerate() {
            h.hand_over(k, x, f64::INFINITY);
        }
        let mut refs: Vec<&mut [f64]> = points.iter_mut().map(|x| &mut x[..]).collect();
        let mut costs = vec![0.0; refs.len()];
        h.cost_handed(p, &mut refs, &mut costs, &mut Workspace::default());
        costs
    }

    #[test]
    fn a_batch_nobody_serves_is_costed_by_the_caller() {
        let p = Sphere::new(3, 1.0, 10.0);
        let h = Helper::new(3);
        let mut points = vec![vec![1.0, 2.0, 3.0], vec![20.0, 1.0, 1.0]];
        assert_eq!(cost_all(&h, &p, &mut points), [5.0, 81.0]);
        // The second was repaired (clamped into the box) in place.
        assert_eq!(points[1], [10.0, 1.0, 1.0]);
    }

    #[test]
    fn served_batches_come_back_repaired_and_costed() {
        let p = Sphere::new(3, 1.0, 10.0);
        let h = Helper::new(3);
        std::thread::scope(|s| {
            s.spawn(|| h.serve(&p));
            let _stop = h.stopper();
            for k in 0..2000 {
                let n = 1 + k % MAX_BATCH;
                let v = (k % 1000) as f64 * 0.01;
                let mut points: Vec<Vec<f64>> =
                    (0..n).map(|j| vec![v, -20.0 - j as f64, 0.0]).collect();
                let costs = cost_all(&h, &p, &mut points);
                for (x, f) in points.iter().zip(costs) {
                    assert_eq!(x, &[v, -10.0, 0.0]);
                    assert_eq!(f, p.cost(&[v, -10.0, 0.0]));
                }
            }
        });
    }

    /// Counts its evaluations.
    struct Counted(Sphere, AtomicUsize);
    impl Problem for Counted {
        fn dim(&self) -> usize {
            self.0.dim()
        }
        fn lower(&self) -> &[f64] {
            self.0.lower()
        }
        fn upper(&self) -> &[f64] {
            self.0.upper()
        }
        fn cost(&self, x: &[f64]) -> f64 {
            self.1.fetch_add(1, Ordering::SeqCst);
            self.0.cost(x)
        }
    }

    #[test]
    fn the_helper_starts_on_a_point_as_soon_as_it_is_handed_over() {
        within_10s(|| {
            let p = Counted(Sphere::new(2, 1.0, 10.0), AtomicUsize::new(0));
            let h = Helper::new(2);
            std::thread::scope(|s| {
                s.spawn(|| h.serve(&p));
                let _stop = h.stopper();
                h.hand_over(0, &[3.0, 4.0], f64::INFINITY);
                // Costed before the caller asks for it (the caller's
                // thread only waits here).
                while p.1.load(Ordering::SeqCst) == 0 {
                    std::thread::yield_now();
                }
                h.hand_over(1, &[1.0, 1.0], f64::INFINITY);
                let (mut a, mut b) = ([3.0, 4.0], [1.0, 1.0]);
                let mut costs = [0.0; 2];
                h.cost_handed(
                    &p,
                    &mut [&mut a, &mut b],
                    &mut costs,
                    &mut Workspace::default(),
                );
                assert_eq!(costs, [13.0, 0.0]);
                assert_eq!(p.1.load(Ordering::SeqCst), 2);
            });
        });
    }

    /// Panics on points whose first coordinate is above 5, and is slow on
    /// negative ones.
    struct Fragile;
    impl Problem for Fragile {
        fn dim(&self) -> usize {
            1
        }
        fn lower(&self) -> &[f64] {
            &[-10.0]
        }
        fn upper(&self) -> &[f64] {
            &[10.0]
        }
        fn cost(&self, x: &[f64]) -> f64 {
            assert!(x[0] <= 5.0, "fragile cost");
            if x[0] < 0.0 {
                std::thread::sleep(std::time::Duration::from_millis(300));
            }
            x[0]
        }
    }

    /// One point panics, the other is slow: whichever thread takes the
    /// panicking one, the caller raises its panic and nothing hangs (the
    /// helper's panic is raised when the caller waits for it; the caller's
    /// own ends the run while the helper is still busy).
    fn a_panic_reaches_the_caller(points: [f64; 2]) {
        within_10s(move || {
            let h = Helper::new(1);
            std::thread::scope(|s| {
                s.spawn(|| h.serve(&Fragile));
                let _stop = h.stopper();
                cost_all(&h, &Fragile, &mut points.map(|v| vec![v]));
            });
        });
    }

    #[test]
    #[should_panic(expected = "fragile cost")]
    fn a_panic_on_either_thread_reaches_the_caller() {
        a_panic_reaches_the_caller([-1.0, 9.0]);
    }

    #[test]
    #[should_panic(expected = "fragile cost")]
    fn a_panic_on_either_thread_reaches_the_caller_in_either_order() {
        a_panic_reaches_the_caller([9.0, -1.0]);
    }

    /// Runs `f` on a thread of its own and fails after 10 s (a hang is the
    /// bug these tests look for), passing a panic of `f` on.
    fn within_10s(f: impl FnOnce() + Send + 'static) {
        use std::sync::mpsc::RecvTimeoutError;
        let (done, wait) = std::sync::mpsc::channel();
        let t = std::thread::spawn(move || {
            f();
            let _ = done.send(());
        });
        match wait.recv_timeout(std::time::Duration::from_secs(10)) {
            Ok(()) => {}
            Err(RecvTimeoutError::Timeout) => panic!("hung for 10 s"),
            Err(RecvTimeoutError::Disconnected) => {
                std::panic::resume_unwind(t.join().expect_err("f panicked"))
            }
        }
    }
}
