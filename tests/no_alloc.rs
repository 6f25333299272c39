//! The hot loop allocates nothing per evaluation: a counting global
//! allocator watches a fitness evaluation and whole optimizer runs.

use dhole::config::{self, Algorithm};
use dhole::optim::{self, Problem};
use dhole::plan::{self, Site};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations(f: impl FnOnce()) -> usize {
    let before = ALLOCS.load(Ordering::Relaxed);
    f();
    ALLOCS.load(Ordering::Relaxed) - before
}

// One test function: the counter is global, and tests in one binary run on
// parallel threads.
#[test]
fn evaluations_do_not_allocate() {
    let cfg =
        config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml")).unwrap();
    let world = Site::new(&cfg).unwrap();
    let problem = world.problem(&cfg);
    let x: Vec<f64> = (0..30).map(|i| 10.0 + 2.5 * i as f64).collect();
    // Evaluations as the optimizers make them, with the thread's kept
    // workspace: it is sized on first use, then nothing is allocated.
    let mut work = optim::Workspace::default();
    let inf = f64::INFINITY;
    let n = allocations(|| {
        for _ in 0..1000 {
            let x = std::hint::black_box(&x);
            std::hint::black_box(problem.cost_below_in(x, inf, &mut work));
        }
    });
    assert_eq!(n, 1, "fitness evaluation allocated");

    // A run allocates its buffers up front; doubling the budget must not
    // add allocations in proportion to the extra evaluations.
    let algorithms = [
        Algorithm::Idoa,
        Algorithm::Doa,
        Algorithm::Ga,
        Algorithm::Aco,
        Algorithm::Pso,
    ];
    for algo in algorithms {
        let run = |budget: u64| {
            allocations(|| {
                let mut opt = plan::optimizer(algo, &cfg);
                let mut rng = optim::rng(1);
                optim::run(
                    opt.as_mut(),
                    &problem,
                    budget,
                    &mut rng,
                    &mut |_: usize, _: u64, _: f64| {},
                );
            })
        };
        let (a, b) = (run(2_000), run(4_000));
        let extra = b.saturating_sub(a);
        // 2 000 more evaluations; amortised growth of the trace and archive
        // vectors costs a handful of reallocations, never one per evaluation.
        assert!(
            extra < 50,
            "{}: {extra} allocations for 2 000 more evaluations",
            algo.name()
        );
    }
}
