//! ArduPilot's terrain grid: how AP_Terrain cuts the earth into blocks of
//! heights, so that dhole can hand a vehicle the terrain it planned over,
//! either as the per-degree `.DAT` files of its SD card ([`dat`]) or in
//! answer to TERRAIN_REQUEST over MAVLink (`link::gcs::terrain`).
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
pub mod flown;
pub mod ground;
pub mod vehicle;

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
/// ArduPilot's TERRAIN_SPACING default, metres (a mission's own is
/// `[vehicle] terrain_spacing`).
pub const DEFAULT_SPACING_M: u16 = crate::mission::limits::DEFAULT_TERRAIN_SPACING_M;

// How a vehicle's firmware places the grid is a `[vehicle]` setting; its
// arithmetic is here.
pub use crate::mission::limits::Placement;

/// The firmware's flat-earth arithmetic, in the convention of each placement.
impl Placement {
    /// Metres per 1e-7 degree of latitude (LOCATION_SCALING_FACTOR, a
    /// single-precision constant in both).
    fn scaling(self) -> f64 {
        f32r(LOCATION_SCALING_FACTOR)
    }

    /// 1e-7 degrees per metre (LOCATION_SCALING_FACTOR_INV, single precision).
    fn scaling_inv(self) -> f64 {
        f32r(LOCATION_SCALING_FACTOR_INV)
    }

    /// ArduPilot's longitude_scale at `lat` (1e-7 degrees): cos(latitude),
    /// no less than 0.01.
    fn longitude_scale(self, lat: f64) -> f64 {
        match self {
            Placement::Current => {
                let c = f32r(f32r(1.0e-7) * f32r(std::f64::consts::PI / 180.0));
                f32r(f32r(f32r(lat) * c).cos()).max(0.01)
            }
            Placement::Pre41 => f32r(f32r((lat * 1e-7).to_radians()).cos()).max(0.01),
        }
    }

    /// North and east metres from (lat1, lon1) to (lat2, lon2), all 1e-7
    /// degrees (`get_distance_NE`, or `location_diff` before 4.1; both
    /// return single-precision metres).
    pub fn distance_ne(self, lat1: i64, lon1: i64, lat2: i64, lon2: i64) -> (f64, f64) {
        let scale_lat = match self {
            Placement::Current => ((lat1 + lat2) / 2) as f64,
            Placement::Pre41 => lat1 as f64,
        };
        (
            f32r((lat2 - lat1) as f64 * self.scaling()),
            f32r((lon2 - lon1) as f64 * self.scaling() * self.longitude_scale(scale_lat)),
        )
    }

    /// (lat, lon) in 1e-7 degrees moved `north` and `east` metres, each
    /// step truncated to whole 1e-7 degrees as the firmware does
    /// (`Location::offset`, or `location_offset` before 4.1).
    pub fn offset(self, lat: i64, lon: i64, north: f64, east: f64) -> (i64, i64) {
        let dlat = (north * self.scaling_inv()).trunc() as i64;
        let scale_lat = match self {
            Placement::Current => (lat + dlat / 2) as f64,
            Placement::Pre41 => lat as f64,
        };
        let dlon = ((east * self.scaling_inv()) / self.longitude_scale(scale_lat)).trunc() as i64;
        (lat + dlat, lon + dlon)
    }

    /// The position (1e-7 degrees, not truncated) `north` and `east`
    /// metres from the integer degree (lat0, lon0) by the firmware's own
    /// distance: the point whose [`Placement::distance_ne`] from there is
    /// (north, east).
    fn exact_from_degree(self, lat0: i64, lon0: i64, north: f64, east: f64) -> (f64, f64) {
        let lat = lat0 as f64 + north * self.scaling_inv();
        let scale_lat = match self {
            Placement::Current => (lat0 as f64 + lat) / 2.0,
            Placement::Pre41 => lat0 as f64,
        };
        (
            lat,
            lon0 as f64 + east * self.scaling_inv() / self.longitude_scale(scale_lat),
        )
    }
}

/// Metres per 1e-7 degree of latitude at the equator: 1e-7 degrees in
/// radians times the earth radius ArduPilot uses (6378100 m).
const LOCATION_SCALING_FACTOR: f64 = 0.011_131_884_502_145_034;
/// Its inverse.
const LOCATION_SCALING_FACTOR_INV: f64 = 89.832_049_533_689_22;

fn f32r(v: f64) -> f64 {
    v as f32 as f64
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
    /// The firmware convention the block is placed by.
    pub placement: Placement,
}

impl BlockId {
    /// The block ArduPilot keeps the position (degrees) in, at `spacing`
    /// metres (AP_Terrain::calculate_grid_info).
    pub fn containing(lat_deg: f64, lon_deg: f64, spacing: u16, placement: Placement) -> BlockId {
        let (lat, lon) = (e7(lat_deg), e7(lon_deg));
        let lat_degrees = lat.div_euclid(10_000_000);
        let lon_degrees = lon.div_euclid(10_000_000);
        let (ref_lat, ref_lon) = (lat_degrees * 10_000_000, lon_degrees * 10_000_000);
        let (n, e) = placement.distance_ne(ref_lat, ref_lon, lat, lon);
        // Single-precision metres over the spacing, truncated, as the firmware.
        let s = f32::from(spacing);
        let idx_x = (n as f32 / s).max(0.0) as u64;
        let idx_y = (e as f32 / s).max(0.0) as u64;
        BlockId::at_indices(
            lat_degrees as i8,
            lon_degrees as i16,
            (idx_x / SPACING_X as u64) as u16,
            (idx_y / SPACING_Y as u64) as u16,
            spacing,
            placement,
        )
    }

    /// The block `grid_idx_x` rows north and `grid_idx_y` columns east of
    /// the integer degree (lat_degrees, lon_degrees).
    pub fn at_indices(
        lat_degrees: i8,
        lon_degrees: i16,
        grid_idx_x: u16,
        grid_idx_y: u16,
        spacing: u16,
        placement: Placement,
    ) -> BlockId {
        let (ref_lat, ref_lon) = (
            i64::from(lat_degrees) * 10_000_000,
            i64::from(lon_degrees) * 10_000_000,
        );
        let s = f64::from(spacing);
        let (clat, clon) = placement.offset(
            ref_lat,
            ref_lon,
            f64::from(grid_idx_x) * SPACING_X as f64 * s,
            f64::from(grid_idx_y) * SPACING_Y as f64 * s,
        );
        BlockId {
            lat_degrees,
            lon_degrees,
            grid_idx_x,
            grid_idx_y,
            lat: clat as i32,
            lon: clon as i32,
            spacing,
            placement,
        }
    }

    /// The block whose south-west corner a vehicle named (a TERRAIN_REQUEST
    /// or TERRAIN_DATA), or `None` when no block of `placement` has its
    /// corner exactly there: the vehicle places blocks by the other
    /// convention, or the corner is not a block's at all.
    pub fn with_corner(lat: i32, lon: i32, spacing: u16, placement: Placement) -> Option<BlockId> {
        if spacing == 0 {
            return None;
        }
        let (lat64, lon64) = (i64::from(lat), i64::from(lon));
        // The corner lies within a centimetre (truncation) of a whole
        // number of block steps from the degree south-west of it; nudged
        // north-east by that, it falls in its own degree.
        let lat_degrees = (lat64 + 1).div_euclid(10_000_000);
        let lon_degrees = (lon64 + 1).div_euclid(10_000_000);
        let (ref_lat, ref_lon) = (lat_degrees * 10_000_000, lon_degrees * 10_000_000);
        let (n, e) = placement.distance_ne(ref_lat, ref_lon, lat64, lon64);
        let s = f64::from(spacing);
        let gx = (n / (SPACING_X as f64 * s)).round();
        let gy = (e / (SPACING_Y as f64 * s)).round();
        if !(0.0..=f64::from(u16::MAX)).contains(&gx) || !(0.0..=f64::from(u16::MAX)).contains(&gy)
        {
            return None;
        }
        let b = BlockId::at_indices(
            i8::try_from(lat_degrees).ok()?,
            i16::try_from(lon_degrees).ok()?,
            gx as u16,
            gy as u16,
            spacing,
            placement,
        );
        (b.lat == lat && b.lon == lon).then_some(b)
    }

    /// The position (degrees) of grid point `gx` north, `gy` east of the
    /// corner: where the firmware takes height[gx][gy] to be. It measures
    /// every position from the integer degree (calculate_grid_info), so
    /// the point is the one whose distance from the degree is the whole
    /// number of grid steps, not an offset from the (truncated) corner.
    pub fn point(&self, gx: usize, gy: usize) -> (f64, f64) {
        let s = f64::from(self.spacing);
        let (lat, lon) = self.placement.exact_from_degree(
            i64::from(self.lat_degrees) * 10_000_000,
            i64::from(self.lon_degrees) * 10_000_000,
            (usize::from(self.grid_idx_x) * SPACING_X + gx) as f64 * s,
            (usize::from(self.grid_idx_y) * SPACING_Y + gy) as f64 * s,
        );
        (lat * 1e-7, lon * 1e-7)
    }

    /// The blocks ArduPilot asks for around a position: its own and the
    /// eight reached by stepping 0.7 of a block north/south and east/west
    /// (AP_Terrain::send_request).
    pub fn around(lat_deg: f64, lon_deg: f64, spacing: u16, placement: Placement) -> Vec<BlockId> {
        let s = f64::from(spacing);
        let mut out = vec![BlockId::containing(lat_deg, lon_deg, spacing, placement)];
        for x in -1i32..=1 {
            for y in -1i32..=1 {
                // Single-precision metres, as the firmware's 0.7f product.
                let step =
                    |k: i32, size: usize| f64::from(k as f32 * size as f32 * 0.7f32 * s as f32);
                let (lat, lon) =
                    placement.offset(e7(lat_deg), e7(lon_deg), step(x, SIZE_X), step(y, SIZE_Y));
                let b =
                    BlockId::containing(lat as f64 * 1e-7, lon as f64 * 1e-7, spacing, placement);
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
/// generator or a test's closure plug in alike. A source is read from
/// several threads at once (the legs of a mission are judged in
/// parallel), so it is `Sync`.
pub trait HeightSource: Sync {
    /// Terrain height AMSL, metres, at (lat, lon) degrees.
    fn height_amsl(&self, lat_deg: f64, lon_deg: f64) -> Option<f64>;
}

impl<F: Fn(f64, f64) -> Option<f64> + Sync> HeightSource for F {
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

    const P: Placement = Placement::Current;

    #[test]
    fn blocks_start_on_whole_block_steps_from_the_degree() {
        let b = BlockId::containing(-35.363262, 149.165237, 100, P);
        assert_eq!((b.lat_degrees, b.lon_degrees), (-36, 149));
        // The corner is south-west of the point, within one block step.
        assert!(b.lat as f64 * 1e-7 <= -35.363262 && b.lon as f64 * 1e-7 <= 149.165237);
        let (n, e) = P.distance_ne(
            i64::from(b.lat),
            i64::from(b.lon),
            e7(-35.363262),
            e7(149.165237),
        );
        assert!((0.0..(SPACING_X as f64 * 100.0 + 1.0)).contains(&n), "{n}");
        assert!((0.0..(SPACING_Y as f64 * 100.0 + 1.0)).contains(&e), "{e}");
        // A point of the block lies in the block again.
        let (lat, lon) = b.point(3, 5);
        assert_eq!(BlockId::containing(lat + 1e-7, lon + 1e-7, 100, P), b);
        let around = BlockId::around(-35.363262, 149.165237, 100, P);
        assert_eq!(around[0], b);
        assert!((4..=9).contains(&around.len()), "{}", around.len());
    }

    /// ArduCopter 4.7 SITL started at (-35.363262, 149.165237) asks first
    /// for the block at (-35.3747690, 149.1548424), then for the eight
    /// around it at these corners (TERRAIN_REQUEST, 100 m spacing). Before
    /// 4.1 the home block's corner was at longitude 149.1554539.
    #[test]
    fn corners_are_where_arducopter_4_7_asks_for_them() {
        let asked = [
            (-353747690, 1491548424),
            (-353963287, 1491238906),
            (-353963287, 1491548633),
            (-353963287, 1491858360),
            (-353747690, 1491238739),
            (-353747690, 1491858108),
            (-353532093, 1491238571),
            (-353532093, 1491548214),
            (-353532093, 1491857857),
        ];
        let around = BlockId::around(-35.363262, 149.165237, 100, P);
        let mut got: Vec<(i32, i32)> = around.iter().map(|b| (b.lat, b.lon)).collect();
        assert_eq!(got[0], asked[0]);
        got.sort();
        let mut want = asked.to_vec();
        want.sort();
        assert_eq!(got, want);
        let old = BlockId::containing(-35.363262, 149.165237, 100, Placement::Pre41);
        assert_eq!((old.lat, old.lon), (-353747690, 1491554539));
        // Every corner asked for is recognised as a block's, by its own
        // convention only.
        for (lat, lon) in asked {
            let b = BlockId::with_corner(lat, lon, 100, P).expect("a 4.1 corner");
            assert_eq!(
                (b.lat, b.lon, b.lat_degrees, b.lon_degrees),
                (lat, lon, -36, 149)
            );
        }
        assert!(BlockId::with_corner(-353747690, 1491548424, 100, Placement::Pre41).is_none());
        assert!(BlockId::with_corner(-353747690, 1491554539, 100, Placement::Pre41).is_some());
        assert!(BlockId::with_corner(-353747691, 1491548424, 100, P).is_none());
        // Corners the same SITL asked for over missions/jacksboro.toml.
        for (lat, lon) in [
            (364958728, -841578935),
            (364958728, -842202717),
            (365174325, -841889707),
            (364958728, -841890826),
        ] {
            assert!(
                BlockId::with_corner(lat, lon, 100, P).is_some(),
                "({lat}, {lon})"
            );
        }
    }

    #[test]
    fn grid_points_are_whole_steps_from_the_degree() {
        for placement in [Placement::Current, Placement::Pre41] {
            let b = BlockId::containing(36.524167, -84.171667, 100, placement);
            let ref_e7 = (
                i64::from(b.lat_degrees) * 10_000_000,
                i64::from(b.lon_degrees) * 10_000_000,
            );
            for (gx, gy) in [(0, 0), (27, 31), (13, 5)] {
                let (lat, lon) = b.point(gx, gy);
                let (n, e) = placement.distance_ne(ref_e7.0, ref_e7.1, e7(lat), e7(lon));
                let want_n = (usize::from(b.grid_idx_x) * SPACING_X + gx) as f64 * 100.0;
                let want_e = (usize::from(b.grid_idx_y) * SPACING_Y + gy) as f64 * 100.0;
                assert!((n - want_n).abs() < 0.05, "{placement}: {n} vs {want_n}");
                assert!((e - want_e).abs() < 0.05, "{placement}: {e} vs {want_e}");
            }
            // Row 24 of a block is row 0 of the block north of it.
            let north = BlockId::at_indices(
                b.lat_degrees,
                b.lon_degrees,
                b.grid_idx_x + 1,
                b.grid_idx_y,
                100,
                placement,
            );
            assert_eq!(b.point(SPACING_X, 3), north.point(0, 3));
        }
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
