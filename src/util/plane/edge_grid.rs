//! A uniform grid over a polygon's edges, so that a short segment is
//! tested against the few edges near it instead of all of them.
//!
//! Each cell lists the edges that come within `reach` metres of it (a
//! superset is fine: only the time depends on it). A cell that lists no
//! edge lies wholly inside or wholly outside the polygon, at least `reach`
//! from its boundary, and records which. Each row of cells also lists the
//! edges whose height range meets the row's band widened by `reach`, which
//! are all the edges the crossing-number test can count for a point of
//! that row.
//!
//! Every answer is the one [`crate::util::plane`] gives over all edges,
//! to the bit: a minimum over a set of distances that contains the least
//! one is that least one, and a parity over a set of edges that contains
//! every crossing edge is that parity. Where only the nearby edges are
//! looked at, the answer is exact when it is below `reach` and at least
//! `reach` otherwise, which is all a margin test needs.

use super::{self as plane, P2};

/// Cells of a grid per edge, and at least this many cells in all.
const CELLS_PER_EDGE: usize = 2;
const MIN_CELLS: usize = 1024;
/// At most this many cells, whatever the polygon.
const MAX_CELLS: usize = 1 << 22;

/// The grid of one polygon.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct EdgeGrid {
    /// Lower corner of the grid, metres.
    lo: P2,
    /// Cell side, metres, and its inverse.
    cell: f64,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// How near an edge must come to a cell to be listed by it, metres.
    reach: f64,
    /// `cell_start[c]..cell_start[c + 1]` indexes `cell_edges` for cell
    /// `c = j * nx + i`.
    cell_start: Vec<u32>,
    cell_edges: Vec<u32>,
    /// For a cell listing no edge: whether it is inside the polygon.
    inside: Vec<bool>,
    /// The same for rows: the edges the crossing-number test may count.
    row_start: Vec<u32>,
    row_edges: Vec<u32>,
}

fn bounds(pts: impl Iterator<Item = P2>) -> (P2, P2) {
    pts.fold(
        ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]),
        |(lo, hi), p| {
            (
                [lo[0].min(p[0]), lo[1].min(p[1])],
                [hi[0].max(p[0]), hi[1].max(p[1])],
            )
        },
    )
}

/// Compressed lists from (key, value) pairs, keys below `n`.
fn compress(n: usize, mut pairs: Vec<(u32, u32)>) -> (Vec<u32>, Vec<u32>) {
    pairs.sort_unstable();
    pairs.dedup();
    let mut start = vec![0u32; n + 1];
    for &(k, _) in &pairs {
        start[k as usize + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    (start, pairs.into_iter().map(|(_, v)| v).collect())
}

impl EdgeGrid {
    /// The grid over `poly` (a simple polygon of finite vertices) for
    /// margins below `reach` metres (> 0).
    pub(crate) fn new(poly: &[P2], reach: f64) -> EdgeGrid {
        let n = poly.len();
        let (plo, phi) = bounds(poly.iter().copied());
        let extent = (phi[0] - plo[0]).max(phi[1] - plo[1]).max(1e-9);
        // Slack against rounding in the cell arithmetic.
        let reach = reach.max(0.0) + 1e-9 * extent + 1e-9;
        let lo = [plo[0] - reach, plo[1] - reach];
        let size = [phi[0] - plo[0] + 2.0 * reach, phi[1] - plo[1] + 2.0 * reach];
        let target = (CELLS_PER_EDGE * n).clamp(MIN_CELLS, MAX_CELLS) as f64;
        let mut cell = (size[0] * size[1] / target).sqrt();
        // A thin polygon: no more than the target along its length.
        cell = cell.max(size[0].max(size[1]) / target.sqrt().max(1.0) / 4.0);
        // No smaller than reach: an edge is then listed by a few cells at
        // most, however dense the polygon (building stays linear in n).
        cell = cell.max(reach);
        let dims = |len: f64| ((len / cell).ceil() as usize).clamp(1, 1 << 16);
        let (nx, ny) = (dims(size[0]), dims(size[1]));
        // Truncation is the floor of what max leaves (NaN becomes 0).
        let clamp_i = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 1);
        let mut pairs = Vec::new();
        let mut rows = Vec::new();
        for (k, (a, b)) in plane::edges(poly).enumerate() {
            let (elo, ehi) = bounds([a, b].into_iter());
            let i0 = clamp_i((elo[0] - reach - lo[0]) / cell, nx);
            let i1 = clamp_i((ehi[0] + reach - lo[0]) / cell, nx);
            let j0 = clamp_i((elo[1] - reach - lo[1]) / cell, ny);
            let j1 = clamp_i((ehi[1] + reach - lo[1]) / cell, ny);
            for j in j0..=j1 {
                rows.push((j as u32, k as u32));
                for i in i0..=i1 {
                    // The cell widened by reach (and a little for rounding)
                    // against the edge: skip only cells the edge surely misses.
                    let c0 = [lo[0] + i as f64 * cell, lo[1] + j as f64 * cell];
                    let c1 = [c0[0] + cell, c0[1] + cell];
                    let pad = reach + 1e-9 * extent;
                    if clip_misses(a, b, [c0[0] - pad, c0[1] - pad], [c1[0] + pad, c1[1] + pad]) {
                        continue;
                    }
                    pairs.push(((j * nx + i) as u32, k as u32));
                }
            }
        }
        let (cell_start, cell_edges) = compress(nx * ny, pairs);
        let (row_start, row_edges) = compress(ny, rows);
        let mut grid = EdgeGrid {
            lo,
            cell,
            inv_cell: 1.0 / cell,
            nx,
            ny,
            reach,
            cell_start,
            cell_edges,
            inside: Vec::new(),
            row_start,
            row_edges,
        };
        let inside = (0..nx * ny)
            .map(|c| {
                grid.cell_list(c).is_empty() && {
                    let (i, j) = (c % nx, c / nx);
                    let centre = [
                        lo[0] + (i as f64 + 0.5) * cell,
                        lo[1] + (j as f64 + 0.5) * cell,
                    ];
                    grid.point_in_polygon(poly, centre)
                }
            })
            .collect();
        grid.inside = inside;
        grid
    }

    /// The margin below which the nearby-edge answers are exact, metres.
    #[cfg(test)]
    pub(crate) fn reach(&self) -> f64 {
        self.reach
    }

    fn cell_list(&self, c: usize) -> &[u32] {
        &self.cell_edges[self.cell_start[c] as usize..self.cell_start[c + 1] as usize]
    }

    fn row_list(&self, j: usize) -> &[u32] {
        &self.row_edges[self.row_start[j] as usize..self.row_start[j + 1] as usize]
    }

    /// Cell column or row of a coordinate (unclamped).
    fn index(&self, v: f64, axis: usize) -> isize {
        // Truncation is the floor for t >= 0, and below 0 any negative
        // index says the same ("before the grid"); NaN is before it too.
        // (floor itself is a library call on the baseline x86-64 target.)
        let t = (v - self.lo[axis]) * self.inv_cell;
        if t >= 0.0 {
            t as isize
        } else {
            -1
        }
    }

    /// The cells (clamped to the grid) of the box of a-b, and whether the
    /// box reaches beyond the grid.
    fn cells_of(&self, a: P2, b: P2) -> (Option<[usize; 4]>, bool) {
        let (lo, hi) = bounds([a, b].into_iter());
        let (i0, i1) = (self.index(lo[0], 0), self.index(hi[0], 0));
        let (j0, j1) = (self.index(lo[1], 1), self.index(hi[1], 1));
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        let beyond = i0 < 0 || j0 < 0 || i1 >= nx || j1 >= ny;
        if i1 < 0 || j1 < 0 || i0 >= nx || j0 >= ny {
            return (None, true);
        }
        let c = |v: isize, n: isize| v.clamp(0, n - 1) as usize;
        (Some([c(i0, nx), c(i1, nx), c(j0, ny), c(j1, ny)]), beyond)
    }

    /// Whether every point of the segment a-b is more than `reach` from
    /// the boundary and inside the polygon (`inside`) or outside it. False
    /// means only that the grid cannot tell at once.
    pub(crate) fn clear_of(&self, a: P2, b: P2, inside: bool) -> bool {
        let (cells, beyond) = self.cells_of(a, b);
        // Beyond the grid lies only the outside, farther than reach.
        if beyond && inside {
            return false;
        }
        let Some([i0, i1, j0, j1]) = cells else {
            return !inside;
        };
        for j in j0..=j1 {
            for i in i0..=i1 {
                let c = j * self.nx + i;
                if !self.cell_list(c).is_empty() || self.inside[c] != inside {
                    return false;
                }
            }
        }
        true
    }

    /// [`plane::point_in_polygon`], over the edges of p's row.
    pub(crate) fn point_in_polygon(&self, poly: &[P2], p: P2) -> bool {
        let j = self.index(p[1], 1);
        if j < 0 || j >= self.ny as isize || p[1].is_nan() {
            // No edge reaches this height (or the point is not a point).
            return p[1].is_nan() && plane::point_in_polygon(p, poly);
        }
        let n = poly.len();
        let mut inside = false;
        for &k in self.row_list(j as usize) {
            let (a, b) = (poly[k as usize], poly[(k as usize + 1) % n]);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// [`plane::dist_to_boundary`], exactly: rings of cells around p until
    /// no unseen edge can be nearer.
    pub(crate) fn dist_to_boundary(&self, poly: &[P2], p: P2) -> f64 {
        let (i, j) = (self.index(p[0], 0), self.index(p[1], 1));
        let (nx, ny) = (self.nx as isize, self.ny as isize);
        if i < 0 || j < 0 || i >= nx || j >= ny || !p[0].is_finite() || !p[1].is_finite() {
            return plane::dist_to_boundary(p, poly);
        }
        let n = poly.len();
        let mut best = f64::INFINITY;
        let visit = |c: usize, best: &mut f64| {
            for &k in self.cell_list(c) {
                let (a, b) = (poly[k as usize], poly[(k as usize + 1) % n]);
                *best = best.min(plane::dist_point_segment(p, a, b));
            }
        };
        let last = nx.max(ny);
        for r in 0..=last {
            for jj in (j - r).max(0)..=(j + r).min(ny - 1) {
                if jj == j - r || jj == j + r {
                    for ii in (i - r).max(0)..=(i + r).min(nx - 1) {
                        visit((jj * nx + ii) as usize, &mut best);
                    }
                } else {
                    // Between its first and last rows a ring has two cells.
                    for ii in [i - r, i + r] {
                        if (0..nx).contains(&ii) {
                            visit((jj * nx + ii) as usize, &mut best);
                        }
                    }
                }
            }
            // Cells of ring r + 1 and beyond are at least r cells from p.
            if best <= r as f64 * self.cell {
                return best;
            }
        }
        best
    }

    /// Whether the segment a-b touches or crosses an edge
    /// ([`plane::segment_crosses_boundary`]).
    pub(crate) fn crosses(&self, poly: &[P2], a: P2, b: P2) -> bool {
        let (Some([i0, i1, j0, j1]), _) = self.cells_of(a, b) else {
            return false;
        };
        let n = poly.len();
        (j0..=j1).any(|j| {
            (i0..=i1).any(|i| {
                self.cell_list(j * self.nx + i).iter().any(|&k| {
                    let (c, d) = (poly[k as usize], poly[(k as usize + 1) % n]);
                    plane::segments_intersect(a, b, c, d)
                })
            })
        })
    }

    /// [`plane::segment_dist_to_boundary`] when that is below `reach`;
    /// otherwise some distance of at least `reach` (or infinity).
    pub(crate) fn segment_dist_below_reach(&self, poly: &[P2], a: P2, b: P2) -> f64 {
        let (Some([i0, i1, j0, j1]), _) = self.cells_of(a, b) else {
            return f64::INFINITY;
        };
        let n = poly.len();
        let mut best = f64::INFINITY;
        for j in j0..=j1 {
            for i in i0..=i1 {
                for &k in self.cell_list(j * self.nx + i) {
                    let (c, d) = (poly[k as usize], poly[(k as usize + 1) % n]);
                    best = best.min(plane::dist_segment_segment(a, b, c, d));
                }
            }
        }
        best
    }

    /// The edges (indices of their first vertex) listed by the cell of
    /// `p`: every edge within `reach` of p, and maybe more; none when p is
    /// off the grid (every edge is then farther than `reach`).
    pub(crate) fn edges_near_point(&self, p: P2) -> &[u32] {
        let (i, j) = (self.index(p[0], 0), self.index(p[1], 1));
        if i < 0 || j < 0 || i >= self.nx as isize || j >= self.ny as isize {
            return &[];
        }
        self.cell_list(j as usize * self.nx + i as usize)
    }

    /// Call `f` with every edge within `reach` of the segment a-b (finite
    /// ends), and with others, some more than once: the cells of pieces
    /// of the segment no longer than a cell, so the work grows with the
    /// segment's length over the cell side, not with its box's area.
    pub(crate) fn for_each_edge_near_segment(&self, a: P2, b: P2, mut f: impl FnMut(u32)) {
        let len = (b[0] - a[0]).hypot(b[1] - a[1]);
        let pieces = ((len * self.inv_cell).ceil() as usize).clamp(1, 1 << 20);
        let at = |k: usize| {
            let t = k as f64 / pieces as f64;
            [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
        };
        for k in 0..pieces {
            let (Some([i0, i1, j0, j1]), _) = self.cells_of(at(k), at(k + 1)) else {
                continue;
            };
            for j in j0..=j1 {
                for i in i0..=i1 {
                    self.cell_list(j * self.nx + i).iter().for_each(|&e| f(e));
                }
            }
        }
    }

    /// The polygon's signed distance ([`crate::mission::fence::Shape::signed_distance`]).
    pub(crate) fn signed_distance(&self, poly: &[P2], p: P2) -> f64 {
        let d = self.dist_to_boundary(poly, p);
        if self.point_in_polygon(poly, p) {
            -d
        } else {
            d
        }
    }
}

/// Whether the segment a-b surely misses the box lo..hi (Liang-Barsky
/// clipping; rounding may only keep a segment that misses).
fn clip_misses(a: P2, b: P2, lo: P2, hi: P2) -> bool {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (dk, ak, lok, hik) in [(d[0], a[0], lo[0], hi[0]), (d[1], a[1], lo[1], hi[1])] {
        for (p, q) in [(-dk, ak - lok), (dk, hik - ak)] {
            if p == 0.0 {
                if q < 0.0 {
                    return true;
                }
            } else {
                let t = q / p;
                if p < 0.0 {
                    t0 = t0.max(t);
                } else {
                    t1 = t1.min(t);
                }
            }
        }
    }
    t0 > t1 + 1e-9
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A star of `n` vertices around (50, 50), radii between 10 and 30.
    fn star(n: usize) -> Vec<P2> {
        (0..n)
            .map(|k| {
                let a = k as f64 / n as f64 * std::f64::consts::TAU;
                let r = if k % 2 == 0 {
                    30.0
                } else {
                    10.0 + (k % 7) as f64
                };
                [50.0 + r * a.cos(), 50.0 + r * a.sin()]
            })
            .collect()
    }

    #[test]
    fn the_grid_answers_as_every_edge_does_to_the_bit() {
        let mut rng = 12345u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        for poly in [
            star(40),
            star(3000),
            vec![[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]],
        ] {
            let g = EdgeGrid::new(&poly, 3.0);
            for _ in 0..4000 {
                let a = [next() * 140.0 - 20.0, next() * 140.0 - 20.0];
                let step = if next() < 0.5 { 2.0 } else { 40.0 };
                let b = [a[0] + (next() - 0.5) * step, a[1] + (next() - 0.5) * step];
                assert_eq!(
                    g.point_in_polygon(&poly, a),
                    plane::point_in_polygon(a, &poly),
                    "{a:?}"
                );
                assert_eq!(
                    g.dist_to_boundary(&poly, a).to_bits(),
                    plane::dist_to_boundary(a, &poly).to_bits(),
                    "{a:?}"
                );
                assert_eq!(
                    g.crosses(&poly, a, b),
                    plane::segment_crosses_boundary(a, b, &poly),
                    "{a:?} {b:?}"
                );
                let all = plane::segment_dist_to_boundary(a, b, &poly);
                let near = g.segment_dist_below_reach(&poly, a, b);
                if all < g.reach() {
                    assert_eq!(near.to_bits(), all.to_bits(), "{a:?} {b:?}");
                } else {
                    assert!(near >= g.reach(), "{a:?} {b:?}: {near} for {all}");
                }
                for inside in [true, false] {
                    if g.clear_of(a, b, inside) {
                        assert!(all > 3.0, "{a:?} {b:?}: {all}");
                        assert!(!plane::segment_crosses_boundary(a, b, &poly));
                        assert_eq!(plane::point_in_polygon(a, &poly), inside, "{a:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn most_short_chords_away_from_the_boundary_are_told_at_once() {
        let square = [[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]];
        let g = EdgeGrid::new(&square, 4.5);
        assert!(g.clear_of([40.0, 40.0], [41.0, 40.5], true));
        assert!(!g.clear_of([40.0, 40.0], [41.0, 40.5], false));
        assert!(!g.clear_of([2.0, 40.0], [3.0, 40.0], true));
        assert!(g.clear_of([-50.0, 40.0], [-51.0, 40.0], false));
        assert!(!g.clear_of([-50.0, 40.0], [-51.0, 40.0], true));
    }
}
