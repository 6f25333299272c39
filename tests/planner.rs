//! Library-level checks of the planner on the bundled scenario.

use dhole::config;
use dhole::optim::random::RandomSearch;
use dhole::plan::{self, Site};
use std::path::Path;

#[test]
fn idoa_beats_uniform_random_search_at_equal_budget() {
    let cfg =
        config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml")).unwrap();
    let world = Site::new(&cfg).unwrap();
    for seed in 1..=3 {
        let mut idoa = plan::optimizer(config::Algorithm::Idoa, &cfg);
        let a = plan::optimize(
            &world,
            &cfg,
            idoa.as_mut(),
            seed,
            &mut |_: usize, _: u64, _: f64| {},
        );
        let mut random = RandomSearch::new(cfg.planner.population);
        let b = plan::optimize(
            &world,
            &cfg,
            &mut random,
            seed,
            &mut |_: usize, _: u64, _: f64| {},
        );
        assert_eq!(a.evals, b.evals);
        assert!(
            a.best < b.best,
            "seed {seed}: idoa {} vs random {}",
            a.best,
            b.best
        );
    }
}

#[test]
fn recorded_fitness_recomputes_from_the_record() {
    let cfg =
        config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml")).unwrap();
    let world = Site::new(&cfg).unwrap();
    let planned = plan::plan_run(
        &world,
        &cfg,
        config::Profile::Paper,
        config::Algorithm::Doa,
        9,
        &mut |_: usize, _: u64, _: f64| {},
    );
    let r = &planned.run;
    let rec = plan::record(&world, &cfg, "doa", 9, &planned, 0.0);
    assert!((rec.fitness.total - r.best).abs() < 1e-9 * r.best);
    // From the stored peaks with the analytic surface: within 1 % of the grid value.
    let ground = rec.ground().unwrap();
    let terrain = ground.peaks().expect("the paper's ground is Eq. 1");
    let exact =
        dhole::fitness::PathProblem::from_config(&cfg, terrain.clone(), terrain.obstacles());
    let flat: Vec<f64> = rec.control_points.iter().flatten().copied().collect();
    let f = exact.terms(&flat).total;
    assert!(
        (f - rec.fitness.total).abs() < 0.01 * f,
        "{f} vs {}",
        rec.fitness.total
    );
}

/// The flight profile's result keeps the margin along the whole curve,
/// recomputed here from plan.json's own control points and peaks, and
/// its objective is reproducible from the record.
#[test]
fn flight_plans_keep_the_margin_on_the_whole_curve() {
    let cfg =
        config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper.toml")).unwrap();
    let world = Site::new(&cfg).unwrap();
    let planned = plan::plan_run(
        &world,
        &cfg,
        config::Profile::Flight,
        config::Algorithm::Idoa,
        1,
        &mut |_: usize, _: u64, _: f64| {},
    );
    let rec = plan::record(&world, &cfg, "idoa", 1, &planned, 0.0);
    assert!(
        rec.metrics.collision_free && rec.metrics.margin_ok,
        "{:?}",
        rec.metrics
    );
    let terrain = rec.ground().unwrap();
    let mut poly = vec![rec.start];
    poly.extend(rec.control_points.iter().copied());
    poly.push(rec.goal);
    let v = dhole::flight::curve::judge(
        &poly,
        &terrain,
        terrain.cylinders(),
        rec.settings.h_safe,
        0.01,
    );
    assert!(v.margin_ok, "{v:?}");
    // A finer spacing moves the least clearance only where the curve
    // leaves the start, whose own clearance is the limit there.
    assert!(
        (v.min_clearance_m - rec.metrics.min_clearance_m).abs() < 0.05,
        "{v:?} vs {:?}",
        rec.metrics
    );
    // Within a few percent of the straight line on the bundled scenario.
    assert!(rec.metrics.path_length_m < 1.3 * rec.metrics.straight_line_m);
    // The same seed gives the same plan.
    let again = plan::plan_run(
        &world,
        &cfg,
        config::Profile::Flight,
        config::Algorithm::Idoa,
        1,
        &mut |_: usize, _: u64, _: f64| {},
    );
    assert_eq!(again.control_points, planned.control_points);
}
