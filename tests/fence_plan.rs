//! The planner and the geofence: on the paper's terrain, seeds 1-20, with a
//! no-fly circle across the straight line from start to goal
//! (missions/paper-nofly.toml), every plan keeps the whole curve inside
//! the inclusion fence and outside the zone by the fence margin, and so
//! does the mission flown from it.
//!
//! The curve is judged between 20 000 points along the spline parameter,
//! each straight piece against the zones exactly; the pieces are shorter
//! than 2 cm, so what a piece can bulge from the curve is far below the
//! millimetres the margin is compared to.

use dhole::config;
use dhole::mission::fence::check::check_fence;
use dhole::mission::raw::RawHome;
use dhole::plan::pipeline::plan_mission;
use dhole::plan::{self, Site};
use std::path::Path;

fn mission() -> config::MissionConfig {
    config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/paper-nofly.toml"))
        .expect("missions/paper-nofly.toml loads")
}

/// The plan.json record of what `dhole plan` does by default (the flight
/// profile, seed 1).
fn default_plan(cfg: &config::MissionConfig) -> plan::PlanRecord {
    let world = Site::new(cfg).unwrap();
    let profile = config::Profile::Flight;
    let algo = cfg.planner.algorithm_for(profile);
    let run = plan::plan_run(
        &world,
        cfg,
        profile,
        algo,
        1,
        &mut |_: usize, _: u64, _: f64| {},
    );
    plan::record(&world, cfg, algo.name(), 1, &run, 0.0)
}

#[test]
fn every_plan_keeps_the_curve_inside_the_fence_with_the_margin() {
    let base = mission();
    let fence = base.fence().unwrap().expect("the mission has a fence");
    // The circle does sit across the straight line from start to goal.
    let straight =
        fence.segment_clearance([base.start[0], base.start[1]], [base.goal[0], base.goal[1]]);
    assert!(straight.unwrap().clearance < 0.0);
    let mut worst = f64::INFINITY;
    let mut lengths = Vec::new();
    for terrain_seed in 1..=20u64 {
        let mut cfg = base.clone();
        cfg.terrain.seed = terrain_seed;
        let record = default_plan(&cfg);
        let spline = record.spline();
        let n = 20_000;
        let pts: Vec<[f64; 2]> = (0..=n)
            .map(|i| {
                let p = spline.point(i as f64 / n as f64);
                [p.x, p.y]
            })
            .collect();
        let mut least = f64::INFINITY;
        let mut at = String::new();
        for w in pts.windows(2) {
            let near = fence.segment_clearance(w[0], w[1]).unwrap();
            if near.clearance < least {
                least = near.clearance;
                at = near.zone.name.clone();
            }
        }
        assert!(
            least >= fence.margin_m,
            "terrain seed {terrain_seed}: the curve comes {least:.3} m from `{at}`, margin {} m",
            fence.margin_m
        );
        worst = worst.min(least);
        lengths.push(record.metrics.path_length_m);
        // The mission's straight legs keep the margin too.
        let h = cfg.home.unwrap();
        let home = RawHome {
            lat: h.lat,
            lon: h.lon,
            alt_amsl: h.alt_amsl,
        };
        let planned = plan_mission(
            &record,
            home,
            &cfg.vehicle,
            cfg.vehicle.firmware,
            cfg.vehicle.alt_ref,
        )
        .unwrap();
        let broken = check_fence(&planned.mission, &fence);
        assert!(broken.is_empty(), "terrain seed {terrain_seed}: {broken:?}");
    }
    let mean = lengths.iter().sum::<f64>() / lengths.len() as f64;
    println!(
        "20 terrain seeds: least clearance of any curve from a fence line {worst:.3} m (margin {} m); mean path length {mean:.2} m",
        fence.margin_m
    );
}

#[test]
fn without_the_fence_the_paper_plans_cut_through_the_circle() {
    // The experiment means something only if the fence changes the plans:
    // the same seeds planned without the fence cross the circle.
    let base = mission();
    let fence = base.fence().unwrap().unwrap();
    let mut crossing = 0;
    for terrain_seed in 1..=5u64 {
        let mut cfg = base.clone();
        cfg.fence = None;
        cfg.terrain.seed = terrain_seed;
        let record = default_plan(&cfg);
        let cut = record.path.windows(2).any(|w| {
            fence
                .segment_clearance([w[0][0], w[0][1]], [w[1][0], w[1][1]])
                .unwrap()
                .clearance
                < 0.0
        });
        crossing += usize::from(cut);
    }
    assert!(crossing > 0, "no unfenced plan crossed the circle");
}
