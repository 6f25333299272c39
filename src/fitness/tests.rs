//! Tests of the fitness: each equation's terms on hand-made cases, the
//! d_min repair, and the staged evaluation against a one-pass form, the
//! early stop against the exact cost and the AVX2 build against the
//! baseline, all bit for bit.

use super::passes::{PairSum, Sums};
use super::*;

/// Flat ground at height `z0`.
struct Flat(f64);
impl Surface for Flat {
    fn height(&self, _x: f64, _y: f64) -> f64 {
        self.0
    }
}

fn params() -> FitnessParams {
    FitnessParams {
        weights: [0.3, 0.4, 0.3],
        h_safe: 10.0,
        band: 3.0,
        r_max: 2.0,
        d_min: 5.0,
        size: [100.0, 100.0],
    }
}

/// One cylinder at (50, 50), r = 10, top 20 m; flat ground at 0.
fn problem() -> PathProblem<Flat> {
    let o = [Cylinder {
        x: 50.0,
        y: 50.0,
        radius: 10.0,
        height: 20.0,
    }];
    PathProblem::new(
        Flat(0.0),
        &o,
        params(),
        [10.0, 10.0, 10.0],
        [90.0, 90.0, 10.0],
        2,
        100,
        [0.0, 100.0],
    )
}

/// Two free points over flat ground at -3 m with no obstacles.
fn open_ground(start: [f64; 3], goal: [f64; 3]) -> PathProblem<Flat> {
    PathProblem::new(Flat(-3.0), &[], params(), start, goal, 2, 100, [0.0, 100.0])
}

fn close(a: f64, b: f64) {
    assert!((a - b).abs() < 1e-9 * b.abs().max(1.0), "{a} != {b}");
}

#[test]
fn terrain_terms_eqs_4_5_6() {
    let p = problem();
    // Eq. 4: delta = 4 < h_safe: 500 * 6^2.
    close(p.point_penalty([10.0, 10.0, 4.0]), 18_000.0);
    // Eq. 5: delta = 11 in [10, 12): 10 * 1^2.
    close(p.point_penalty([10.0, 10.0, 11.0]), 10.0);
    // Neither: delta = 13 in [12, 15].
    close(p.point_penalty([10.0, 10.0, 13.0]), 0.0);
    // Eq. 6: delta = 18 > 15: 20 * 3^2.
    close(p.point_penalty([10.0, 10.0, 18.0]), 180.0);
}

#[test]
fn obstacle_terms_eqs_7_8_9_and_boundary() {
    let p = problem();
    // Eq. 7: d = 5 < r, z = 25 < 20 + 10: 1500 * 5^2; terrain term: delta 25 > 15: 20 * 10^2.
    close(p.point_penalty([55.0, 50.0, 25.0]), 37_500.0 + 2_000.0);
    // Eq. 8: d = 5 < r, z = 30 >= 30: 100 * (1 - 0.5)^2; terrain: 20 * 15^2.
    close(p.point_penalty([55.0, 50.0, 30.0]), 25.0 + 4_500.0);
    // Eq. 9: d = 11 in [r, r + 3]: 50 * (1 - 1/3)^2; delta 13: no terrain term.
    close(
        p.point_penalty([61.0, 50.0, 13.0]),
        50.0 * (2.0f64 / 3.0).powi(2),
    );
    // Outside the band: nothing.
    close(p.point_penalty([63.5, 50.0, 13.0]), 0.0);
    // Boundary: x < 0, delta 13.
    close(p.point_penalty([-1.0, 50.0, 13.0]), 10_000.0);
    close(p.point_penalty([50.0, 100.5, 13.0]), 10_000.0);
}

#[test]
fn straight_path_has_length_d_no_turns_no_loop() {
    // Free points on the start-goal line, 13 m above flat ground at -3.
    let p = open_ground([10.0, 10.0, 10.0], [90.0, 90.0, 10.0]);
    let x = [30.0, 30.0, 10.0, 70.0, 70.0, 10.0];
    let t = p.terms(&x);
    let d = 80.0 * 2f64.sqrt();
    close(t.length, d);
    assert!(t.smoothness.abs() < 1e-9);
    close(t.loop_penalty, 0.0);
    close(t.safety, 0.0);
    close(t.total, 0.3 * d);
}

#[test]
fn the_length_floor_never_passes_the_length_of_a_straight_path() {
    // On a straight path the floor from the first samples and a line
    // to the last is the whole length but for rounding: a move that
    // costs less than the bound must still be costed in full.
    use rand::Rng as _;
    let mut draws = crate::optim::rng(3);
    for _ in 0..2000 {
        let mut r = || 100.0 * draws.random::<f64>();
        let (start, goal) = ([r(), r(), r()], [r(), r(), r()]);
        let p = open_ground(start, goal);
        let on_line = |t: f64| (0..3).map(move |k| start[k] + t * (goal[k] - start[k]));
        let x: Vec<f64> = on_line(0.3).chain(on_line(0.6)).collect();
        let f = p.cost(&x);
        let above = f.next_up();
        assert_eq!(p.cost_below(&x, above).to_bits(), f.to_bits(), "{x:?}");
    }
}

#[test]
fn loop_penalty_when_path_is_over_twice_the_straight_line() {
    let p = open_ground([10.0, 50.0, 10.0], [20.0, 50.0, 10.0]);
    // Out to x = 60 and back along the same line: L/D well above 2.
    let x = [60.0, 50.0, 10.0, 60.0, 50.0, 10.0];
    let t = p.terms(&x);
    let samples = p.samples(&x);
    let l: f64 = samples.windows(2).map(|w| dist(w[0], w[1])).sum();
    close(t.length, l);
    assert!(l / 10.0 > 2.0);
    close(t.loop_penalty, 1000.0 * (l / 10.0 - 1.0));
    // A path only a little longer than D is not a loop.
    let x = [13.0, 51.0, 10.0, 17.0, 51.0, 10.0];
    assert_eq!(p.terms(&x).loop_penalty, 0.0);
}

#[test]
fn smoothness_is_mean_of_50_theta_squared_and_zero_segments_are_safe() {
    let p = open_ground([10.0, 10.0, 10.0], [90.0, 10.0, 10.0]);
    let x = [40.0, 40.0, 10.0, 60.0, 40.0, 10.0];
    let s = p.samples(&x);
    let mut sum = 0.0;
    for i in 1..s.len() - 1 {
        let a = nalgebra::Vector3::from(s[i]) - nalgebra::Vector3::from(s[i - 1]);
        let b = nalgebra::Vector3::from(s[i + 1]) - nalgebra::Vector3::from(s[i]);
        sum += 50.0 * a.angle(&b).powi(2);
    }
    close(p.terms(&x).smoothness, sum / 98.0);
    // Every free point on the start: zero-length segments give finite terms.
    let x = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0];
    assert!(p.terms(&x).total.is_finite());
}

#[test]
fn repair_stretches_control_points_to_d_min() {
    let p = problem();
    let mut x = vec![11.0, 10.0, 10.0, 12.0, 10.0, 10.0];
    p.repair(&mut x);
    let poly = p.polygon(&x);
    for w in poly.windows(2) {
        assert!(dist(w[0], w[1]) >= 5.0 - 1e-9, "{:?}", poly);
    }
    // Already spaced points are left alone.
    let mut y = vec![30.0, 30.0, 10.0, 60.0, 60.0, 10.0];
    p.repair(&mut y);
    assert_eq!(y, vec![30.0, 30.0, 10.0, 60.0, 60.0, 10.0]);
}

#[test]
fn repair_clamps_to_the_box_as_f64_clamp_does() {
    // Spaced points, so only the box acts: out of it on both sides,
    // and a negative zero at the lower bound, which stays negative.
    let p = problem();
    let x = [-0.0, 40.0, -7.0, 60.0, 140.0, -0.0];
    let mut y = x;
    p.repair(&mut y);
    for (i, (v, w)) in x.iter().zip(y).enumerate() {
        let want = v.clamp(p.lower()[i], p.upper()[i]);
        assert_eq!(w.to_bits(), want.to_bits(), "coordinate {i}");
    }
    assert_eq!(y[0].to_bits(), (-0.0f64).to_bits());
}

#[test]
fn apart_is_the_root_test_around_d_min() {
    // Squares from 200 ulp under d_min^2 to 200 over, where the test by
    // the square hands over to the root.
    for d_min in [5.0f64, 0.1, 7.3, 1e-3, 123.456] {
        let sq = (d_min * d_min).to_bits();
        for k in -200i64..=200 {
            let d2 = f64::from_bits(sq.wrapping_add_signed(k));
            assert_eq!(apart(d2, d_min), d2.sqrt() >= d_min, "d_min {d_min} k {k}");
        }
        assert!(apart(4.0 * d_min * d_min, d_min));
        assert!(!apart(0.25 * d_min * d_min, d_min));
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The fitness as one straightforward pass over the samples, each
/// sum over the per-sample terms in sample order taken as
/// [`PairSum`] takes it: what `terms` must equal bit for bit.
fn one_pass<S: Surface>(p: &PathProblem<S>, x: &[f64]) -> FitnessTerms {
    let pts = p.samples(x);
    let m = pts.len();
    let safety: Vec<f64> = pts.iter().map(|&q| p.point_penalty(q)).collect();
    let (mut lengths, mut turns, mut sharp) = (vec![], vec![], 0usize);
    for i in 1..m {
        let v = sub(pts[i], pts[i - 1]);
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        lengths.push(len);
        if i >= 2 {
            let u = sub(pts[i - 1], pts[i - 2]);
            let ulen = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
            let mut turn = 0.0;
            if ulen > 0.0 && len > 0.0 {
                let cos =
                    ((u[0] * v[0] + u[1] * v[1] + u[2] * v[2]) / (ulen * len)).clamp(-1.0, 1.0);
                let theta = crate::util::fastmath::acos(cos);
                turn = W_TURN * theta * theta;
                sharp += usize::from(cos < COS_SHARP_TURN);
            }
            turns.push(turn);
        }
    }
    p.combine(
        m,
        Sums {
            length: PairSum::of(&lengths),
            safety: PairSum::of(&safety),
            turn_sum: PairSum::of(&turns),
            sharp,
        },
    )
}

/// The paper's terrain and the grid the optimizer reads.
struct PaperWorld {
    terrain: crate::terrain::Terrain,
    grid: crate::terrain::Grid,
}

impl PaperWorld {
    /// The paper's problem on the grid, with the settings of `cfg`.
    fn problem(&self, cfg: &MissionConfig) -> PathProblem<&crate::terrain::Grid> {
        PathProblem::from_config(cfg, &self.grid, self.terrain.obstacles())
    }
}

/// missions/paper.toml and its terrain.
fn paper_world() -> (MissionConfig, PaperWorld) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper.toml");
    let cfg = crate::config::load(std::path::Path::new(path)).unwrap();
    let terrain = crate::terrain::gaussian::generate(&cfg.scenario()).unwrap();
    let grid = terrain.grid(cfg.map.grid_step);
    (cfg, PaperWorld { terrain, grid })
}

#[test]
fn cost_below_is_exact_under_the_bound_and_a_floor_from_it() {
    use rand::{Rng, SeedableRng};
    let (cfg, world) = paper_world();
    let p = world.problem(&cfg);
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let mut floors = 0;
    for _ in 0..300 {
        let mut x: Vec<f64> = (0..p.dim())
            .map(|i| rng.random_range(p.lower()[i]..=p.upper()[i]))
            .collect();
        p.repair(&mut x);
        let f = p.cost(&x);
        let below = f64::from_bits(f.to_bits() - 1);
        for bound in [0.0, f * 0.1, f * 0.5, below, f, f * 1.5, f64::INFINITY] {
            let g = p.cost_below(&x, bound);
            if f < bound {
                assert_eq!(g.to_bits(), f.to_bits(), "bound {bound}");
            } else {
                assert!(bound <= g && g <= f, "{g} not in [{bound}, {f}]");
                floors += usize::from(g < f);
            }
        }
    }
    // Most random paths are sure to lose long before the end.
    assert!(floors > 600, "stopped early {floors} times");
    // A negative weight makes partial sums no bound: always exact.
    let mut neg = params();
    neg.weights = [0.5, 0.6, -0.1];
    let q = PathProblem::new(
        Flat(0.0),
        &[],
        neg,
        [10.0; 3],
        [90.0; 3],
        2,
        100,
        [0.0, 100.0],
    );
    let x = [30.0, 70.0, 1.0, 70.0, 30.0, 1.0];
    assert_eq!(q.cost_below(&x, 0.0).to_bits(), q.cost(&x).to_bits());
}

#[test]
fn staged_evaluation_equals_one_pass_bit_for_bit() {
    use rand::SeedableRng;
    let (cfg, world) = paper_world();
    let mut rng = rand::rngs::StdRng::seed_from_u64(7);
    for samples in [100, 3, 200] {
        let mut cfg = cfg.clone();
        cfg.planner.samples = samples;
        let p = world.problem(&cfg);
        for x in random_paths(&p, &mut rng, 300) {
            assert_same_terms(&p, &x);
        }
    }
}

/// `n` random points in the box, every third bunched near the start
/// (zero-length segments, sharp turns, loops).
fn random_paths<S: Surface>(
    p: &PathProblem<S>,
    rng: &mut rand::rngs::StdRng,
    n: usize,
) -> Vec<Vec<f64>> {
    use rand::Rng;
    let point = |k: usize, rng: &mut rand::rngs::StdRng| {
        (0..p.dim())
            .map(|i| {
                let (lo, hi) = (p.lower()[i], p.upper()[i]);
                if k.is_multiple_of(3) {
                    lo + (hi - lo) * rng.random::<f64>() * 0.05
                } else {
                    rng.random_range(lo..=hi)
                }
            })
            .collect()
    };
    (0..n).map(|k| point(k, rng)).collect()
}

fn bits(t: FitnessTerms) -> [u64; 5] {
    [t.total, t.length, t.safety, t.smoothness, t.loop_penalty].map(f64::to_bits)
}

#[test]
fn avx2_build_equals_the_baseline_bit_for_bit() {
    use rand::SeedableRng;
    if !crate::util::cpu::avx2() {
        eprintln!("AVX2 is off here: only the baseline build runs");
    }
    let (cfg, world) = paper_world();
    let wide = world.problem(&cfg);
    let mut plain = world.problem(&cfg);
    plain.avx2 = false;
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    for x in random_paths(&wide, &mut rng, 500) {
        let (a, b) = (wide.terms(&x), plain.terms(&x));
        assert_eq!(bits(a), bits(b), "{a:?} vs {b:?}");
        // And stopped early: the same lower bound at the same point.
        for bound in [a.total * 0.5, a.total * 0.9, 150.0] {
            let (a, b) = (wide.cost_below(&x, bound), plain.cost_below(&x, bound));
            assert_eq!(a.to_bits(), b.to_bits(), "bound {bound}");
        }
    }
}

fn assert_same_terms<S: Surface>(p: &PathProblem<S>, x: &[f64]) {
    let (a, b) = (p.terms(x), one_pass(p, x));
    assert_eq!(bits(a), bits(b), "{a:?} vs {b:?}");
}

#[test]
fn many_obstacles_are_all_counted() {
    // 150 small cylinders over the whole map, and paths that weave
    // through them: the runs' culling skips only obstacles out of reach.
    use rand::{Rng, SeedableRng};
    let cylinders: Vec<Cylinder> = (0..150)
        .map(|k| Cylinder {
            x: 4.0 + (k % 15) as f64 * 6.5,
            y: 4.0 + (k / 15) as f64 * 9.5,
            radius: 1.0 + (k % 4) as f64,
            height: 5.0 + (k % 7) as f64 * 4.0,
        })
        .collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    // 300 samples: more runs than one obstacle is tested against at once.
    for samples in [100, 300] {
        let p = PathProblem::new(
            Flat(0.0),
            &cylinders,
            params(),
            [1.0, 1.0, 10.0],
            [99.0, 99.0, 10.0],
            6,
            samples,
            [0.0, 40.0],
        );
        for _ in 0..200 {
            let x: Vec<f64> = (0..p.dim())
                .map(|i| rng.random_range(p.lower()[i]..=p.upper()[i]))
                .collect();
            assert_same_terms(&p, &x);
        }
    }
}
