//! Planner hot paths on the paper scenario (missions/paper.toml):
//! one fitness evaluation (of a good path and of random ones), the spline
//! sampling inside it, a terrain lookup,
//! the terrain's generation and grid,
//! one full 12 500-evaluation run of each algorithm (what
//! `dhole plan --profile paper` does).
//!
//! Run: `cargo bench --bench planner` (criterion prints medians).

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use dhole::config::{self, Algorithm, MissionConfig};
use dhole::optim::{self, Problem, Workspace};
use dhole::path::SampleTable;
use dhole::plan::{self, Site};
use dhole::terrain::Surface;
use std::path::Path;

fn mission() -> MissionConfig {
    config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml"))
        .expect("paper.toml")
}

/// A realistic decision vector: the best of a short DOA run.
fn good_point(world: &Site, cfg: &MissionConfig) -> Vec<f64> {
    let mut small = cfg.clone();
    small.planner.budget = 2000;
    let mut opt = plan::optimizer(Algorithm::Doa, &small);
    plan::optimize(
        world,
        &small,
        opt.as_mut(),
        1,
        &mut |_: usize, _: u64, _: f64| {},
    )
    .best_x
}

fn fitness(c: &mut Criterion) {
    let cfg = mission();
    let world = Site::new(&cfg).expect("terrain");
    let problem = world.problem(&cfg);
    let x = good_point(&world, &cfg);
    // As the optimizers evaluate: with the thread's kept workspace.
    let mut work = Workspace::default();
    let inf = f64::INFINITY;
    c.bench_function("fitness evaluation (m = 100, grid)", |b| {
        b.iter(|| problem.cost_below_in(black_box(&x), inf, &mut work))
    });

    // Jagged paths, as GA's children and every first population are:
    // 1000 repaired points drawn uniformly from the box, in turn.
    let mut rng = optim::rng(7);
    let random: Vec<Vec<f64>> = (0..1000)
        .map(|_| {
            let mut x: Vec<f64> = problem
                .lower()
                .iter()
                .zip(problem.upper())
                .map(|(lo, hi)| lo + (hi - lo) * rand::Rng::random::<f64>(&mut rng))
                .collect();
            problem.repair(&mut x);
            x
        })
        .collect();
    let mut next = random.iter().cycle();
    c.bench_function("fitness evaluation, random paths", |b| {
        b.iter(|| problem.cost_below_in(black_box(next.next().expect("cycle")), inf, &mut work))
    });

    let table = SampleTable::new(12, 100);
    let poly = problem.polygon(&x);
    let mut out = [[0.0; 100]; 3];
    c.bench_function("spline sampling (100 points)", |b| {
        b.iter(|| {
            let [x, y, z] = &mut out;
            table.points(black_box(&poly), [x, y, z]);
            black_box(out[2][50])
        })
    });

    let mut k = 0u32;
    c.bench_function("terrain lookup (grid, bilinear)", |b| {
        b.iter(|| {
            k = k.wrapping_add(7919);
            let (x, y) = ((k % 1000) as f64 * 0.1, (k / 1000 % 1000) as f64 * 0.1);
            world.grid.height(black_box(x), black_box(y))
        })
    });
    let peaks = world.ground.peaks().expect("the paper's ground is Eq. 1");
    c.bench_function("terrain lookup (analytic, Eq. 1)", |b| {
        b.iter(|| peaks.height(black_box(37.3), black_box(61.9)))
    });
    c.bench_function("terrain generation and grid (Site::new)", |b| {
        b.iter(|| Site::new(black_box(&cfg)).expect("terrain"))
    });
}

fn full_runs(c: &mut Criterion) {
    let cfg = mission();
    let world = Site::new(&cfg).expect("terrain");
    let mut group = c.benchmark_group("full run (12 500 evaluations)");
    group.sample_size(20);
    let algorithms = [
        Algorithm::Idoa,
        Algorithm::Doa,
        Algorithm::Ga,
        Algorithm::Aco,
        Algorithm::Pso,
    ];
    for algo in algorithms {
        group.bench_function(algo.name(), |b| {
            b.iter(|| {
                let mut opt = plan::optimizer(algo, &cfg);
                let problem = world.problem(&cfg);
                let mut rng = optim::rng(1);
                optim::run(
                    opt.as_mut(),
                    &problem,
                    cfg.planner.budget(),
                    &mut rng,
                    &mut |_: usize, _: u64, _: f64| {},
                )
                .best
            })
        });
    }
    group.finish();
}

criterion_group!(benches, fitness, full_runs);
criterion_main!(benches);
