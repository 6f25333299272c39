//! ArduPilot's terrain grid: how AP_Terrain cuts the earth into blocks of
//! heights, so that dhole can hand a vehicle the terrain it planned over,
//! either as the per-degree `.DAT` files of its SD card ([`dat`]) or in
//! answer to TERRAIN_REQUEST over MAVLink (`link::terrain`).
//!
//! Why: a mission flown in the terrain frame makes ArduPilot look up the
//! ground under every waypoint before it arms; without the data it waits
//! ("waiting for terrain data"). Only Mission Planner and MAVProxy answer
//! its requests.
//!
//! The layout (AP_Terrain.h): a block holds a 28 x 32 grid of heights
//! (x north, y east) at `spacing` metres, whose south-west corner lies a
//! whole number of block steps (24 x 28 grid points: neighbouring blocks
//! overlap by a 4-point row) from the integer degree below it. The grid is
//! sent as 56 sub-grids of 4 x 4 points, bit `b` covering rows
//! `4 (b / 8)..` and columns `4 (b % 8)..`. Positions follow ArduPilot's
//! flat-earth offsets (Location::offset, with its single-precision
//! constants), as its own `create_terrain.py` generator computes them, so
//! that block corners agree with the vehicle's to within the two
//! centimetres AP_Terrain tolerates.

pub mod dat;

/// Points per side of a MAVLink sub-grid (TERRAIN_DATA carries 4 x 4).
pub const SUBGRID: usize = 4;
/// Sub-grids per block north (TERRAIN_GRID_BLOCK_MUL_X).
pub const MUL_X: usize = 7;
/// Sub-grids per block east (TERRAIN_GRID_BLOCK_MUL_Y).
pub const MUL_Y: usize = 8;
/// Grid points per block north.
pub const SIZE_X: usize = SUBGRID * MUL_X;
/// Grid points per block east.
pub const SIZE_Y: usize = SUBGRID * MUL_Y;
/// Grid steps between block corners north (one sub-grid row overlaps).
pub const SPACING_X: usize = (MUL_X - 1) * SUBGRID;
/// Grid steps between block corners east.
pub const SPACING_Y: usize = (MUL_Y - 1) * SUBGRID;
/// Sub-grids per block: the bits of a TERRAIN_REQUEST mask that are used.
pub const SUBGRIDS: u32 = (MUL_X * MUL_Y) as u32;
/// A mask with every sub-grid of a block.
pub const FULL_MASK: u64 = (1u64 << SUBGRIDS) - 1;
/// ArduPilot's TERRAIN_SPACING default, metres.
pub const DEFAULT_SPACING_M: u16 = 100;

fn f32r(v: f64) -> f64 {
    v as f32 as f64
}

/// Metres per 1e-7 degree of latitude (ArduPilot's LOCATION_SCALING_FACTOR, as float).
fn scaling() -> f64 {
    f32r(0.011_131_884_502_145_034)
}

/// 1e-7 degrees per metre (LOCATION_SCALING_FACTOR_INV, as float).
fn scaling_inv() -> f64 {
    f32r(89.832_049_533_689_22)
}

/// ArduPilot's longitude_scale: cos(latitude), no less than 0.01.
fn longitude_scale(lat_deg: f64) -> f64 {
    f32r(f32r(lat_deg.to_radians()).cos()).max(0.01)
}

/// North and east metres from (lat1, lon1) to (lat2, lon2), all 1e-7 degrees.
pub fn distance_ne(lat1: i64, lon1: i64, lat2: i64, lon2: i64) -> (f64, f64) {
    (
        (lat2 - lat1) as f64 * scaling(),
        (lon2 - lon1) as f64 * scaling() * longitude_scale(lat1 as f64 * 1e-7),
    )
}

/// (lat, lon) in 1e-7 degrees moved `north` and `east` metres.
pub fn offset(lat: i64, lon: i64, north: f64, east: f64) -> (i64, i64) {
    let dlat = (north * scaling_inv()).trunc() as i64;
    let dlon = ((east * scaling_inv()) / longitude_scale(lat as f64 * 1e-7)).trunc() as i64;
    (lat + dlat, lon + dlon)
}

/// Degrees as ArduPilot's 1e-7 integers.
pub fn e7(deg: f64) -> i64 {
    (deg * 1e7).round() as i64
}

/// One block of the grid: its south-west corner and where it sits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BlockId {
    /// Integer degree of the file the block belongs to (floor of latitude).
    pub lat_degrees: i8,
    /// Integer degree of longitude of the file.
    pub lon_degrees: i16,
    /// Block row north of the degree.
    pub grid_idx_x: u16,
    /// Block column east of the degree.
    pub grid_idx_y: u16,
    /// South-west corner latitude, 1e-7 degrees.
    pub lat: i32,
    /// South-west corner longitude, 1e-7 degrees.
    pub lon: i32,
    /// Grid spacing, metres.
    pub spacing: u16,
}

impl BlockId {
    /// The block ArduPilot keeps the position (degrees) in, at `spacing`
    /// metres (AP_Terrain::calculate_grid_info).
    pub fn containing(lat_deg: f64, lon_deg: f64, spacing: u16) -> BlockId {
        let (lat, lon) = (e7(lat_deg), e7(lon_deg));
        let lat_degrees = lat.div_euclid(10_000_000);
        let lon_degrees = lon.div_euclid(10_000_000);
        let (ref_lat, ref_lon) = (lat_degrees * 10_000_000, lon_degrees * 10_000_000);
        let (n, e) = distance_ne(ref_lat, ref_lon, lat, lon);
        let s = f64::from(spacing);
        let idx_x = (n / s).max(0.0) as u64;
        let idx_y = (e / s).max(0.0) as u64;
        let grid_idx_x = (idx_x / SPACING_X as u64) as u16;
        let grid_idx_y = (idx_y / SPACING_Y as u64) as u16;
        let (clat, clon) = offset(
            ref_lat,
            ref_lon,
            f64::from(grid_idx_x) * SPACING_X as f64 * s,
            f64::from(grid_idx_y) * SPACING_Y as f64 * s,
        );
        BlockId {
            lat_degrees: lat_degrees as i8,
            lon_degrees: lon_degrees as i16,
            grid_idx_x,
            grid_idx_y,
            lat: clat as i32,
            lon: clon as i32,
            spacing,
        }
    }

    /// The position (degrees) of grid point `gx` north, `gy` east of the corner.
    pub fn point(&self, gx: usize, gy: usize) -> (f64, f64) {
        let s = f64::from(self.spacing);
        let (lat, lon) = offset(
            i64::from(self.lat),
            i64::from(self.lon),
            gx as f64 * s,
            gy as f64 * s,
        );
        (lat as f64 * 1e-7, lon as f64 * 1e-7)
    }

    /// The blocks ArduPilot asks for around a position: its own and the
    /// eight reached by stepping 0.7 of a block north/south and east/west
    /// (AP_Terrain::send_request).
    pub fn around(lat_deg: f64, lon_deg: f64, spacing: u16) -> Vec<BlockId> {
        let s = f64::from(spacing);
        let mut out = vec![BlockId::containing(lat_deg, lon_deg, spacing)];
        for x in -1i32..=1 {
            for y in -1i32..=1 {
                let (lat, lon) = offset(
                    e7(lat_deg),
                    e7(lon_deg),
                    f64::from(x) * SIZE_X as f64 * 0.7 * s,
                    f64::from(y) * SIZE_Y as f64 * 0.7 * s,
                );
                let b = BlockId::containing(lat as f64 * 1e-7, lon as f64 * 1e-7, spacing);
                if !out.contains(&b) {
                    out.push(b);
                }
            }
        }
        out
    }
}

/// Where heights come from: metres above mean sea level at a WGS84
/// position (degrees), or `None` where the source has no data (those
/// points are not sent or written, and the vehicle keeps asking).
///
/// Any `Fn(lat, lon) -> Option<f64>` is a source, so a DEM, the paper's
/// generator or a test's closure plug in alike.
pub trait HeightSource {
    /// Terrain height AMSL, metres, at (lat, lon) degrees.
    fn height_amsl(&self, lat_deg: f64, lon_deg: f64) -> Option<f64>;
}

impl<F: Fn(f64, f64) -> Option<f64>> HeightSource for F {
    fn height_amsl(&self, lat_deg: f64, lon_deg: f64) -> Option<f64> {
        self(lat_deg, lon_deg)
    }
}

/// A height as ArduPilot stores it: whole metres (nearest), clamped to int16.
pub fn stored_height(h: f64) -> i16 {
    h.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
}

/// The 16 heights of sub-grid `bit` of `block` (TERRAIN_DATA's `data`,
/// row by row northwards, each row eastwards), or `None` if the source
/// lacks any of them.
pub fn subgrid_heights(source: &dyn HeightSource, block: &BlockId, bit: u32) -> Option<[i16; 16]> {
    let (x0, y0) = (
        (bit as usize / MUL_Y) * SUBGRID,
        (bit as usize % MUL_Y) * SUBGRID,
    );
    let mut out = [0i16; 16];
    for x in 0..SUBGRID {
        for y in 0..SUBGRID {
            let (lat, lon) = block.point(x0 + x, y0 + y);
            out[x * SUBGRID + y] = stored_height(source.height_amsl(lat, lon)?);
        }
    }
    Some(out)
}

/// The heights of the paper's generated terrain (or any map surface) as
/// seen from the earth: a WGS84 position goes to the map through the
/// mission's anchor, the surface gives the ground there, and the anchor
/// gives that point's AMSL altitude. Eq. 1's surface is defined over the
/// whole plane, so the source answers everywhere; beyond the map it is the
/// map datum plus the tails of the peaks.
pub struct MapHeights<S> {
    /// Ground height over the map, metres above the map datum.
    pub surface: S,
    /// Ties the map to WGS84.
    pub anchor: crate::mission::model::Anchor,
}

impl<S: crate::terrain::Surface> HeightSource for MapHeights<S> {
    fn height_amsl(&self, lat_deg: f64, lon_deg: f64) -> Option<f64> {
        use crate::frames::Geodetic;
        let m = self.anchor.to_map(Geodetic {
            lat_deg,
            lon_deg,
            height_m: self.anchor.home().alt_amsl,
        });
        let ground = self.surface.height(m.x, m.y);
        let g = self
            .anchor
            .to_geodetic(crate::mission::model::MapPoint { z: ground, ..m });
        g.height_m.is_finite().then_some(g.height_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_start_on_whole_block_steps_from_the_degree() {
        let b = BlockId::containing(-35.363262, 149.165237, 100);
        assert_eq!((b.lat_degrees, b.lon_degrees), (-36, 149));
        // The corner is south-west of the point, within one block step.
        assert!(b.lat as f64 * 1e-7 <= -35.363262 && b.lon as f64 * 1e-7 <= 149.165237);
        let (n, e) = distance_ne(
            i64::from(b.lat),
            i64::from(b.lon),
            e7(-35.363262),
            e7(149.165237),
        );
        assert!((0.0..(SPACING_X as f64 * 100.0 + 1.0)).contains(&n), "{n}");
        assert!((0.0..(SPACING_Y as f64 * 100.0 + 1.0)).contains(&e), "{e}");
        // A point of the block lies in the block again.
        let (lat, lon) = b.point(3, 5);
        assert_eq!(BlockId::containing(lat + 1e-7, lon + 1e-7, 100), b);
        let around = BlockId::around(-35.363262, 149.165237, 100);
        assert_eq!(around[0], b);
        assert!((4..=9).contains(&around.len()), "{}", around.len());
    }

    #[test]
    fn subgrids_cover_the_block_once() {
        let mut seen = [[0u8; SIZE_Y]; SIZE_X];
        for bit in 0..SUBGRIDS {
            let (x0, y0) = (
                (bit as usize / MUL_Y) * SUBGRID,
                (bit as usize % MUL_Y) * SUBGRID,
            );
            for x in 0..SUBGRID {
                for y in 0..SUBGRID {
                    seen[x0 + x][y0 + y] += 1;
                }
            }
        }
        assert!(seen.iter().flatten().all(|&n| n == 1));
    }
}
