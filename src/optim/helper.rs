//! A second thread that costs points alongside the optimizer's thread, for
//! optimizers that can build candidates before they need their costs (see
//! [`super::Evaluator::hand`]).
//!
//! The optimizer's thread hands points over one by one as it builds them,
//! each with a ticket (tickets count up from 0), and takes each back by its
//! ticket when it needs the cost. The helper costs handed points in ticket
//! order as soon as they arrive, so it works while the optimizer builds
//! the next; the optimizer's thread, when it needs a cost that is not ready,
//! costs the next unclaimed point itself rather than wait (whichever thread
//! claims a point costs it: the work is shared however long each
//! evaluation takes, and a candidate that stops early is quick). An
//! evaluation takes microseconds, far less than waking a parked thread, so
//! the helper spins while it waits (yielding the core after a while).
//! Points are claimed through one counter, so each is costed once, and the
//! optimizer waits only for points the helper has actually started: a
//! busy machine costs time, never results. Each point is repaired and
//! costed exactly as [`super::Evaluator::eval_below`] would, on whichever
//! thread.

use super::{repaired_cost, Problem, Workspace};
use std::any::Any;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

/// Most points handed over and not yet taken back: a point's slot is
/// reused by the ticket [`RING`] after it.
pub const RING: usize = 32;

/// Most points in one batch of [`Helper::hand_over`].
pub const MAX_BATCH: usize = 16;

/// A point handed over, costed below its bound, repaired by whichever
/// thread claims it. Its numbers are atomics read and written one by one
/// without ordering of their own (plain loads and stores on x86-64): the
/// handed count and `done` order them, and no lock is taken per point.
struct Slot {
    x: Vec<AtomicU64>,
    bound: AtomicU64,
    cost: AtomicU64,
    /// The ticket of the last point costed here, plus one.
    done: AtomicU64,
}

/// The points handed over, shared by the optimizer's thread and the helper.
pub struct Helper {
    slots: Vec<Slot>,
    /// Tickets handed over so far (only the optimizer's thread adds).
    handed: AtomicU64,
    /// The next ticket to claim.
    next: AtomicU64,
    /// The first ticket of the current batch of [`Helper::hand_over`]
    /// (only the optimizer's thread uses it).
    batch: AtomicU64,
    quit: AtomicBool,
    /// What the helper's evaluation panicked with, for the caller to raise.
    failure: Mutex<Option<Box<dyn Any + Send>>>,
    failed: AtomicBool,
}

impl Helper {
    /// A helper for points of dimension `dim`; start it with [`Helper::serve`].
    pub fn new(dim: usize) -> Helper {
        let slot = || Slot {
            x: (0..dim).map(|_| AtomicU64::new(0)).collect(),
            bound: AtomicU64::new(0),
            cost: AtomicU64::new(0),
            done: AtomicU64::new(0),
        };
        Helper {
            slots: (0..RING).map(|_| slot()).collect(),
            handed: AtomicU64::new(0),
            next: AtomicU64::new(0),
            batch: AtomicU64::new(0),
            quit: AtomicBool::new(false),
            failure: Mutex::new(None),
            failed: AtomicBool::new(false),
        }
    }

    /// The helper thread's loop: cost points as they are handed over until
    /// [`Helper::stop`].
    pub fn serve(&self, problem: &dyn Problem) {
        let mut idle = Backoff::default();
        let mut work = Workspace::default();
        let mut x = vec![0.0; self.slots.first().map_or(0, |s| s.x.len())];
        while !self.quit.load(Ordering::Acquire) {
            let Some(t) = self.claim() else {
                idle.wait();
                continue;
            };
            let job = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                self.cost_slot(problem, t, &mut x, &mut work)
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

    /// Hand `x` over to be costed below `bound` as soon as a thread is
    /// free, and return its ticket for [`Helper::take`].
    ///
    /// # Panics
    /// When the point [`RING`] tickets before is still unclaimed (it was
    /// neither taken back, dropped nor settled).
    pub fn hand(&self, x: &[f64], bound: f64) -> u64 {
        // Only this thread hands over.
        let t = self.handed.load(Ordering::Relaxed);
        let slot = self.slot(t);
        if let Some(last) = t.checked_sub(RING as u64) {
            assert!(
                self.next.load(Ordering::Acquire) > last,
                "point {t} handed over while point {last} is unclaimed"
            );
            // Acquire: the helper is done with the slot's last point.
            let mut late = Backoff::default();
            while slot.done.load(Ordering::Acquire) <= last {
                self.raise_failure();
                late.wait();
            }
        }
        slot.store(x);
        slot.bound.store(bound.to_bits(), Ordering::Relaxed);
        // Publishes the slot: claims load the count with Acquire.
        self.handed.store(t + 1, Ordering::Release);
        t
    }

    /// The point of ticket t, repaired, into `x`, and its cost: costed on
    /// this thread, in place, when no thread has claimed it yet; else
    /// waited for, this thread costing other unclaimed points meanwhile
    /// (with `spare`, scratch of the point's length). Every ticket is to
    /// be taken back once, or dropped.
    ///
    /// # Panics
    /// With the panic of an evaluation on either thread.
    pub fn take(
        &self,
        problem: &dyn Problem,
        t: u64,
        x: &mut [f64],
        spare: &mut [f64],
        work: &mut Workspace,
    ) -> f64 {
        let slot = self.slot(t);
        let mut late = Backoff::default();
        loop {
            if slot.done.load(Ordering::Acquire) > t {
                slot.load(x);
                return f64::from_bits(slot.cost.load(Ordering::Relaxed));
            }
            match self.claim() {
                Some(u) if u == t => {
                    let f = repaired_cost(problem, x, slot.bound(), work);
                    slot.done.store(t + 1, Ordering::Release);
                    return f;
                }
                // A point handed over before t and not needed yet, or a
                // later one: either way this thread is free to cost it.
                Some(u) => self.cost_slot(problem, u, spare, work),
                None => {
                    self.raise_failure();
                    late.wait();
                }
            }
        }
    }

    /// Drop the point of ticket t uncosted if no thread has claimed it
    /// yet (earlier unclaimed points are costed first, on this thread,
    /// with `spare` as scratch); one already claimed is costed all the
    /// same. Either way it is not to be taken back.
    pub fn drop(&self, problem: &dyn Problem, t: u64, spare: &mut [f64], work: &mut Workspace) {
        while self.next.load(Ordering::Acquire) <= t {
            match self.claim() {
                Some(u) if u == t => self.slot(t).done.store(t + 1, Ordering::Release),
                Some(u) => self.cost_slot(problem, u, spare, work),
                None => return,
            }
        }
    }

    /// Wait until every point handed over is costed (points nobody claimed
    /// are dropped uncosted), so that none is still being worked on.
    pub fn settle(&self) {
        while let Some(t) = self.claim() {
            self.slot(t).done.store(t + 1, Ordering::Release);
        }
        let handed = self.handed.load(Ordering::Relaxed);
        let mut late = Backoff::default();
        for t in handed.saturating_sub(RING as u64)..handed {
            while self.slot(t).done.load(Ordering::Acquire) <= t {
                self.raise_failure();
                late.wait();
            }
        }
    }

    /// Hand point k of a batch over (k = 0 starts a new batch; then k = 1,
    /// 2, ... in turn): [`Helper::hand`] numbered within the batch, for
    /// [`Helper::cost_handed`].
    ///
    /// # Panics
    /// When k is not the batch's next point or not below [`MAX_BATCH`].
    pub fn hand_over(&self, k: usize, x: &[f64], bound: f64) {
        if k == 0 {
            let next = self.handed.load(Ordering::Relaxed);
            self.batch.store(next, Ordering::Relaxed);
        }
        let len = self.batch_len();
        assert!(
            k == len && k < MAX_BATCH,
            "point {k} handed over as point {len}"
        );
        self.hand(x, bound);
    }

    /// Take back the points handed over since the batch began (`points`,
    /// in order, the same ones) and write their costs into `costs`.
    ///
    /// # Panics
    /// With the panic of an evaluation on either thread.
    pub fn cost_handed(
        &self,
        problem: &dyn Problem,
        points: &mut [&mut [f64]],
        costs: &mut [f64],
        spare: &mut [f64],
        work: &mut Workspace,
    ) {
        let n = points.len();
        let handed = self.batch_len();
        assert!(
            costs.len() == n && n == handed,
            "{n} points, {handed} handed over"
        );
        let first = self.batch.load(Ordering::Relaxed);
        for (k, (x, f)) in points.iter_mut().zip(costs).enumerate() {
            *f = self.take(problem, first + k as u64, x, spare, work);
        }
    }

    /// Points handed over since the batch began.
    fn batch_len(&self) -> usize {
        let handed = self.handed.load(Ordering::Relaxed);
        (handed - self.batch.load(Ordering::Relaxed)) as usize
    }

    fn slot(&self, t: u64) -> &Slot {
        &self.slots[(t % RING as u64) as usize]
    }

    /// Take the next unclaimed ticket, if any.
    fn claim(&self) -> Option<u64> {
        let mut t = self.next.load(Ordering::Acquire);
        loop {
            if t >= self.handed.load(Ordering::Acquire) {
                return None;
            }
            match self
                .next
                .compare_exchange_weak(t, t + 1, Ordering::AcqRel, Ordering::Acquire)
            {
                Ok(_) => return Some(t),
                Err(now) => t = now,
            }
        }
    }

    /// Repair and cost the point of ticket t in its slot, with `x` as
    /// scratch of the point's length, and mark it done.
    fn cost_slot(&self, problem: &dyn Problem, t: u64, x: &mut [f64], work: &mut Workspace) {
        let slot = self.slot(t);
        slot.load(x);
        let f = repaired_cost(problem, x, slot.bound(), work);
        slot.store(x);
        slot.cost.store(f.to_bits(), Ordering::Relaxed);
        slot.done.store(t + 1, Ordering::Release);
    }

    /// Raise the helper's panic on this thread, if it had one.
    fn raise_failure(&self) {
        if self.failed.load(Ordering::Acquire) {
            let e = self
                .failure
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .take();
            std::panic::resume_unwind(e.unwrap_or_else(|| Box::new("helper failed")));
        }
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
    use std::sync::atomic::AtomicUsize;

    /// Costs `points` as one batch with infinite bounds.
    fn cost_all(h: &Helper, p: &dyn Problem, points: &mut [Vec<f64>]) -> Vec<f64> {
        for (k, x) in points.iter().enumerate() {
            h.hand_over(k, x, f64::INFINITY);
        }
        let mut refs: Vec<&mut [f64]> = points.iter_mut().map(|x| &mut x[..]).collect();
        let mut costs = vec![0.0; refs.len()];
        let mut spare = vec![0.0; p.dim()];
        h.cost_handed(
            p,
            &mut refs,
            &mut costs,
            &mut spare,
            &mut Workspace::default(),
        );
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

    /// Points handed over up to 20 ahead of the one taken back, every
    /// seventh dropped instead, come back repaired and costed whichever
    /// thread costs them, across many reuses of the slots.
    #[test]
    fn points_taken_back_while_later_ones_are_out_come_back_costed() {
        within_10s(|| {
            let p = Sphere::new(3, 1.0, 10.0);
            let h = Helper::new(3);
            std::thread::scope(|s| {
                s.spawn(|| h.serve(&p));
                let _stop = h.stopper();
                let point = |k: u64| [(k % 50) as f64 * 0.1, -20.0, k as f64 % 7.0];
                let (mut work, mut spare) = (Workspace::default(), [0.0; 3]);
                let mut out = std::collections::VecDeque::new();
                for k in 0..2000u64 {
                    out.push_back((k, h.hand(&point(k), f64::INFINITY)));
                    if out.len() < 20 && k < 1999 {
                        continue;
                    }
                    while let Some((j, t)) = out.pop_front() {
                        if j % 7 == 0 {
                            h.drop(&p, t, &mut spare, &mut work);
                        } else {
                            let mut x = point(j);
                            let f = h.take(&p, t, &mut x, &mut spare, &mut work);
                            let want = [point(j)[0], -10.0, point(j)[2]];
                            assert_eq!((x, f), (want, p.cost(&want)), "point {j}");
                        }
                        if k < 1999 {
                            break;
                        }
                    }
                }
                h.settle();
            });
        });
    }

    #[test]
    #[should_panic(expected = "handed over while point 0 is unclaimed")]
    fn a_point_never_taken_back_is_not_overwritten() {
        let h = Helper::new(1);
        for _ in 0..=RING {
            h.hand(&[1.0], f64::INFINITY);
        }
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
                    &mut [0.0; 2],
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
