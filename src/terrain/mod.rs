//! Terrain: the paper's sum of Gaussian peaks (Eq. 1), its obstacles as
//! cylinders, DEM files in the map frame with obstacles given as data, and
//! a bilinear grid the optimizer reads heights from whatever the source.

pub mod dem;
pub(crate) mod gaussian;
pub mod grid;
pub(crate) mod obstacle_file;
pub(crate) mod obstacle_index;
pub mod obstacles;
pub mod source;
pub mod strip;

pub(crate) use gaussian::generate_with_grid;
pub use gaussian::{Cylinder, Peak, PeakKind, PeakRules, Scenario, Terrain, TerrainError};
pub use grid::Grid;
pub use source::Ground;

/// Anything that gives a terrain height (metres above the map datum) at a
/// local point (x east, y north, metres). Reading heights changes nothing,
/// so a surface is shared between threads.
pub trait Surface: Sync {
    /// Terrain height at (x, y), metres.
    fn height(&self, x: f64, y: f64) -> f64;

    /// `out[i] = self.height(xs[i], ys[i])` for every i.
    #[inline(always)]
    fn heights(&self, xs: &[f64], ys: &[f64], out: &mut [f64]) {
        for ((o, &x), &y) in out.iter_mut().zip(xs).zip(ys) {
            *o = self.height(x, y);
        }
    }
}

impl<S: Surface + ?Sized> Surface for &S {
    #[inline(always)]
    fn height(&self, x: f64, y: f64) -> f64 {
        (**self).height(x, y)
    }

    #[inline(always)]
    fn heights(&self, xs: &[f64], ys: &[f64], out: &mut [f64]) {
        (**self).heights(xs, ys, out)
    }
}

/// `out[k] = f(k)` for every grid node k, on all cores. Each node is
/// computed exactly as one thread would compute it, so the grid does not
/// depend on how the work was split.
pub(crate) fn fill_nodes<T: Send>(out: &mut [T], f: impl Fn(usize) -> T + Sync + Send) {
    use rayon::prelude::*;
    /// Fewest nodes a thread takes: below this, spreading the work costs
    /// more than it saves.
    const MIN_PER_THREAD: usize = 4096;
    out.par_iter_mut()
        .with_min_len(MIN_PER_THREAD)
        .enumerate()
        .for_each(|(k, v)| *v = f(k));
}
