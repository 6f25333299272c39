//! Eq. 1 of the paper: main peaks h*exp(-((x-xj)/r)^2 - ((y-yj)/r)^2) plus
//! small hills A*exp(-((x-xk)/sx)^2 - ((y-yk)/sy)^2), generated from a seed
//! under the rules of docs/paper-reading.md (counts and ranges, 25 m peak
//! spacing, clear zones around start and goal, regeneration when the summed
//! surface exceeds the height cap or rises under start or goal).

use super::{grid, Grid, Surface};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

/// The generator could not satisfy its rules.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TerrainError {
    /// Every retry broke a rule; the message names the rule that failed last.
    #[error("terrain seed {seed}: no terrain satisfied the rules after {retries} attempts (last failure: {last})")]
    Exhausted {
        /// Terrain seed.
        seed: u64,
        /// Attempts made.
        retries: usize,
        /// The rule the last attempt broke.
        last: String,
    },
}

/// Main peak (radius r for both axes) or small hill (sigma_x, sigma_y).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PeakKind {
    /// Main peak: an obstacle of radius r and height h.
    Peak,
    /// Small hill: an obstacle of radius max(sigma_x, sigma_y) and height A.
    Hill,
}

/// One Gaussian term of Eq. 1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Main peak or hill.
    pub kind: PeakKind,
    /// Centre east, metres.
    pub x: f64,
    /// Centre north, metres.
    pub y: f64,
    /// Amplitude, metres.
    pub height: f64,
    /// Spread along x, metres (r for a main peak).
    pub sigma_x: f64,
    /// Spread along y, metres (r for a main peak).
    pub sigma_y: f64,
}

impl Peak {
    /// Every number finite and both spreads positive: a term
    /// [`Peak::at`] can evaluate. Mission files and plan.json records
    /// are refused otherwise.
    pub(crate) fn is_well_formed(&self) -> bool {
        [self.x, self.y, self.height, self.sigma_x, self.sigma_y]
            .iter()
            .all(|v| v.is_finite())
            && self.sigma_x > 0.0
            && self.sigma_y > 0.0
    }

    /// This term's height contribution at (x, y), metres.
    #[inline]
    pub fn at(&self, x: f64, y: f64) -> f64 {
        let dx = (x - self.x) / self.sigma_x;
        let dy = (y - self.y) / self.sigma_y;
        self.height * (-(dx * dx) - dy * dy).exp()
    }

    /// The obstacle cylinder the safety cost uses for this term.
    pub fn cylinder(&self) -> Cylinder {
        Cylinder {
            x: self.x,
            y: self.y,
            radius: self.sigma_x.max(self.sigma_y),
            height: self.height,
        }
    }
}

/// A vertical obstacle cylinder standing on the datum.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Cylinder {
    /// Axis east, metres.
    pub x: f64,
    /// Axis north, metres.
    pub y: f64,
    /// Radius, metres.
    pub radius: f64,
    /// Top, metres above the datum.
    pub height: f64,
}

/// The analytic terrain of Eq. 1 over a rectangular map.
#[derive(Debug, Clone, PartialEq)]
pub struct Terrain {
    size: [f64; 2],
    peaks: Vec<Peak>,
    obstacles: Vec<Cylinder>,
}

impl Terrain {
    /// A terrain from explicit peaks (e.g. read back from plan.json).
    pub(crate) fn from_peaks(size: [f64; 2], peaks: Vec<Peak>) -> Terrain {
        let obstacles = peaks.iter().map(Peak::cylinder).collect();
        Terrain {
            size,
            peaks,
            obstacles,
        }
    }

    /// Map extent [x, y], metres.
    pub fn size(&self) -> [f64; 2] {
        self.size
    }

    /// The Gaussian terms, main peaks first.
    pub fn peaks(&self) -> &[Peak] {
        &self.peaks
    }

    /// Every peak and hill as an obstacle cylinder, in `peaks()` order.
    pub fn obstacles(&self) -> &[Cylinder] {
        &self.obstacles
    }

    /// This surface sampled every `step` metres over the map, sooner than
    /// [`Grid::sample`] and equal to its grid within rounding (the nodes
    /// come from per-axis factors of each Gaussian).
    pub fn grid(&self, step: f64) -> Grid {
        node_grid(&self.peaks, self.size, step, [f64::INFINITY; 2])
    }
}

impl Surface for Terrain {
    fn height(&self, x: f64, y: f64) -> f64 {
        self.peaks.iter().map(|p| p.at(x, y)).sum()
    }
}

/// The rules the peaks of a scenario are drawn under: counts and ranges
/// (metres), spacing and clear zones (metres), and the height caps that
/// make the generator draw again. The defaults are the paper's (Table 3).
#[derive(Debug, Clone, PartialEq)]
pub struct PeakRules {
    /// Seed of the generator.
    pub seed: u64,
    /// Fewest main peaks.
    pub peaks_min: usize,
    /// Most main peaks.
    pub peaks_max: usize,
    /// Main-peak height range [min, max], metres.
    pub peak_height: [f64; 2],
    /// Main-peak radius range [min, max], metres.
    pub peak_radius: [f64; 2],
    /// Number of small hills.
    pub hills: usize,
    /// Hill height range, metres.
    pub hill_height: [f64; 2],
    /// Hill sigma_x / sigma_y range, metres.
    pub hill_sigma: [f64; 2],
    /// Least horizontal distance between main-peak centres, metres.
    pub peak_spacing: f64,
    /// Least horizontal distance of any peak centre from start and goal, metres.
    pub clear_radius: f64,
    /// Highest the summed surface may be anywhere, metres (else draw again).
    pub max_height: f64,
    /// Highest the surface may be under start and goal, metres (else draw
    /// again).
    pub clear_height: f64,
    /// Draws allowed before giving up with [`TerrainError::Exhausted`].
    pub(crate) max_retries: usize,
    /// Mirror the drawn terrain east-west (x -> size_x - x), start and
    /// goal being given mirrored. This is the same scenario seen in a
    /// mirror: an optimizer without a bias towards the origin scores the
    /// same on both (missions/paper-mirrored.toml).
    pub(crate) mirror_x: bool,
}

impl Default for PeakRules {
    fn default() -> Self {
        PeakRules {
            seed: 1,
            peaks_min: 5,
            peaks_max: 8,
            peak_height: [30.0, 60.0],
            peak_radius: [8.0, 15.0],
            hills: 3,
            hill_height: [10.0, 25.0],
            hill_sigma: [6.0, 11.0],
            peak_spacing: 25.0,
            clear_radius: 20.0,
            max_height: 60.0,
            clear_height: 1.0,
            max_retries: 1000,
            mirror_x: false,
        }
    }
}

/// What the generator is asked for: a map of `size` metres (x, y from 0),
/// the start and goal the peaks keep clear of (map metres), the grid step
/// the height check uses (metres), and the rules; or, when `peaks` is not
/// empty, those terms as they are.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Map extent [x, y], metres.
    pub size: [f64; 2],
    /// Grid step of the height check, metres.
    pub grid_step: f64,
    /// Start [x, y, z], map metres.
    pub start: [f64; 3],
    /// Goal [x, y, z], map metres.
    pub goal: [f64; 3],
    /// How the peaks are drawn.
    pub rules: PeakRules,
    /// Explicit terms; when not empty, nothing is drawn.
    pub peaks: Vec<Peak>,
}

/// Generate the terrain of a scenario, honouring every placement rule
/// (docs/paper-reading.md).
pub(crate) fn generate(cfg: &Scenario) -> Result<Terrain, TerrainError> {
    generate_with_grid(cfg).map(|(terrain, _)| terrain)
}

/// [`generate`], and the terrain's grid every `map.grid_step` metres
/// ([`Terrain::grid`]) when the height check has already built it.
pub(crate) fn generate_with_grid(cfg: &Scenario) -> Result<(Terrain, Option<Grid>), TerrainError> {
    if !cfg.peaks.is_empty() {
        // Written down term by term: nothing to draw.
        return Ok((Terrain::from_peaks(cfg.size, cfg.peaks.clone()), None));
    }
    if cfg.rules.mirror_x {
        // Draw the unmirrored scenario (clear zones around the unmirrored
        // start and goal), then mirror every peak.
        let mut plain = cfg.clone();
        plain.rules.mirror_x = false;
        for p in [&mut plain.start, &mut plain.goal] {
            p[0] = cfg.size[0] - p[0];
        }
        let t = generate(&plain)?;
        let mut peaks = t.peaks().to_vec();
        for p in &mut peaks {
            p.x = cfg.size[0] - p.x;
        }
        return Ok((Terrain::from_peaks(t.size(), peaks), None));
    }
    let t = &cfg.rules;
    let size = cfg.size;
    let mut rng = Pcg64Mcg::seed_from_u64(t.seed);
    let mut last = String::new();
    for _ in 0..t.max_retries {
        match attempt(cfg, &mut rng) {
            Ok((peaks, grid)) => return Ok((Terrain::from_peaks(size, peaks), grid)),
            Err(why) => last = why,
        }
    }
    Err(TerrainError::Exhausted {
        seed: t.seed,
        retries: t.max_retries,
        last,
    })
}

/// One draw of all peaks (and the grid when it is the terrain's own); Err
/// names the rule that failed.
fn attempt(cfg: &Scenario, rng: &mut Pcg64Mcg) -> Result<(Vec<Peak>, Option<Grid>), String> {
    let t = &cfg.rules;
    let n_peaks = rng.random_range(t.peaks_min..=t.peaks_max);
    let mut peaks: Vec<Peak> = Vec::with_capacity(n_peaks + t.hills);
    for _ in 0..n_peaks {
        let r = uniform(rng, t.peak_radius);
        let h = uniform(rng, t.peak_height);
        let (x, y) = place(cfg, rng, |x, y| {
            peaks
                .iter()
                .all(|p| hypot(x - p.x, y - p.y) >= t.peak_spacing)
        })
        .ok_or("no room for a main peak at the required spacing")?;
        peaks.push(Peak {
            kind: PeakKind::Peak,
            x,
            y,
            height: h,
            sigma_x: r,
            sigma_y: r,
        });
    }
    for _ in 0..t.hills {
        let a = uniform(rng, t.hill_height);
        let sx = uniform(rng, t.hill_sigma);
        let sy = uniform(rng, t.hill_sigma);
        // "Centres away from the main peak areas": outside every peak's radius
        // plus the hill's own spread, so a hill never sits on a peak's flank.
        let spread = sx.max(sy);
        let mains = &peaks[..n_peaks];
        let (x, y) = place(cfg, rng, |x, y| {
            mains
                .iter()
                .all(|p| hypot(x - p.x, y - p.y) >= p.sigma_x + spread)
        })
        .ok_or("no room for a hill away from the main peaks")?;
        peaks.push(Peak {
            kind: PeakKind::Hill,
            x,
            y,
            height: a,
            sigma_x: sx,
            sigma_y: sy,
        });
    }
    let grid = check_heights(cfg, &peaks)?;
    Ok((peaks, grid))
}

/// Rejection-sample a centre inside the map, outside the start/goal clear
/// zones, that also satisfies `ok`; None after a bounded number of tries.
fn place(cfg: &Scenario, rng: &mut Pcg64Mcg, ok: impl Fn(f64, f64) -> bool) -> Option<(f64, f64)> {
    let clear = cfg.rules.clear_radius;
    for _ in 0..1000 {
        let x = rng.random::<f64>() * cfg.size[0];
        let y = rng.random::<f64>() * cfg.size[1];
        let far = |p: [f64; 3]| hypot(x - p[0], y - p[1]) >= clear;
        if far(cfg.start) && far(cfg.goal) && ok(x, y) {
            return Some((x, y));
        }
    }
    None
}

/// The summed surface must stay under the cap everywhere (checked on the
/// grid nodes and at every centre) and nearly flat under start and goal.
/// Gives back the grid built on the nodes when it is the terrain's own:
/// the map is a whole number of steps, so no node coordinate was capped
/// at the far edge.
fn check_heights(cfg: &Scenario, peaks: &[Peak]) -> Result<Option<Grid>, String> {
    let t = &cfg.rules;
    let h = |x: f64, y: f64| peaks.iter().map(|p| p.at(x, y)).sum::<f64>();
    for p in [cfg.start, cfg.goal] {
        let z = h(p[0], p[1]);
        if z > t.clear_height {
            return Err(format!(
                "surface {z:.2} m under start/goal is above terrain.clear_height"
            ));
        }
    }
    let over = |z: f64| z > t.max_height;
    if peaks.iter().any(|p| over(h(p.x, p.y))) {
        return Err("summed surface exceeds terrain.max_height at a peak".into());
    }
    let step = cfg.grid_step;
    let size = cfg.size;
    let grid = node_grid(peaks, size, step, size);
    if over(grid.max()) {
        return Err("summed surface exceeds terrain.max_height".into());
    }
    let n = grid::dims(size, step);
    let whole = (0..2).all(|k| n[k] as f64 * step <= size[k]);
    Ok(whole.then_some(grid))
}

/// The grid over a map of `size` every `step` metres on the summed surface
/// of `peaks`, node coordinates capped at `cap` (see [`NodeRows`]).
fn node_grid(peaks: &[Peak], size: [f64; 2], step: f64, cap: [f64; 2]) -> Grid {
    let rows = NodeRows::new(peaks, grid::dims(size, step), step, cap);
    Grid::from_rows(size, step, |j, out| rows.row(j, out))
}

/// The summed surface at the grid nodes (i step, j step), a row of nodes
/// at a time, each coordinate capped at `cap`.
///
/// Each term of Eq. 1 splits into a factor per axis, h exp(-dx^2 - dy^2) =
/// (h exp(-dx^2)) exp(-dy^2), so the exponentials are taken once per node
/// column and row and a node costs one product per peak (a grid of 40 000
/// nodes and 11 peaks: 400 exponentials instead of 440 000). The product
/// differs from the joint exponential by a few units in the last place,
/// some 1e-14 m; the grid's own interpolation error is about 0.1 m.
struct NodeRows {
    /// Per peak, h exp(-dx^2) at each node column.
    columns: Vec<Vec<f64>>,
    /// Per peak, exp(-dy^2) at each node row.
    rows: Vec<Vec<f64>>,
}

impl NodeRows {
    fn new(peaks: &[Peak], [nx, ny]: [usize; 2], step: f64, cap: [f64; 2]) -> NodeRows {
        // exp(-(((i step) - centre) / sigma)^2) along one axis, per peak.
        let factors = |n: usize, cap: f64, axis: fn(&Peak) -> (f64, f64)| -> Vec<Vec<f64>> {
            peaks
                .iter()
                .map(|p| {
                    let (centre, sigma) = axis(p);
                    (0..=n)
                        .map(|i| {
                            let d = ((i as f64 * step).min(cap) - centre) / sigma;
                            (-(d * d)).exp()
                        })
                        .collect()
                })
                .collect()
        };
        let mut columns = factors(nx, cap[0], |p| (p.x, p.sigma_x));
        for (p, column) in peaks.iter().zip(&mut columns) {
            column.iter_mut().for_each(|e| *e *= p.height);
        }
        NodeRows {
            columns,
            rows: factors(ny, cap[1], |p| (p.y, p.sigma_y)),
        }
    }

    /// The heights of node row j into `out` (one per node column).
    fn row(&self, j: usize, out: &mut [f64]) {
        out.fill(0.0);
        // Peak by peak, so each node's sum is taken in peak order.
        for (hx, ey) in self.columns.iter().zip(&self.rows) {
            let e = ey[j];
            for (z, &h) in out.iter_mut().zip(hx) {
                *z += h * e;
            }
        }
    }
}

fn uniform(rng: &mut Pcg64Mcg, range: [f64; 2]) -> f64 {
    range[0] + (range[1] - range[0]) * rng.random::<f64>()
}

fn hypot(dx: f64, dy: f64) -> f64 {
    (dx * dx + dy * dy).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's scenario (missions/paper.toml).
    fn paper() -> Scenario {
        Scenario {
            size: [100.0, 100.0],
            grid_step: 0.5,
            start: [10.0, 10.0, 10.0],
            goal: [90.0, 90.0, 30.0],
            rules: PeakRules::default(),
            peaks: Vec::new(),
        }
    }

    #[test]
    fn the_grid_from_the_check_is_the_terrain_s_own() {
        let mut cfg = paper();
        let (t, grid) = generate_with_grid(&cfg).unwrap();
        let reused = grid.expect("100 m is a whole number of 0.5 m steps");
        assert_eq!(reused, t.grid(0.5));
        // Not a whole number of steps: the check caps the last node at the
        // edge, the grid does not, so nothing is handed over.
        cfg.grid_step = 0.3;
        assert!(generate_with_grid(&cfg).unwrap().1.is_none());
        cfg.grid_step = 0.5;
        cfg.rules.mirror_x = true;
        assert!(generate_with_grid(&cfg).unwrap().1.is_none());
    }

    #[test]
    fn node_heights_by_rows_and_columns_are_those_of_the_sum_within_rounding() {
        let t = generate(&paper()).unwrap();
        let h = |x: f64, y: f64| t.height(x, y);
        // A few ulp of each 60 m term: far below the grid's 0.1 m.
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12;
        for step in [0.5, 0.3, 7.0] {
            let n = grid::dims(t.size(), step);
            let rows = NodeRows::new(t.peaks(), n, step, t.size());
            let mut fast = vec![0.0; (n[0] + 1) * (n[1] + 1)];
            for (j, out) in fast.chunks_exact_mut(n[0] + 1).enumerate() {
                rows.row(j, out);
            }
            let plain = grid::node_heights(&h, n, step, t.size());
            assert_eq!(fast.len(), plain.len());
            assert!(
                fast.iter().zip(&plain).all(|(&a, &b)| close(a, b)),
                "step {step}"
            );
            assert!(
                fast.iter().zip(&plain).any(|(a, b)| a != b),
                "step {step}: not exercised"
            );
            let (fast, plain) = (t.grid(step), Grid::sample(&t, t.size(), step));
            for k in 0..=400 {
                let (x, y) = (k as f64 * 0.25, (k * 37 % 401) as f64 * 0.25);
                assert!(
                    close(fast.height(x, y), plain.height(x, y)),
                    "step {step} at ({x}, {y})"
                );
            }
        }
    }

    #[test]
    fn every_rule_holds_over_200_seeds() {
        let mut cfg = paper();
        cfg.grid_step = 1.0;
        for seed in 0..200 {
            cfg.rules.seed = seed;
            let t = generate(&cfg).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            let mains: Vec<_> = t
                .peaks()
                .iter()
                .filter(|p| p.kind == PeakKind::Peak)
                .collect();
            let hills: Vec<_> = t
                .peaks()
                .iter()
                .filter(|p| p.kind == PeakKind::Hill)
                .collect();
            assert!((5..=8).contains(&mains.len()), "seed {seed}");
            assert_eq!(hills.len(), 3);
            for p in &mains {
                assert!((30.0..=60.0).contains(&p.height) && (8.0..=15.0).contains(&p.sigma_x));
                assert_eq!(p.sigma_x, p.sigma_y);
            }
            for h in &hills {
                assert!((10.0..=25.0).contains(&h.height));
                assert!((6.0..=11.0).contains(&h.sigma_x) && (6.0..=11.0).contains(&h.sigma_y));
            }
            for (i, a) in mains.iter().enumerate() {
                for b in &mains[i + 1..] {
                    assert!(
                        hypot(a.x - b.x, a.y - b.y) >= 25.0,
                        "seed {seed}: peaks too close"
                    );
                }
            }
            for p in t.peaks() {
                assert!((0.0..=100.0).contains(&p.x) && (0.0..=100.0).contains(&p.y));
                for s in [cfg.start, cfg.goal] {
                    assert!(
                        hypot(p.x - s[0], p.y - s[1]) >= 20.0,
                        "seed {seed}: centre in a clear zone"
                    );
                }
            }
            assert!(
                t.height(10.0, 10.0) <= 1.0 && t.height(90.0, 90.0) <= 1.0,
                "seed {seed}"
            );
            let grid = Grid::sample(&t, t.size(), 1.0);
            assert!(grid.max() <= 60.0, "seed {seed}: surface above 60 m");
            assert_eq!(t.obstacles().len(), t.peaks().len());
        }
    }

    #[test]
    fn same_seed_same_terrain_other_seed_other_terrain() {
        let cfg = paper();
        assert_eq!(generate(&cfg).unwrap(), generate(&cfg).unwrap());
        let mut other = cfg.clone();
        other.rules.seed = 2;
        assert_ne!(generate(&cfg).unwrap(), generate(&other).unwrap());
    }

    #[test]
    fn mirror_x_mirrors_the_peaks_of_the_plain_scenario() {
        let plain = paper();
        let mut mirrored = paper();
        mirrored.rules.mirror_x = true;
        mirrored.start[0] = 90.0;
        mirrored.goal[0] = 10.0;
        let (a, b) = (generate(&plain).unwrap(), generate(&mirrored).unwrap());
        for (p, q) in a.peaks().iter().zip(b.peaks()) {
            assert!((q.x - (100.0 - p.x)).abs() < 1e-12 && q.y == p.y && q.height == p.height);
        }
        assert!((a.height(30.0, 40.0) - b.height(70.0, 40.0)).abs() < 1e-9);
    }

    #[test]
    fn impossible_rules_give_an_error_not_a_hang() {
        let mut cfg = paper();
        cfg.rules.peaks_min = 8;
        cfg.rules.peak_spacing = 90.0;
        cfg.rules.max_retries = 5;
        let e = generate(&cfg).unwrap_err().to_string();
        assert!(e.contains("5 attempts"), "{e}");
    }

    #[test]
    fn grid_error_against_the_analytic_surface_is_bounded() {
        let mut cfg = paper();
        for seed in 0..20 {
            cfg.rules.seed = seed;
            let t = generate(&cfg).unwrap();
            let grid = Grid::sample(&t, t.size(), 0.5);
            let mut worst: f64 = 0.0;
            for i in 0..=400 {
                for j in 0..=400 {
                    let (x, y) = (i as f64 * 0.2487, j as f64 * 0.2491);
                    worst = worst.max((grid.height(x, y) - t.height(x, y)).abs());
                }
            }
            // The bound stated in grid.rs: about 0.1 m for the steepest peak.
            assert!(worst < 0.12, "seed {seed}: grid error {worst} m");
        }
    }
}
