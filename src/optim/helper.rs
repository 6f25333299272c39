//! A second thread that evaluates one point while the optimizer's thread
//! evaluates another, for optimizers that can look one candidate ahead
//! (see [`super::Evaluator::cost_two`]).
//!
//! An evaluation takes a few microseconds, far less than waking a parked
//! thread, so the helper spins while it waits (yielding the core after a
//! while) and hands work over through one atomic state word. If the helper
//! has not picked a job up by the time the caller's own evaluation is done
//! (it was descheduled, say), the caller takes the job back and does it
//! itself: a busy machine costs time, never results. Each point is repaired and costed exactly as
//! [`super::Evaluator::eval`] would, on whichever thread.

use super::{repaired_cost, Problem};
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};
use std::sync::Mutex;

const IDLE: u32 = 0;
const JOB: u32 = 1;
const BUSY: u32 = 2;
const DONE: u32 = 3;
const QUIT: u32 = 4;
const FAILED: u32 = 5;

/// The point handed over, its bound and its cost, guarded by `state`.
pub struct Helper {
    state: AtomicU32,
    x: Mutex<Vec<f64>>,
    bound: AtomicU64,
    cost: AtomicU64,
}

impl Helper {
    /// A helper for points of dimension `dim`; start it with [`Helper::serve`].
    pub fn new(dim: usize) -> Helper {
        Helper {
            state: AtomicU32::new(IDLE),
            x: Mutex::new(vec![0.0; dim]),
            bound: AtomicU64::new(0),
            cost: AtomicU64::new(0),
        }
    }

    /// The helper thread's loop: evaluate what is handed over until
    /// [`Helper::stop`].
    pub fn serve(&self, problem: &dyn Problem) {
        let mut idle = Backoff::default();
        loop {
            match self.state.load(Ordering::Acquire) {
                QUIT => return,
                JOB if self.claim(BUSY) => {
                    let f = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        let bound = f64::from_bits(self.bound.load(Ordering::Relaxed));
                        repaired_cost(problem, &mut self.lock(), bound)
                    }));
                    let Ok(f) = f else {
                        // The caller re-raises it rather than wait forever.
                        self.state.store(FAILED, Ordering::Release);
                        return;
                    };
                    self.cost.store(f.to_bits(), Ordering::Relaxed);
                    let done = self.state.compare_exchange(
                        BUSY,
                        DONE,
                        Ordering::Release,
                        Ordering::Relaxed,
                    );
                    if done.is_err() {
                        return; // stopped while it worked (the caller panicked)
                    }
                    idle = Backoff::default();
                }
                _ => idle.wait(),
            }
        }
    }

    /// Ask the helper thread to return from [`Helper::serve`].
    pub fn stop(&self) {
        self.state.store(QUIT, Ordering::Release);
    }

    /// A guard that calls [`Helper::stop`] when dropped.
    pub fn stopper(&self) -> Stopper<'_> {
        Stopper(self)
    }

    /// Repair and cost `a` here and `b` on the helper thread (or here too,
    /// when the helper is late), each below its bound (see
    /// [`Problem::cost_below`]); both repaired in place.
    pub fn cost_two(
        &self,
        problem: &dyn Problem,
        [a, b]: [&mut [f64]; 2],
        [bound_a, bound_b]: [f64; 2],
    ) -> (f64, f64) {
        self.lock().copy_from_slice(b);
        self.bound.store(bound_b.to_bits(), Ordering::Relaxed);
        self.state.store(JOB, Ordering::Release);
        let fa = repaired_cost(problem, a, bound_a);
        if self.claim(IDLE) {
            // Not started: take it back.
            return (fa, repaired_cost(problem, b, bound_b));
        }
        let mut late = Backoff::default();
        loop {
            match self.state.load(Ordering::Acquire) {
                DONE => break,
                FAILED => panic!("evaluating a point on the helper thread panicked"),
                _ => late.wait(),
            }
        }
        b.copy_from_slice(&self.lock());
        let fb = f64::from_bits(self.cost.load(Ordering::Relaxed));
        self.state.store(IDLE, Ordering::Release);
        (fa, fb)
    }

    /// Move a pending job to `next`; false when it is no longer pending.
    fn claim(&self, next: u32) -> bool {
        self.state
            .compare_exchange(JOB, next, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<f64>> {
        // Nothing can panic while the lock is held but the problem's own
        // code; its data is then still a plain vector of numbers.
        self.x.lock().unwrap_or_else(|e| e.into_inner())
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

    #[test]
    fn a_job_nobody_serves_is_taken_back() {
        let p = Sphere::new(3, 1.0, 10.0);
        let h = Helper::new(3);
        let (mut a, mut b) = ([1.0, 2.0, 3.0], [20.0, 1.0, 1.0]);
        let (fa, fb) = h.cost_two(&p, [&mut a, &mut b], [f64::INFINITY; 2]);
        assert_eq!((fa, fb), (5.0, 81.0));
        // b was repaired (clamped into the box) in place.
        assert_eq!(b, [10.0, 1.0, 1.0]);
    }

    #[test]
    fn a_served_job_comes_back_repaired_and_costed() {
        let p = Sphere::new(3, 1.0, 10.0);
        let h = Helper::new(3);
        std::thread::scope(|s| {
            s.spawn(|| h.serve(&p));
            let _stop = h.stopper();
            for k in 0..1000 {
                let v = k as f64 * 0.01;
                let (mut a, mut b) = ([v, 0.0, 0.0], [0.0, -20.0 - v, 0.0]);
                let (fa, fb) = h.cost_two(&p, [&mut a, &mut b], [f64::INFINITY; 2]);
                assert_eq!(fa, p.cost(&[v, 0.0, 0.0]));
                assert_eq!((fb, b), (123.0, [0.0, -10.0, 0.0]));
            }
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

    #[test]
    #[should_panic(expected = "on the helper thread panicked")]
    fn a_panic_on_the_helper_reaches_the_caller() {
        within_10s(|| {
            let h = Helper::new(1);
            std::thread::scope(|s| {
                s.spawn(|| h.serve(&Fragile));
                let _stop = h.stopper();
                // The caller's own point is slow, so the helper has long taken
                // (and panicked on) the other one when the caller looks.
                let (mut a, mut b) = ([-1.0], [9.0]);
                h.cost_two(&Fragile, [&mut a, &mut b], [f64::INFINITY; 2]);
            });
        });
    }

    #[test]
    #[should_panic(expected = "fragile cost")]
    fn a_panic_on_the_caller_while_the_helper_works_does_not_hang() {
        within_10s(|| {
            let h = Helper::new(1);
            std::thread::scope(|s| {
                s.spawn(|| h.serve(&Fragile));
                let _stop = h.stopper();
                // The helper is still busy with the slow point when the
                // caller's own point panics; the scope must still end.
                let (mut a, mut b) = ([9.0], [-1.0]);
                h.cost_two(&Fragile, [&mut a, &mut b], [f64::INFINITY; 2]);
            });
        });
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
