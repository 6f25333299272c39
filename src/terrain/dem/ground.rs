//! A DEM seen in a mission's map frame: the ground height under every map
//! point, through the exact ellipsoidal transform of [`crate::frames`].
//!
//! The map frame is the local east-north-up frame at home (the ground
//! point below the start), shifted so that home is at map (hx, hy, hz)
//! with hz = home's AMSL altitude: map z is then close to an AMSL altitude
//! near home, and exactly the ENU up component plus hz everywhere. The
//! ground at map (x, y) is the z for which the map point (x, y, z) lies at
//! the DEM's height (plus `shift`, see [`DemGround::new`]) at its own
//! latitude and longitude; 5 km from home that is about 2 m below the
//! DEM height, the earth's curvature.
//!
//! The transform is evaluated exactly on a lattice every
//! [`PROJECTION_STEP`] metres at two altitudes and interpolated between
//! (bilinear across, linear in altitude). The map -> geodetic transform is
//! smooth at the scale of the earth's radius R, so the interpolation is
//! off by about step^2 / (8 R) = 0.2 mm in position; each height lookup
//! then costs a few multiplications instead of an iterated latitude.

use super::{Dem, LookupError, VerticalDatum};
use crate::frames::{Enu, FrameError, Geodetic, LocalFrame};
use crate::terrain::strip::Strip;
use crate::terrain::Surface;
use std::path::{Path, PathBuf};

/// Spacing of the exactly transformed lattice, metres.
pub(crate) const PROJECTION_STEP: f64 = 100.0;

/// Spacing of the coarser lattice over the whole map that gives the ground
/// beyond the planned area, metres: off by about step^2 / (8 R) = 2 cm in
/// position, invisible in a picture of the map, which is what reads there.
const OUTER_STEP: f64 = 1000.0;

/// Why a map point has no ground height.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GroundError {
    /// The DEM has no height there.
    #[error("map ({x:.1}, {y:.1}) m: {source}")]
    Dem {
        /// Map x, metres.
        x: f64,
        /// Map y, metres.
        y: f64,
        /// Why the DEM has no height.
        source: LookupError,
    },
    /// The point is beyond the lattice built around the map (or around
    /// the strip the ground was built over).
    #[error("map ({x:.1}, {y:.1}) m is beyond the planned area's surroundings")]
    OffMap {
        /// Map x, metres.
        x: f64,
        /// Map y, metres.
        y: f64,
    },
}

/// The DEM in a mission's map frame.
#[derive(Debug, Clone)]
pub struct DemGround {
    dem: std::sync::Arc<Dem>,
    datum: VerticalDatum,
    frame: LocalFrame,
    home_map: [f64; 3],
    shift: f64,
    size: [f64; 2],
    area: Strip,
    lattice: Lattice,
    /// Over the whole map and beyond, every [`OUTER_STEP`] (boxed: the
    /// ground is held by value in enums beside much smaller variants).
    outer: Box<Lattice>,
}

/// Geodetic (lat, lon, height) of map points on a lattice at two altitudes.
#[derive(Debug, Clone)]
struct Lattice {
    /// The lattice's axes: node (i, j) is at (u, v) = origin + step (i, j).
    frame: Strip,
    origin: [f64; 2],
    step: f64,
    n: [usize; 2],
    z: [f64; 2],
    /// Per node, [lat, lon, h] at z[0] and at z[1], row-major (n[0] + 1 per row).
    nodes: Vec<[[f64; 3]; 2]>,
}

impl Lattice {
    /// The exact transform every `step` metres over `area` and two steps
    /// around it, at altitudes `z` (map metres).
    fn new(frame: &LocalFrame, home_map: [f64; 3], area: Strip, step: f64, z: [f64; 2]) -> Self {
        let margin = 2.0 * step;
        let origin = [-margin, -margin];
        let n = [
            ((area.size[0] + 2.0 * margin) / step).ceil() as usize,
            ((area.size[1] + 2.0 * margin) / step).ceil() as usize,
        ];
        let row = n[0] + 1;
        let mut nodes = vec![[[0.0; 3]; 2]; row * (n[1] + 1)];
        crate::terrain::fill_nodes(&mut nodes, |k| {
            let [x, y] = area.to_map(
                origin[0] + (k % row) as f64 * step,
                origin[1] + (k / row) as f64 * step,
            );
            z.map(|zz| {
                let g = frame.to_geodetic(Enu {
                    east: x - home_map[0],
                    north: y - home_map[1],
                    up: zz - home_map[2],
                });
                [g.lat_deg, g.lon_deg, g.height_m]
            })
        });
        Lattice {
            frame: area,
            origin,
            step,
            n,
            z,
            nodes,
        }
    }

    /// [lat, lon, height] of map point (x, y, z), interpolated.
    fn geodetic(&self, x: f64, y: f64, z: f64) -> Option<[f64; 3]> {
        self.column(x, y).map(|c| c.at(z))
    }

    /// The lattice cell over map point (x, y), weighted for the point: what
    /// [`Lattice::geodetic`] finds there at any altitude.
    fn column(&self, x: f64, y: f64) -> Option<Column> {
        let l = self;
        let (u, v) = l.frame.to_uv(x, y);
        let fx = (u - l.origin[0]) / l.step;
        let fy = (v - l.origin[1]) / l.step;
        if !(fx >= 0.0 && fy >= 0.0 && fx <= l.n[0] as f64 && fy <= l.n[1] as f64) {
            return None;
        }
        let i = (fx.floor() as usize).min(l.n[0] - 1);
        let j = (fy.floor() as usize).min(l.n[1] - 1);
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let row = l.n[0] + 1;
        let corners = [
            ((1.0 - tx) * (1.0 - ty), j * row + i),
            (tx * (1.0 - ty), j * row + i + 1),
            ((1.0 - tx) * ty, (j + 1) * row + i),
            (tx * ty, (j + 1) * row + i + 1),
        ]
        .map(|(w, k)| {
            let [lo, hi] = l.nodes[k];
            (w, lo, [0, 1, 2].map(|c| hi[c] - lo[c]))
        });
        Some(Column { z: l.z, corners })
    }
}

/// A lattice cell's four corners over one map point, with their weights
/// there: the geodetic coordinates of the point at any altitude, each
/// altitude at the price of the vertical interpolation alone.
struct Column {
    z: [f64; 2],
    /// Per corner: its weight, [lat, lon, h] at the lower altitude, and
    /// their change to the upper one.
    corners: [(f64, [f64; 3], [f64; 3]); 4],
}

impl Column {
    /// [lat, lon, height] at map altitude `z`.
    fn at(&self, z: f64) -> [f64; 3] {
        let tz = (z - self.z[0]) / (self.z[1] - self.z[0]);
        let mut out = [0.0; 3];
        for (w, lo, d) in &self.corners {
            for c in 0..3 {
                out[c] += w * (lo[c] + tz * d[c]);
            }
        }
        out
    }
}

impl DemGround {
    /// The DEM `dem` over a map of `size` metres whose home (WGS84, AMSL
    /// altitude `home.height_m`) is at map point `home_map_xy` (map z of
    /// home = its AMSL altitude). `shift` metres are added to every DEM
    /// height: home's altitude minus the DEM under it, so the ground under
    /// the start is home, even when the mission file gives a home altitude
    /// that differs from the DEM (0 when home comes from the DEM).
    pub fn new(
        dem: Dem,
        datum: VerticalDatum,
        home: Geodetic,
        home_map_xy: [f64; 2],
        shift: f64,
        size: [f64; 2],
    ) -> Result<DemGround, FrameError> {
        let area = Strip {
            origin: [0.0, 0.0],
            axis: [1.0, 0.0],
            size,
        };
        DemGround::over(dem, datum, home, home_map_xy, shift, size, area)
    }

    /// [`DemGround::new`] with ground only over `area` (and
    /// [`PROJECTION_STEP`]s around it): the transform is built over the
    /// strip, not the whole map, so its cost follows the strip's area.
    /// Points farther out have no ground ([`GroundError::OffMap`]).
    pub fn over(
        dem: Dem,
        datum: VerticalDatum,
        home: Geodetic,
        home_map_xy: [f64; 2],
        shift: f64,
        size: [f64; 2],
        area: Strip,
    ) -> Result<DemGround, FrameError> {
        let frame = LocalFrame::new(home)?;
        let home_map = [home_map_xy[0], home_map_xy[1], home.height_m];
        // Two altitudes bracketing any ground or flight altitude over the
        // DEM (interpolation in altitude is linear and exact in ECEF).
        let range = dem.range().unwrap_or([0.0, 0.0]);
        let z = [range[0] + shift - 1000.0, range[1] + shift + 2000.0];
        let whole = Strip {
            origin: [0.0, 0.0],
            axis: [1.0, 0.0],
            size,
        };
        Ok(DemGround {
            dem: std::sync::Arc::new(dem),
            datum,
            frame,
            home_map,
            shift,
            size,
            area,
            lattice: Lattice::new(&frame, home_map, area, PROJECTION_STEP, z),
            outer: Box::new(Lattice::new(&frame, home_map, whole, OUTER_STEP, z)),
        })
    }

    /// The DEM file.
    pub fn file(&self) -> &Path {
        self.dem.source()
    }

    /// The DEM.
    pub fn dem(&self) -> &Dem {
        &self.dem
    }

    /// The DEM's vertical datum.
    pub fn datum(&self) -> VerticalDatum {
        self.datum
    }

    /// Metres added to every DEM height (see [`DemGround::new`]).
    pub fn shift(&self) -> f64 {
        self.shift
    }

    /// Map extent [x, y], metres.
    pub fn size(&self) -> [f64; 2] {
        self.size
    }

    /// The part of the map that has ground (the whole map unless built
    /// [`DemGround::over`] a strip).
    pub fn area(&self) -> Strip {
        self.area
    }

    /// Home as a map point.
    pub(crate) fn home_map(&self) -> [f64; 3] {
        self.home_map
    }

    /// WGS84 position of a map point, exactly (height: AMSL altitude).
    pub fn geodetic_exact(&self, p: [f64; 3]) -> Geodetic {
        self.frame.to_geodetic(Enu {
            east: p[0] - self.home_map[0],
            north: p[1] - self.home_map[1],
            up: p[2] - self.home_map[2],
        })
    }

    /// Map point of a WGS84 position (height: AMSL altitude), exactly.
    pub(crate) fn map_point(&self, g: Geodetic) -> [f64; 3] {
        let e = self.frame.to_enu(g);
        [
            e.east + self.home_map[0],
            e.north + self.home_map[1],
            e.up + self.home_map[2],
        ]
    }

    /// [lat, lon, height] of map point (x, y, z) from the lattice.
    fn geodetic(&self, x: f64, y: f64, z: f64) -> Option<[f64; 3]> {
        self.lattice.geodetic(x, y, z)
    }

    /// Ground height at map (x, y) as [`DemGround::ground`] finds it, over
    /// `lattice`.
    fn ground_over(&self, lattice: &Lattice, x: f64, y: f64) -> Result<f64, GroundError> {
        let dem_at = |g: [f64; 3]| {
            self.dem
                .height(g[0], g[1])
                .map(|h| h + self.shift)
                .map_err(|source| GroundError::Dem { x, y, source })
        };
        let off = GroundError::OffMap { x, y };
        // Start at home's altitude; each step moves z by the height error,
        // which shrinks by the tilt between the verticals at home and here
        // (below 1e-3 within 6 km), so three steps leave it at rounding.
        let column = lattice.column(x, y).ok_or(off)?;
        let mut z = self.home_map[2];
        for _ in 0..3 {
            let g = column.at(z);
            z += dem_at(g)? - g[2];
        }
        Ok(z)
    }

    /// Ground height at map (x, y): map z, metres. Refused where the DEM
    /// has no height (outside it, or a void).
    pub fn ground(&self, x: f64, y: f64) -> Result<f64, GroundError> {
        self.ground_over(&self.lattice, x, y)
    }

    /// [`DemGround::ground`] through the exact transform instead of the
    /// lattice: slower, but defined over the whole map (where the DEM has
    /// data), for the rare point beyond the planned area.
    pub(crate) fn ground_exact(&self, x: f64, y: f64) -> Result<f64, GroundError> {
        let mut z = self.home_map[2];
        for _ in 0..3 {
            let g = self.geodetic_exact([x, y, z]);
            let h = self
                .dem
                .height(g.lat_deg, g.lon_deg)
                .map_err(|source| GroundError::Dem { x, y, source })?;
            z += h + self.shift - g.height_m;
        }
        Ok(z)
    }

    /// Map altitude of AMSL altitude `amsl` above map (x, y).
    pub(crate) fn z_of_amsl(&self, x: f64, y: f64, amsl: f64) -> Option<f64> {
        let mut z = amsl;
        for _ in 0..3 {
            let g = self.geodetic(x, y, z)?;
            z += amsl - g[2];
        }
        Some(z)
    }

    /// The optimizer's grid of this ground every `step` metres over the
    /// map; refused at the first node without a height (the map leaves the
    /// DEM or crosses a void).
    pub fn grid(&self, step: f64) -> Result<crate::terrain::Grid, GroundError> {
        let [nx, ny] = crate::terrain::grid::dims(self.size, step);
        let row = nx + 1;
        let mut z = vec![Ok(0.0); row * (ny + 1)];
        crate::terrain::fill_nodes(&mut z, |k| {
            self.ground((k % row) as f64 * step, (k / row) as f64 * step)
        });
        let z = z.into_iter().collect::<Result<Vec<f64>, _>>()?;
        Ok(crate::terrain::Grid::from_nodes(self.size, step, &z))
    }
}

impl DemGround {
    /// The optimizer's grid of this ground over `strip` every `step`
    /// metres ([`crate::terrain::Grid::over_strip`]), walled beyond it at `wall`
    /// metres. Nodes within `needed` (the start-goal line and its margin)
    /// must have a height: the first without one is refused. Farther out,
    /// the strip is room for detours only, and a node without ground (the
    /// DEM ends, or a void) is a wall at `wall` metres like the strip's
    /// edge, so a route near a DEM's edge plans on the side that has data.
    pub(crate) fn strip_grid(
        &self,
        strip: &Strip,
        needed: &Strip,
        step: f64,
        wall: f64,
    ) -> Result<crate::terrain::Grid, GroundError> {
        let grid =
            crate::terrain::Grid::over_strip(strip, step, wall, |x, y| match self.ground(x, y) {
                Ok(z) => z,
                Err(_) if needed.contains(x, y, step) => f64::NAN,
                Err(_) => wall,
            });
        // A node without ground is NaN; find the first one again for its
        // reason (the grid's own order: along u, then across).
        if grid.has_nan() {
            let [cu, cv] = crate::terrain::grid::dims(strip.size, step);
            let frame = strip.grown(step);
            for j in 1..=cv + 1 {
                for i in 1..=cu + 1 {
                    let p = frame.to_map(i as f64 * step, j as f64 * step);
                    if needed.contains(p[0], p[1], step) {
                        self.ground(p[0], p[1])?;
                    }
                }
            }
        }
        Ok(grid)
    }
}

impl Surface for DemGround {
    /// Ground height, or +infinity where there is none: a point without
    /// ground under it never has clearance. Beyond the planned area's
    /// lattice (pictures of the whole map) the coarser lattice over the
    /// whole map gives it, and beyond that the exact transform.
    fn height(&self, x: f64, y: f64) -> f64 {
        match self.ground(x, y) {
            Ok(z) => z,
            Err(GroundError::OffMap { .. }) => match self.ground_over(&self.outer, x, y) {
                Ok(z) => z,
                Err(GroundError::OffMap { .. }) => self.ground_exact(x, y).unwrap_or(f64::INFINITY),
                Err(_) => f64::INFINITY,
            },
            Err(_) => f64::INFINITY,
        }
    }
}

/// A DEM file resolved relative to the directory of the file naming it.
pub fn resolve(base: &Path, name: &Path) -> PathBuf {
    if name.is_absolute() {
        name.to_path_buf()
    } else {
        base.parent().unwrap_or(Path::new(".")).join(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::dem::SampleLattice;

    /// A plane DEM around (36.5 N, 84.25 W) at 3" steps: 500 m plus 1 m per
    /// 3" east.
    fn plane_dem() -> Dem {
        let step = 1.0 / 1200.0;
        let (cols, rows) = (400, 300);
        let z = (0..cols * rows).map(|k| (500 + k % cols) as f32).collect();
        Dem::new(
            "plane.tif".into(),
            cols,
            rows,
            SampleLattice {
                lon0: -84.4,
                lat0: 36.6,
                dlon: step,
                dlat: -step,
            },
            z,
            VerticalDatum::Egm96,
        )
    }

    #[test]
    fn ground_lies_on_the_dem_at_its_own_position() {
        let dem = plane_dem();
        let home_h = dem.height(36.5, -84.25).unwrap();
        let home = Geodetic {
            lat_deg: 36.5,
            lon_deg: -84.25,
            height_m: home_h,
        };
        let g = DemGround::new(
            dem.clone(),
            VerticalDatum::Egm96,
            home,
            [3000.0, 2000.0],
            0.0,
            [9000.0, 6000.0],
        )
        .unwrap();
        assert!((g.ground(3000.0, 2000.0).unwrap() - home_h).abs() < 1e-6);
        for (x, y) in [
            (0.0, 0.0),
            (8999.0, 5999.0),
            (4321.0, 123.0),
            (7000.0, 4000.0),
        ] {
            let z = g.ground(x, y).unwrap();
            let p = g.geodetic_exact([x, y, z]);
            let want = dem.height(p.lat_deg, p.lon_deg).unwrap();
            assert!(
                (p.height_m - want).abs() < 1e-3,
                "({x}, {y}): {} vs {want}",
                p.height_m
            );
        }
        // 6 km west of home the tangent plane is about 3 m above the earth.
        let p = g.geodetic_exact([-3000.0 + 3000.0, 2000.0, home_h]);
        assert!(p.height_m > home_h + 0.5);
        assert!(g.grid(50.0).is_ok());
    }

    #[test]
    fn a_map_leaving_the_dem_is_refused() {
        let dem = plane_dem();
        let home = Geodetic {
            lat_deg: 36.5,
            lon_deg: -84.25,
            height_m: 680.0,
        };
        // The DEM reaches 0.15 deg (13 km) east of home's longitude: 20 km is too far.
        let g = DemGround::new(
            dem,
            VerticalDatum::Egm96,
            home,
            [1000.0, 1000.0],
            0.0,
            [20_000.0, 2000.0],
        )
        .unwrap();
        let e = g.grid(100.0).unwrap_err().to_string();
        assert!(e.contains("outside the DEM"), "{e}");
    }
}
