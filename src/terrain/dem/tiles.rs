//! A folder of SRTM `.hgt` tiles as one DEM, reading only the tiles a
//! route needs.
//!
//! A tile covers one degree of latitude and longitude and is named after
//! its south-west corner (`N36W085.hgt`); neighbouring tiles share their
//! edge samples, so the tiles side by side make one lattice. The tiles a
//! mission needs are those under its planning strip (see
//! [`crate::terrain::strip`]) and a margin around it; they are read into
//! one raster spanning their bounding box, whose other tiles stay voids
//! and are never opened. So a corrupt or absent tile the route does not
//! cross does not matter, and a needed tile that is absent is refused by
//! name.

use super::{hgt, Dem, DemError, SampleLattice, VerticalDatum};
use crate::frames::{Enu, Geodetic, LocalFrame};
use crate::terrain::strip::Strip;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Spacing of the points of a strip looked at to find the tiles under it,
/// metres (any tile reaching more than this into the strip is found; the
/// strip is grown by [`TILE_SLACK_M`] first, so none is missed).
pub(crate) const TILE_PROBE_M: f64 = 100.0;
/// How far beyond the planning strip tiles are read, metres: the map
/// projection's lattice around the strip, the grid's last row and a probe
/// step.
pub(crate) const TILE_SLACK_M: f64 = 500.0;
/// Most tiles a mission may read (a 3" tile takes 5.8 MB as heights, a
/// 1" tile 52 MB).
pub(crate) const MAX_TILES: usize = 16;

/// The south-west corner [lat, lon] (whole degrees) of the tile holding
/// (lat, lon), degrees.
pub(crate) fn tile_of(lat: f64, lon: f64) -> [i32; 2] {
    [lat.floor() as i32, lon.floor() as i32]
}

/// The tile's file name, `N36W085.hgt`.
pub(crate) fn tile_name([lat, lon]: [i32; 2]) -> String {
    format!(
        "{}{:02}{}{:03}.hgt",
        if lat < 0 { 'S' } else { 'N' },
        lat.unsigned_abs(),
        if lon < 0 { 'W' } else { 'E' },
        lon.unsigned_abs()
    )
}

/// The tiles under `area` (map frame; [`TILE_SLACK_M`] added on every
/// side) of a map whose home is `home` at map (x, y) = `home_map`, sorted
/// south-west first.
pub(crate) fn needed_tiles(home: Geodetic, home_map: [f64; 2], area: &Strip) -> Vec<[i32; 2]> {
    let Ok(frame) = LocalFrame::new(home) else {
        return Vec::new();
    };
    let s = area.grown(TILE_SLACK_M);
    let n = s.size.map(|d| (d / TILE_PROBE_M).ceil().max(1.0) as usize);
    let mut out = BTreeSet::new();
    for j in 0..=n[1] {
        for i in 0..=n[0] {
            let p = s.to_map(
                s.size[0] * i as f64 / n[0] as f64,
                s.size[1] * j as f64 / n[1] as f64,
            );
            let g = frame.to_geodetic(Enu {
                east: p[0] - home_map[0],
                north: p[1] - home_map[1],
                up: 0.0,
            });
            out.insert(tile_of(g.lat_deg, g.lon_deg));
        }
    }
    out.into_iter().collect()
}

/// The file of tile `t` in `dir`: `N36W085.hgt`, or the same name in
/// lower case.
fn tile_file(dir: &Path, t: [i32; 2]) -> Option<PathBuf> {
    let name = tile_name(t);
    [name.clone(), name.to_ascii_lowercase()]
        .into_iter()
        .map(|n| dir.join(n))
        .find(|p| p.is_file())
}

/// Read `tiles` (south-west corners) from the folder `dir` into one DEM
/// over their bounding box; the box's other tiles are voids. Every tile
/// must have the same resolution.
pub fn read(dir: &Path, tiles: &[[i32; 2]]) -> Result<Dem, DemError> {
    let unsupported = |reason: String| DemError::Unsupported {
        file: dir.to_path_buf(),
        what: "tile folder",
        reason,
    };
    if tiles.is_empty() {
        return Err(unsupported("no tile is needed".into()));
    }
    if tiles.len() > MAX_TILES {
        return Err(unsupported(format!(
            "the route needs {} tiles; at most {MAX_TILES} are read",
            tiles.len()
        )));
    }
    let mut read = Vec::with_capacity(tiles.len());
    for &t in tiles {
        let file = tile_file(dir, t).ok_or_else(|| DemError::MissingTile {
            dir: dir.to_path_buf(),
            tile: tile_name(t),
        })?;
        read.push((t, hgt::read(&file)?));
    }
    let n = read[0].1.dims()[0];
    if let Some((t, d)) = read.iter().find(|(_, d)| d.dims()[0] != n) {
        return Err(unsupported(format!(
            "{} has {} samples a side, {} has {n}: the tiles must share one resolution",
            tile_name(*t),
            d.dims()[0],
            tile_name(read[0].0)
        )));
    }
    let lat_lo = tiles.iter().map(|t| t[0]).min().unwrap_or(0);
    let lat_hi = tiles.iter().map(|t| t[0]).max().unwrap_or(0);
    let lon_lo = tiles.iter().map(|t| t[1]).min().unwrap_or(0);
    let lon_hi = tiles.iter().map(|t| t[1]).max().unwrap_or(0);
    let per = n - 1;
    let cols = (lon_hi - lon_lo + 1) as usize * per + 1;
    let rows = (lat_hi - lat_lo + 1) as usize * per + 1;
    super::check_size(dir, cols, rows)?;
    super::check_memory(dir, cols, rows, 0)?;
    let mut z = vec![f32::NAN; cols * rows];
    for (t, d) in &read {
        // Tile rows run north to south; row 0 of the mosaic is lat_hi + 1.
        let c0 = (t[1] - lon_lo) as usize * per;
        let r0 = (lat_hi - t[0]) as usize * per;
        for r in 0..n {
            for c in 0..n {
                let h = d.sample(c, r);
                let k = (r0 + r) * cols + c0 + c;
                // A shared edge sample: a void in one tile does not hide
                // the other's height.
                if !h.is_nan() || z[k].is_nan() {
                    z[k] = h;
                }
            }
        }
    }
    let step = 1.0 / per as f64;
    Ok(Dem::new(
        dir.to_path_buf(),
        cols,
        rows,
        SampleLattice {
            lon0: f64::from(lon_lo),
            lat0: f64::from(lat_hi + 1),
            dlon: step,
            dlat: -step,
        },
        z,
        VerticalDatum::Egm96,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tile_names_and_corners() {
        assert_eq!(tile_name([36, -85]), "N36W085.hgt");
        assert_eq!(tile_name([-1, 3]), "S01E003.hgt");
        assert_eq!(tile_of(36.99, -84.01), [36, -85]);
        assert_eq!(tile_of(-0.5, 2.5), [-1, 2]);
        for t in [[36, -85], [-12, 3], [0, 0], [-1, -180]] {
            let name = tile_name(t);
            let c = hgt::corner_from_name(Path::new(&name)).unwrap();
            assert_eq!(c, [f64::from(t[0]), f64::from(t[1])], "{name}");
        }
    }

    #[test]
    fn a_strip_along_a_parallel_needs_the_tiles_it_crosses() {
        // 60 km east from 84.3 W at 36.5 N: crosses 84 W, stays in 36 N.
        let home = Geodetic {
            lat_deg: 36.5,
            lon_deg: -84.3,
            height_m: 0.0,
        };
        let s = Strip::around([1000.0, 1000.0], [61_000.0, 1000.0], 1000.0);
        assert_eq!(
            needed_tiles(home, [1000.0, 1000.0], &s),
            vec![[36, -85], [36, -84]]
        );
    }
}
