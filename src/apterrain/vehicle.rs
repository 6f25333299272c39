//! The terrain a vehicle believes in: what ArduPilot's AP_Terrain makes of
//! the grid dhole serves and exports, so that a terrain-frame mission can
//! be judged where the vehicle will actually fly it.
//!
//! The firmware keeps whole-metre heights ([`super::stored_height`]) at
//! the nodes of a grid `spacing` metres apart, measured from the integer
//! degree south-west of a position by its own flat-earth distance
//! ([`Placement::distance_ne`]), and interpolates bilinearly within the
//! grid square, in single precision (AP_Terrain::height_amsl over
//! calculate_grid_info). Every height it uses is then shifted by the
//! reference offset: home's altitude less its terrain height at home,
//! clamped to TERRAIN_OFS_MAX, so that the terrain at home is home's
//! altitude. Between the nodes a 100 m grid misses ridges and valleys of
//! a 3" DEM by metres, which is why a terrain-frame leg is not the same
//! height above the real ground all along.
//!
//! Nothing here invents a height: a node the source cannot answer makes
//! the position unanswerable ([`VehicleTerrainError::NoHeight`]).

use super::{e7, stored_height, HeightSource, Placement};
use crate::mission::raw::RawHome;

/// ArduPilot's TERRAIN_OFS_MAX default, metres: the largest reference
/// offset the firmware applies.
pub const DEFAULT_OFFSET_MAX_M: f64 = 30.0;

/// Why the vehicle's terrain cannot be given at a position.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum VehicleTerrainError {
    /// The grid spacing is zero (TERRAIN_SPACING must be positive).
    #[error("terrain grid spacing must be a positive number of metres, got 0")]
    ZeroSpacing,
    /// A grid node the position needs has no height in the source.
    #[error("the vehicle's terrain at lat {lat:.7}, lon {lon:.7} needs the grid node at lat {node_lat:.7}, lon {node_lon:.7}, where the heights have no data")]
    NoHeight {
        /// The position asked for, degrees.
        lat: f64,
        /// The position asked for, degrees.
        lon: f64,
        /// The node without a height, degrees.
        node_lat: f64,
        /// The node without a height, degrees.
        node_lon: f64,
    },
}

/// Where a position falls in the vehicle's grid: the integer degree it is
/// measured from and its fractional grid coordinates (north, east) in
/// grid steps from there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridPosition {
    /// Integer degrees (latitude, longitude) south-west of the position.
    pub degree: (i64, i64),
    /// Grid steps north of the degree (integer part: the node row).
    pub north: f64,
    /// Grid steps east of the degree (integer part: the node column).
    pub east: f64,
}

/// The vehicle's terrain model over a height source: the grid the
/// vehicle is given (by `dhole terrain-server`, `upload --serve-terrain`
/// or `export --format ardupilot-terrain`) and the firmware's arithmetic
/// on it.
pub struct VehicleTerrain<'a> {
    source: &'a dyn HeightSource,
    spacing: u16,
    placement: Placement,
}

fn f32r(v: f64) -> f64 {
    v as f32 as f64
}

impl<'a> VehicleTerrain<'a> {
    /// The grid of `source` every `spacing` metres (TERRAIN_SPACING),
    /// placed by `placement`.
    pub fn new(
        source: &'a dyn HeightSource,
        spacing: u16,
        placement: Placement,
    ) -> Result<VehicleTerrain<'a>, VehicleTerrainError> {
        if spacing == 0 {
            return Err(VehicleTerrainError::ZeroSpacing);
        }
        Ok(VehicleTerrain {
            source,
            spacing,
            placement,
        })
    }

    /// The grid spacing, metres.
    pub fn spacing(&self) -> u16 {
        self.spacing
    }

    /// Where (lat, lon) degrees falls in the grid, as the firmware
    /// computes it from the position in whole 1e-7 degrees.
    pub fn grid_position(&self, lat_deg: f64, lon_deg: f64) -> GridPosition {
        let (lat, lon) = (e7(lat_deg), e7(lon_deg));
        let degree = (lat.div_euclid(10_000_000), lon.div_euclid(10_000_000));
        let (n, e) =
            self.placement
                .distance_ne(degree.0 * 10_000_000, degree.1 * 10_000_000, lat, lon);
        let s = f32::from(self.spacing);
        // Single precision, as calculate_grid_info: the node index is
        // the truncated quotient, the fraction what is left of it.
        let split = |d: f64| {
            let idx = (d as f32 / s).max(0.0).trunc();
            let frac = (d as f32 - idx * s) / s;
            f64::from(idx) + f64::from(frac)
        };
        GridPosition {
            degree,
            north: split(n),
            east: split(e),
        }
    }

    /// The position (degrees) of node (`i` north, `j` east) of the grid
    /// measured from the integer degree `degree`.
    pub fn node(&self, degree: (i64, i64), i: i64, j: i64) -> (f64, f64) {
        let s = f64::from(self.spacing);
        let (lat0, lon0) = (degree.0 as f64 * 1e7, degree.1 as f64 * 1e7);
        let inv = f32r(89.832_049_533_689_22);
        let lat = lat0 + i as f64 * s * inv;
        let lon_scale = |lat_e7: f64| match self.placement {
            Placement::Current => {
                let c = f32r(f32r(1.0e-7) * f32r(std::f64::consts::PI / 180.0));
                f32r(f32r(f32r(lat_e7) * c).cos()).max(0.01)
            }
            Placement::Pre41 => f32r(f32r((lat_e7 * 1e-7).to_radians()).cos()).max(0.01),
        };
        let scale_lat = match self.placement {
            Placement::Current => (lat0 + lat) / 2.0,
            Placement::Pre41 => lat0,
        };
        let lon = lon0 + j as f64 * s * inv / lon_scale(scale_lat);
        (lat * 1e-7, lon * 1e-7)
    }

    /// The whole-metre height the vehicle holds at a node.
    fn node_height(
        &self,
        degree: (i64, i64),
        i: i64,
        j: i64,
        at: (f64, f64),
    ) -> Result<f64, VehicleTerrainError> {
        let (nl, no) = self.node(degree, i, j);
        self.source
            .height_amsl(nl, no)
            .map(|h| f64::from(stored_height(h)))
            .ok_or(VehicleTerrainError::NoHeight {
                lat: at.0,
                lon: at.1,
                node_lat: nl,
                node_lon: no,
            })
    }

    /// The vehicle's terrain height AMSL at (lat, lon) degrees, before
    /// the reference offset (AP_Terrain::height_amsl uncorrected).
    pub fn height_amsl(&self, lat_deg: f64, lon_deg: f64) -> Result<f64, VehicleTerrainError> {
        let g = self.grid_position(lat_deg, lon_deg);
        let (i, j) = (g.north.floor(), g.east.floor());
        let (fx, fy) = ((g.north - i) as f32, (g.east - j) as f32);
        let (i, j) = (i as i64, j as i64);
        let at = (lat_deg, lon_deg);
        let h = |di: i64, dj: i64| {
            self.node_height(g.degree, i + di, j + dj, at)
                .map(|h| h as f32)
        };
        let (h00, h01, h10, h11) = (h(0, 0)?, h(0, 1)?, h(1, 0)?, h(1, 1)?);
        let avg1 = (1.0 - fx) * h00 + fx * h10;
        let avg2 = (1.0 - fx) * h01 + fx * h11;
        Ok(f64::from((1.0 - fy) * avg1 + fy * avg2))
    }

    /// AP_Terrain's reference offset for a vehicle armed at `home`:
    /// home's altitude less the vehicle's terrain height there, clamped
    /// to `offset_max` metres (TERRAIN_OFS_MAX; 0 disables the offset).
    pub fn reference_offset(
        &self,
        home: RawHome,
        offset_max: f64,
    ) -> Result<f64, VehicleTerrainError> {
        if offset_max <= 0.0 {
            return Ok(0.0);
        }
        let t = self.height_amsl(home.lat, home.lon)?;
        Ok((home.alt_amsl - t).clamp(-offset_max, offset_max))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ridged surface that varies within every grid square.
    fn ground(lat: f64, lon: f64) -> Option<f64> {
        Some(500.0 + 80.0 * (lat * 900.0).sin() * (lon * 700.0).cos() + 3.3 * (lat * 9000.0).sin())
    }

    #[test]
    fn bilinear_between_whole_metre_nodes() {
        let src = ground;
        let vt = VehicleTerrain::new(&src, 100, Placement::Current).unwrap();
        let g = vt.grid_position(36.524167, -84.171667);
        assert_eq!(g.degree, (36, -85));
        let (i, j) = (g.north.floor() as i64, g.east.floor() as i64);
        // At a node, the node's whole-metre height.
        let (nl, no) = vt.node(g.degree, i + 1, j + 1);
        let at_node = vt.height_amsl(nl + 1e-8, no + 1e-8).unwrap();
        let want = ground(nl, no).unwrap().round();
        assert!((at_node - want).abs() < 0.05, "{at_node} vs {want}");
        // Between nodes, within the range of the four around.
        let h = vt.height_amsl(36.524167, -84.171667).unwrap();
        let corners: Vec<f64> = [(0, 0), (0, 1), (1, 0), (1, 1)]
            .iter()
            .map(|&(a, b)| {
                let (la, lo) = vt.node(g.degree, i + a, j + b);
                ground(la, lo).unwrap().round()
            })
            .collect();
        let lo = corners.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = corners.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert!(
            (lo - 1e-3..=hi + 1e-3).contains(&h),
            "{h} not in {lo}..{hi}"
        );
    }

    #[test]
    fn nodes_agree_with_the_grid_blocks() {
        for placement in [Placement::Current, Placement::Pre41] {
            let src = ground;
            let vt = VehicleTerrain::new(&src, 100, placement).unwrap();
            let b = super::super::BlockId::containing(36.524167, -84.171667, 100, placement);
            let (gi, gj) = (
                i64::from(b.grid_idx_x) * super::super::SPACING_X as i64 + 5,
                i64::from(b.grid_idx_y) * super::super::SPACING_Y as i64 + 7,
            );
            let (la, lo) = vt.node((i64::from(b.lat_degrees), i64::from(b.lon_degrees)), gi, gj);
            let (lb, lob) = b.point(5, 7);
            assert!(
                (la - lb).abs() < 1e-9 && (lo - lob).abs() < 1e-9,
                "{placement}"
            );
        }
    }

    #[test]
    fn refuses_what_the_source_cannot_answer() {
        let src = |lat: f64, _lon: f64| (lat < 36.5).then_some(300.0);
        let vt = VehicleTerrain::new(&src, 100, Placement::Current).unwrap();
        assert!(vt.height_amsl(36.40, -84.2).is_ok());
        let e = vt.height_amsl(36.60, -84.2).unwrap_err();
        assert!(matches!(e, VehicleTerrainError::NoHeight { .. }), "{e}");
        assert!(e.to_string().contains("no data"));
        assert_eq!(
            VehicleTerrain::new(&src, 0, Placement::Current).err(),
            Some(VehicleTerrainError::ZeroSpacing)
        );
    }

    #[test]
    fn reference_offset_puts_home_on_home_altitude_within_the_clamp() {
        let src = ground;
        let vt = VehicleTerrain::new(&src, 100, Placement::Current).unwrap();
        let (lat, lon) = (36.524167, -84.171667);
        let t = vt.height_amsl(lat, lon).unwrap();
        let home = RawHome {
            lat,
            lon,
            alt_amsl: t + 2.5,
        };
        assert!((vt.reference_offset(home, 30.0).unwrap() - 2.5).abs() < 1e-4);
        let far = RawHome {
            alt_amsl: t + 80.0,
            ..home
        };
        assert_eq!(vt.reference_offset(far, 30.0).unwrap(), 30.0);
        assert_eq!(vt.reference_offset(far, 0.0).unwrap(), 0.0);
    }
}
