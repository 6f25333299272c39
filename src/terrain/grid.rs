//! Eq. 1 sampled once onto a regular grid and read back by bilinear
//! interpolation: the paper's "elevation obtained via interpolation", and
//! far cheaper than summing every Gaussian at each path sample.
//!
//! Error bound: bilinear interpolation of a C2 surface is off by at most
//! (h^2 / 8) * (|f_xx| + |f_yy|) + (h^2/4)|f_xy| on a cell of side h; for the
//! paper's steepest peak (60 m, r = 8 m) at h = 0.5 m that is about 0.1 m,
//! which the unit test checks against the analytic sum.

use super::strip::Strip;
use super::Surface;
use crate::util::fastmath::{at_least, at_most};

/// Heights on a regular grid covering [0, size_x] x [0, size_y].
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// Nodes per row, nx + 1.
    row: usize,
    inv_step: f64,
    /// Largest grid coordinate a lookup may take, just inside the last cell
    /// so the cell index needs no extra clamp.
    gmax: [f64; 2],
    /// Highest node value, metres.
    max: f64,
    /// Row j of nodes beside row j + 1: for each node column i, the pair
    /// [z(i, j), z(i, j + 1)], `ny` rows of `row` pairs. A cell's four
    /// corners are then two neighbouring pairs, one 32-byte read after one
    /// bounds check, in the order the interpolation takes them. The grid
    /// holds each height twice, half of what four corners per cell would
    /// take (the paper's map: 0.64 MB), so a run has fewer cache misses
    /// and start-up touches less memory.
    pairs: Vec<[f64; 2]>,
    /// For a grid over a strip ([`Grid::over_strip`]), the strip of its
    /// own coordinates (the wall ring included): lookups turn map points
    /// into it first. None: the grid's axes are the map's.
    frame: Option<Strip>,
}

/// Node counts (cells) along x and y for a map of `size` at `step`.
pub fn dims(size: [f64; 2], step: f64) -> [usize; 2] {
    size.map(|s| (s / step).ceil().max(1.0) as usize)
}

/// `height` at the nodes (i step, j step) for i in 0..=nx, j in 0..=ny,
/// each coordinate capped at `cap`, row-major (rows of nx + 1), computed
/// on all cores, each node as one thread would compute it (so the heights
/// do not depend on how the work is split).
pub(crate) fn node_heights(
    height: &(impl Fn(f64, f64) -> f64 + Sync),
    [nx, ny]: [usize; 2],
    step: f64,
    cap: [f64; 2],
) -> Vec<f64> {
    let row = nx + 1;
    let mut z = vec![0.0; row * (ny + 1)];
    crate::terrain::fill_nodes(&mut z, |k| {
        let (i, j) = (k % row, k / row);
        height((i as f64 * step).min(cap[0]), (j as f64 * step).min(cap[1]))
    });
    z
}

impl Grid {
    /// Sample `surface` every `step` metres over the map (the last row and
    /// column sit on or just beyond the far edge).
    pub fn sample(surface: &impl Surface, size: [f64; 2], step: f64) -> Grid {
        let n = dims(size, step);
        let z = node_heights(&|x, y| surface.height(x, y), n, step, [f64::INFINITY; 2]);
        Grid::from_nodes(size, step, &z)
    }

    /// A grid over a map of `size` from node heights every `step` metres,
    /// laid out as [`node_heights`] gives them.
    ///
    /// # Panics
    /// When `z` does not hold (nx + 1) (ny + 1) heights.
    pub(crate) fn from_nodes(size: [f64; 2], step: f64, z: &[f64]) -> Grid {
        let [nx, ny] = dims(size, step);
        assert_eq!(z.len(), (nx + 1) * (ny + 1), "one height per grid node");
        let row = nx + 1;
        Grid::from_rows(size, step, |j, out| {
            out.copy_from_slice(&z[j * row..(j + 1) * row])
        })
    }

    /// A grid over a map of `size` from its rows of node heights every
    /// `step` metres: `row(j, out)` writes the nx + 1 heights of node row
    /// j (y = j step) into `out`. Each row is asked for once and held only
    /// until the next one is in (no array of all the nodes).
    pub(crate) fn from_rows(size: [f64; 2], step: f64, row: impl FnMut(usize, &mut [f64])) -> Grid {
        Grid::from_rows_n(dims(size, step), step, row)
    }

    /// [`Grid::from_rows`] with the cell counts given.
    fn from_rows_n(
        [nx, ny]: [usize; 2],
        step: f64,
        mut row: impl FnMut(usize, &mut [f64]),
    ) -> Grid {
        let inside = |n: usize| n as f64 * (1.0 - 1e-12);
        let n = nx + 1;
        let (mut lower, mut upper) = (vec![0.0; n], vec![0.0; n]);
        row(0, &mut lower);
        let mut max = lower.iter().copied().fold(f64::MIN, f64::max);
        // Row by row into room made once.
        let mut pairs = Vec::with_capacity(n * ny);
        for j in 1..=ny {
            row(j, &mut upper);
            max = upper.iter().copied().fold(max, f64::max);
            pairs.extend(lower.iter().zip(&upper).map(|(&a, &b)| [a, b]));
            std::mem::swap(&mut lower, &mut upper);
        }
        Grid {
            row: n,
            inv_step: 1.0 / step,
            gmax: [inside(nx), inside(ny)],
            max,
            pairs,
            frame: None,
        }
    }

    /// A grid over `strip` every `step` metres along and across it, from
    /// `height(x, y)` at map points: nodes on the strip and one step
    /// beyond its far edges, ringed by one more node of `wall` metres on
    /// every side. Lookups beyond the strip read the wall (the nearest
    /// edge of the ring), so a path leaving the strip meets ground at
    /// `wall` within one step of it. `height` is asked once per node, on
    /// all cores; [`Grid::max`] is the highest node off the ring.
    pub(crate) fn over_strip(
        strip: &Strip,
        step: f64,
        wall: f64,
        height: impl Fn(f64, f64) -> f64 + Sync + Send,
    ) -> Grid {
        let [cu, cv] = dims(strip.size, step);
        let n = [cu + 2, cv + 2];
        let frame = strip.grown(step);
        let row = n[0] + 1;
        let mut z = vec![0.0; row * (n[1] + 1)];
        crate::terrain::fill_nodes(&mut z, |k| {
            let (i, j) = (k % row, k / row);
            if i == 0 || j == 0 || i == n[0] || j == n[1] {
                wall
            } else {
                let p = frame.to_map(i as f64 * step, j as f64 * step);
                height(p[0], p[1])
            }
        });
        // The highest ground, not counting walls inside the strip (where
        // its caller has no ground).
        let max = (1..n[1])
            .flat_map(|j| (1..n[0]).map(move |i| j * row + i))
            .map(|k| z[k])
            .filter(|&h| h != wall)
            .fold(f64::MIN, f64::max);
        let mut g = Grid::from_rows_n(n, step, |j, out| {
            out.copy_from_slice(&z[j * row..(j + 1) * row])
        });
        g.max = max;
        g.frame = Some(frame);
        g
    }

    /// Lowest and highest node, metres (a strip grid's wall ring left out).
    pub fn range(&self) -> [f64; 2] {
        let nx = self.row - 1;
        let ny = self.pairs.len() / self.row;
        let ring = usize::from(self.frame.is_some());
        let mut r = [f64::INFINITY, f64::NEG_INFINITY];
        for j in ring..=ny - ring {
            for i in ring..=nx - ring {
                let z = self.node(i, j);
                r = [r[0].min(z), r[1].max(z)];
            }
        }
        r
    }

    /// Whether any node is NaN (a height that could not be had).
    pub(crate) fn has_nan(&self) -> bool {
        self.pairs.iter().any(|p| p[0].is_nan() || p[1].is_nan())
    }

    /// Map point -> the grid's own coordinates.
    #[inline(always)]
    fn own(&self, x: f64, y: f64) -> (f64, f64) {
        match &self.frame {
            None => (x, y),
            Some(s) => s.to_uv(x, y),
        }
    }

    /// Highest node value, metres.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// The height of node (i, j).
    fn node(&self, i: usize, j: usize) -> f64 {
        let ny = self.pairs.len() / self.row;
        if j < ny {
            self.pairs[j * self.row + i][0]
        } else {
            self.pairs[(ny - 1) * self.row + i][1]
        }
    }

    /// This grid with every node raised to the highest node within
    /// `radius` metres plus one node along each axis: at any point, at
    /// least as high as this grid anywhere within `radius` horizontally of
    /// it (a point's cell corners and those of any point within `radius`
    /// are all within that many nodes of each other). A path that keeps a
    /// clearance over it keeps that clearance over this grid along any
    /// track within `radius` of its own.
    pub(crate) fn dilated(&self, radius: f64) -> Grid {
        let nx = self.row - 1;
        let ny = self.pairs.len() / self.row;
        let k = if radius > 0.0 && radius.is_finite() {
            (radius * self.inv_step).ceil() as usize + 1
        } else {
            0
        };
        // Separable: the maximum along rows, then along columns.
        let mut along = vec![0.0; (nx + 1) * (ny + 1)];
        for j in 0..=ny {
            for i in 0..=nx {
                let (lo, hi) = (i.saturating_sub(k), (i + k).min(nx));
                along[j * (nx + 1) + i] =
                    (lo..=hi).map(|q| self.node(q, j)).fold(f64::MIN, f64::max);
            }
        }
        let mut z = vec![0.0; (nx + 1) * (ny + 1)];
        for j in 0..=ny {
            let (lo, hi) = (j.saturating_sub(k), (j + k).min(ny));
            for i in 0..=nx {
                z[j * (nx + 1) + i] = (lo..=hi)
                    .map(|q| along[q * (nx + 1) + i])
                    .fold(f64::MIN, f64::max);
            }
        }
        let pairs = (0..ny)
            .flat_map(|j| (0..=nx).map(move |i| (i, j)))
            .map(|(i, j)| [z[j * (nx + 1) + i], z[(j + 1) * (nx + 1) + i]])
            .collect();
        Grid {
            row: self.row,
            inv_step: self.inv_step,
            gmax: self.gmax,
            // The highest of the maxima is the highest node (and a strip's
            // wall stays out of it).
            max: self.max,
            pairs,
            frame: self.frame,
        }
    }
}

impl Grid {
    /// The cell holding (x, y) (clamped onto the map), as the index of its
    /// lower-left corner's pair, and the point's offsets in it, in cells.
    /// The index comes from rounding by adding 2^52 instead of a
    /// float-to-integer conversion, whose out-of-range handling keeps a
    /// loop of these from vectorising.
    #[inline(always)]
    fn locate(&self, x: f64, y: f64) -> (u64, f64, f64) {
        // Not clamp: no assertion on the hot path, and NaN lands on an
        // edge instead of panicking.
        let gx = at_most(at_least(x * self.inv_step, 0.0), self.gmax[0]);
        let gy = at_most(at_least(y * self.inv_step, 0.0), self.gmax[1]);
        let (i, j) = (floor(gx), floor(gy));
        let index = j * self.row as f64 + i + TWO_52;
        (index.to_bits() & MANTISSA, gx - i, gy - j)
    }

    /// Bilinear interpolation in `cell` at offsets (fx, fy).
    #[inline(always)]
    /// The most this grid's nodes stand above `base`'s, metres (infinite
    /// when the two grids do not have the same nodes). A bilinear height is
    /// a weighted mean of its cell's corners, so no point of this grid
    /// stands higher above `base` than that (to rounding).
    pub(crate) fn max_rise_over(&self, base: &Grid) -> f64 {
        if self.row != base.row || self.pairs.len() != base.pairs.len() {
            return f64::INFINITY;
        }
        self.pairs
            .iter()
            .zip(&base.pairs)
            .map(|(a, b)| (a[0] - b[0]).max(a[1] - b[1]))
            .fold(0.0, f64::max)
    }

    fn interpolate(&self, cell: u64, fx: f64, fy: f64) -> f64 {
        let cell = cell as usize;
        let [[z00, z01], [z10, z11]]: &[[f64; 2]; 2] =
            self.pairs[cell..cell + 2].try_into().expect("two pairs");
        let a = z00 + (z10 - z00) * fx;
        let b = z01 + (z11 - z01) * fx;
        a + (b - a) * fy
    }
}

impl Surface for Grid {
    /// Bilinear height; points outside the map take the nearest edge value.
    #[inline(always)]
    fn height(&self, x: f64, y: f64) -> f64 {
        let (x, y) = self.own(x, y);
        let (cell, fx, fy) = self.locate(x, y);
        self.interpolate(cell, fx, fy)
    }

    /// [`Grid::height`] for each point, a run at a time: first the cells
    /// and offsets of the whole run, in straight-line code that works on
    /// two points at once, then the reads and interpolations.
    #[inline(always)]
    fn heights(&self, xs: &[f64], ys: &[f64], out: &mut [f64]) {
        // 32: the length of the runs of samples the fitness passes, so
        // that one of its runs is one run here.
        const RUN: usize = 32;
        let runs = xs.chunks(RUN).zip(ys.chunks(RUN)).zip(out.chunks_mut(RUN));
        for ((xs, ys), out) in runs {
            // Cells and offsets in arrays of their own, which vectorises.
            let (mut cell, mut fx, mut fy) = ([0; RUN], [0.0; RUN], [0.0; RUN]);
            // The frame is tested once per run, not per point.
            match &self.frame {
                None => {
                    for (k, (&x, &y)) in xs.iter().zip(ys).enumerate() {
                        (cell[k], fx[k], fy[k]) = self.locate(x, y);
                    }
                }
                Some(s) => {
                    for (k, (&x, &y)) in xs.iter().zip(ys).enumerate() {
                        let (u, v) = s.to_uv(x, y);
                        (cell[k], fx[k], fy[k]) = self.locate(u, v);
                    }
                }
            }
            let n = xs.len().min(ys.len());
            for (k, o) in out.iter_mut().take(n).enumerate() {
                *o = self.interpolate(cell[k], fx[k], fy[k]);
            }
        }
    }
}

/// 2^52: adding it to a number in [0, 2^51) rounds it to an integer held
/// in the low bits of the sum's mantissa.
const TWO_52: f64 = 4_503_599_627_370_496.0;
/// The mantissa bits of an f64.
const MANTISSA: u64 = (1 << 52) - 1;

/// The largest integer not above `g`, for g in [0, 2^51), without a
/// conversion to an integer.
#[inline(always)]
fn floor(g: f64) -> f64 {
    let nearest = (g + TWO_52) - TWO_52;
    if nearest > g {
        nearest - 1.0
    } else {
        nearest
    }
}

#[cfg(test)]
mod dilation_tests {
    use super::*;

    #[test]
    fn dilation_covers_every_point_within_the_radius() {
        let size = [20.0, 10.0];
        let hill =
            |x: f64, y: f64| 10.0 * (-((x - 8.0) / 2.0).powi(2) - ((y - 5.0) / 1.5).powi(2)).exp();
        struct F<G>(G);
        impl<G: Fn(f64, f64) -> f64 + Sync> Surface for F<G> {
            fn height(&self, x: f64, y: f64) -> f64 {
                (self.0)(x, y)
            }
        }
        let g = Grid::sample(&F(hill), size, 0.5);
        let r = 0.6;
        let d = g.dilated(r);
        for i in 0..80 {
            for j in 0..40 {
                let (x, y) = (i as f64 * 0.25 + 0.07, j as f64 * 0.25 + 0.11);
                for a in 0..16 {
                    let t = a as f64 * std::f64::consts::PI / 8.0;
                    let (qx, qy) = (x + r * t.cos(), y + r * t.sin());
                    if !(0.0..=20.0).contains(&qx) || !(0.0..=10.0).contains(&qy) {
                        continue;
                    }
                    assert!(d.height(x, y) >= g.height(qx, qy) - 1e-12, "at ({x}, {y})");
                }
            }
        }
        assert_eq!(g.dilated(0.0), g);
        assert!(d.max() == g.max());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_in_runs_are_height_to_the_bit() {
        // A 7 x 5 m map at 0.5 m: uneven node values, partial runs.
        let [nx, ny] = dims([7.0, 5.0], 0.5);
        let z: Vec<f64> = (0..(nx + 1) * (ny + 1))
            .map(|k| (k as f64 * 0.37).sin() * 10.0)
            .collect();
        let grid = Grid::from_nodes([7.0, 5.0], 0.5, &z);
        // Inside, on nodes and cell edges, on and beyond the map's edges, NaN.
        let mut points: Vec<[f64; 2]> = (0..1000)
            .map(|k| {
                [
                    (k as f64 * 0.0731) % 8.0 - 0.5,
                    (k as f64 * 0.0477) % 6.0 - 0.5,
                ]
            })
            .collect();
        points.extend([[0.0, 0.0], [0.5, 1.0], [7.0, 5.0], [3.5, 2.5], [1e9, -1e9]]);
        points.extend([[f64::NAN, 1.0], [2.0, f64::NAN], [6.999_999, 4.999_999]]);
        let (xs, ys): (Vec<f64>, Vec<f64>) = points.iter().map(|p| (p[0], p[1])).unzip();
        let mut out = vec![0.0; points.len()];
        grid.heights(&xs, &ys, &mut out);
        for ((x, y), h) in xs.iter().zip(&ys).zip(&out) {
            assert_eq!(h.to_bits(), grid.height(*x, *y).to_bits(), "({x}, {y})");
        }
    }

    #[test]
    fn interpolates_between_the_right_nodes() {
        // Bilinear interpolation reproduces a bilinear surface; nodes taken
        // from the wrong row or column (or corners swapped) would not.
        let f = |x: f64, y: f64| 3.0 + 2.0 * x - 5.0 * y + 0.75 * x * y;
        let [nx, ny] = dims([7.0, 5.0], 0.5);
        let z: Vec<f64> = (0..(nx + 1) * (ny + 1))
            .map(|k| f((k % (nx + 1)) as f64 * 0.5, (k / (nx + 1)) as f64 * 0.5))
            .collect();
        let grid = Grid::from_nodes([7.0, 5.0], 0.5, &z);
        for k in 0..500 {
            let (x, y) = ((k as f64 * 0.0731) % 7.0, (k as f64 * 0.0477) % 5.0);
            let h = grid.height(x, y);
            assert!(
                (h - f(x, y)).abs() < 1e-9,
                "({x}, {y}): {h} against {}",
                f(x, y)
            );
        }
        // Corners of the map, and beyond them the nearest edge.
        assert_eq!(grid.height(0.0, 0.0), f(0.0, 0.0));
        assert!((grid.height(7.0, 5.0) - f(7.0, 5.0)).abs() < 1e-9);
        assert!((grid.height(9.0, -1.0) - f(7.0, 0.0)).abs() < 1e-9);
    }

    #[test]
    fn floor_without_conversion_is_floor() {
        for g in [
            0.0,
            0.5,
            1.0,
            1.5,
            2.5,
            3.0 - 1e-12,
            199.999_999_999_8,
            2e9 + 0.5,
        ] {
            assert_eq!(floor(g), g.floor(), "{g}");
        }
    }
}

#[cfg(test)]
mod strip_tests {
    use super::*;

    #[test]
    fn a_strip_grid_reads_its_strip_and_a_wall_beyond() {
        // A plane is bilinear in any rotated frame, so the turned grid
        // reproduces it; a grid read in the map's axes would not.
        let f = |x: f64, y: f64| 500.0 + 0.02 * x - 0.03 * y;
        let strip = Strip::around([100.0, 200.0], [3100.0, 4200.0], 150.0);
        let g = Grid::over_strip(&strip, 10.0, 9999.0, f);
        let mut xs = Vec::new();
        let mut ys = Vec::new();
        for k in 0..400 {
            let (u, v) = (
                k as f64 * 13.7 % strip.size[0],
                k as f64 * 7.3 % strip.size[1],
            );
            let p = strip.to_map(u, v);
            assert!((g.height(p[0], p[1]) - f(p[0], p[1])).abs() < 1e-9, "{p:?}");
            xs.push(p[0]);
            ys.push(p[1]);
        }
        // Two steps beyond any edge is the wall; the box's far corner too.
        for (u, v) in [
            (-20.0, 50.0),
            (strip.size[0] + 20.0, 100.0),
            (500.0, -20.0),
            (500.0, 320.0),
        ] {
            let p = strip.to_map(u, v);
            // (The far edge is read just inside its last cell.)
            assert!((g.height(p[0], p[1]) - 9999.0).abs() < 1e-3, "({u}, {v})");
            xs.push(p[0]);
            ys.push(p[1]);
        }
        assert!((g.height(3100.0, 200.0) - 9999.0).abs() < 1e-3);
        let mut out = vec![0.0; xs.len()];
        g.heights(&xs, &ys, &mut out);
        for ((x, y), h) in xs.iter().zip(&ys).zip(&out) {
            assert_eq!(h.to_bits(), g.height(*x, *y).to_bits(), "({x}, {y})");
        }
        // The wall is in no figure of the ground.
        let [lo, hi] = g.range();
        assert!(hi < 700.0 && lo > 300.0 && g.max() == hi, "{lo} {hi}");
        assert_eq!(g.dilated(1.0).max(), g.max());
        // Nodes follow the strip's area, not its box's.
        assert!(g.pairs.len() < 20_000, "{}", g.pairs.len());
    }
}
