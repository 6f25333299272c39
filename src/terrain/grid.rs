//! Eq. 1 sampled once onto a regular grid and read back by bilinear
//! interpolation: the paper's "elevation obtained via interpolation", and
//! far cheaper than summing every Gaussian at each path sample.
//!
//! Error bound: bilinear interpolation of a C2 surface is off by at most
//! (h^2 / 8) * (|f_xx| + |f_yy|) + (h^2/4)|f_xy| on a cell of side h; for the
//! paper's steepest peak (60 m, r = 8 m) at h = 0.5 m that is about 0.1 m,
//! which the unit test checks against the analytic sum.

use super::Surface;
use crate::fastmath::{at_least, at_most};

/// Heights on a regular grid covering [0, size_x] x [0, size_y].
#[derive(Debug, Clone)]
pub struct Grid {
    nx: usize,
    inv_step: f64,
    /// Largest grid coordinate a lookup may take, just inside the last cell
    /// so the cell index needs no extra clamp.
    gmax: [f64; 2],
    /// Highest node value, metres.
    max: f64,
    /// Per cell (row-major, `ny` rows of `nx`), its corners [z00, z10, z01,
    /// z11]: a lookup reads one 32-byte block after one bounds check.
    cells: Vec<[f64; 4]>,
}

impl Grid {
    /// Sample `surface` every `step` metres over the map (the last row and
    /// column sit exactly on the far edge).
    pub fn sample(surface: &impl Surface, size: [f64; 2], step: f64) -> Grid {
        let nx = (size[0] / step).ceil().max(1.0) as usize;
        let ny = (size[1] / step).ceil().max(1.0) as usize;
        let mut z = Vec::with_capacity((nx + 1) * (ny + 1));
        for j in 0..=ny {
            for i in 0..=nx {
                z.push(surface.height(i as f64 * step, j as f64 * step));
            }
        }
        let inside = |n: usize| n as f64 * (1.0 - 1e-12);
        let row = nx + 1;
        let cells = (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| {
                let k = j * row + i;
                [z[k], z[k + 1], z[k + row], z[k + row + 1]]
            })
            .collect();
        Grid {
            nx,
            inv_step: 1.0 / step,
            gmax: [inside(nx), inside(ny)],
            max: z.iter().copied().fold(f64::MIN, f64::max),
            cells,
        }
    }

    /// Highest node value, metres.
    pub fn max(&self) -> f64 {
        self.max
    }
}

impl Surface for Grid {
    /// Bilinear height; points outside the map take the nearest edge value.
    #[inline(always)]
    fn height(&self, x: f64, y: f64) -> f64 {
        // Not clamp: no assertion on the hot path, and NaN lands on an
        // edge instead of panicking.
        let gx = at_most(at_least(x * self.inv_step, 0.0), self.gmax[0]);
        let gy = at_most(at_least(y * self.inv_step, 0.0), self.gmax[1]);
        let (i, j) = (gx as i64, gy as i64);
        let fx = gx - i as f64;
        let fy = gy - j as f64;
        let [z00, z10, z01, z11] = self.cells[j as usize * self.nx + i as usize];
        let a = z00 + (z10 - z00) * fx;
        let b = z01 + (z11 - z01) * fx;
        a + (b - a) * fy
    }
}
