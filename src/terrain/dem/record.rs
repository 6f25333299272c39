//! How plan.json records a ground that came from a DEM: the file, the
//! datum, where home is, and the obstacles in the map frame, so that
//! `dhole check` and `dhole export` rebuild the same ground from the
//! record and the DEM file alone.

use super::ground::DemGround;
use super::{tiles, Dem, DemError, VerticalDatum};
use crate::frames::Geodetic;
use crate::terrain::obstacles::Obstacle;
use crate::terrain::source::DemWorld;
use crate::terrain::strip::Strip;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// A DEM ground as plan.json stores it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemRecord {
    /// The DEM file (absolute when it could be made so).
    pub file: PathBuf,
    /// Vertical datum of its heights.
    pub datum: VerticalDatum,
    /// Home [lat, lon, alt_amsl] (degrees, degrees, metres).
    pub home: [f64; 3],
    /// Home's map [x, y], metres.
    pub(crate) home_map: [f64; 2],
    /// Metres added to every DEM height (home's altitude minus the DEM
    /// under the start).
    pub shift_m: f64,
    /// The obstacle file the obstacles were read from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) obstacle_file: Option<PathBuf>,
    /// The obstacles in the map frame.
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// The planning strip the ground was built over (absent: the whole map).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area: Option<Strip>,
    /// When `file` is a tile folder, the tiles read from it (south-west
    /// corners [lat, lon], whole degrees).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tiles: Vec<[i32; 2]>,
}

impl DemRecord {
    /// The ground again, from the DEM file, over a map of `size` metres.
    pub fn ground(&self, size: [f64; 2]) -> Result<DemWorld, DemError> {
        let dem = if self.file.is_dir() {
            tiles::read(&self.file, &self.tiles)?
        } else {
            Dem::load(&self.file)?
        }
        .with_datum(self.datum);
        let home = Geodetic {
            lat_deg: self.home[0],
            lon_deg: self.home[1],
            height_m: self.home[2],
        };
        let area = self.area.unwrap_or(Strip {
            origin: [0.0, 0.0],
            axis: [1.0, 0.0],
            size,
        });
        let ground = DemGround::over(
            dem,
            self.datum,
            home,
            self.home_map,
            self.shift_m,
            size,
            area,
        )
        .map_err(|e| DemError::Name {
            file: self.file.clone(),
            reason: format!("cannot place the DEM around the recorded home: {e}"),
        })?;
        Ok(DemWorld::new(ground, self.obstacles.clone()))
    }
}
