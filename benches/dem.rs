//! Real ground at scale: loading a full 1" SRTM tile (3601 x 3601
//! samples, generated here) and planning a 10 km mission over it, from
//! the mission file to the optimised path (what `dhole plan` does before
//! the mission export).
//!
//! Run: `cargo bench --bench dem` (criterion prints medians).

use criterion::{criterion_group, criterion_main, Criterion};
use dhole::config;
use dhole::plan::{self, Site};
use dhole::terrain::dem::Dem;
use std::path::{Path, PathBuf};

/// N36W085.hgt in `dir`: ridges over a tilted plane, whole metres.
fn tile(dir: &Path) -> PathBuf {
    let n = 3601;
    let mut bytes = Vec::with_capacity(2 * n * n);
    for row in 0..n {
        for col in 0..n {
            let (r, c) = (row as f64 / 3600.0, col as f64 / 3600.0);
            let ridge = 500.0 * (-((c - 0.5 - 0.3 * (r - 0.5)) / 0.02).powi(2)).exp();
            let z = 300.0 + 200.0 * c + 100.0 * r + ridge + 20.0 * (c * 300.0).sin();
            bytes.extend((z.round() as i16).to_be_bytes());
        }
    }
    let path = dir.join("N36W085.hgt");
    std::fs::write(&path, bytes).expect("write tile");
    path
}

fn dem(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("tempdir");
    let hgt = tile(dir.path());
    let mut g = c.benchmark_group("dem");
    g.sample_size(10);
    g.bench_function("load 1\" tile (.hgt)", |b| {
        b.iter(|| Dem::load(&hgt).expect("tile"))
    });
    // 10 km west to east across the ridge at 36.5 N.
    let mission = dir.path().join("m.toml");
    std::fs::write(
        &mission,
        "name = \"tile\"\n\
         start = { lat = 36.5, lon = -84.56, agl = 40.0 }\n\
         goal = { lat = 36.5, lon = -84.448, agl = 40.0 }\n\
         [terrain]\ndem = \"N36W085.hgt\"\n\
         [planner]\nh_safe = 30.0\nd_min = 50.0\n\
         [vehicle]\nmax_alt_above_home = 1000.0\n",
    )
    .expect("mission");
    g.bench_function("plan 10 km over the 1\" tile", |b| {
        b.iter(|| {
            let cfg = config::load(&mission).expect("mission");
            let world = Site::new(&cfg).expect("world");
            let profile = config::Profile::Flight;
            plan::plan_run(
                &world,
                &cfg,
                profile,
                cfg.planner.algorithm_for(profile),
                1,
                &mut |_: usize, _: u64, _: f64| {},
            )
        })
    });
    g.finish();
}

criterion_group!(benches, dem);
criterion_main!(benches);
