//! The heights dhole gives a vehicle for a plan: the ground the plan was
//! made over, as metres AMSL at WGS84 positions.
//!
//! Over the paper's Gaussian terrain that is the surface through the
//! mission's anchor ([`MapHeights`]). Over a DEM it is the DEM itself,
//! interpolated at each position's own latitude and longitude, plus the
//! plan's recorded shift (home's altitude minus the DEM under the start),
//! exactly the ground the planner judged clearance against
//! (`PlanRecord::heights` makes them for a plan). Positions where the DEM has no data (outside it, or a void) have no
//! height: nothing is sent or written for them.

use super::{HeightSource, MapHeights};
use crate::mission::model::Anchor;
use crate::terrain::dem::ground::DemGround;
use crate::terrain::{Ground, Terrain};

/// Why a plan's ground cannot be given to a vehicle.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlanHeightsError {
    /// The plan has no home, so its map cannot be placed on the earth.
    #[error("key `home`: missing; the terrain cannot be placed on the earth without it")]
    NoHome,
    /// The DEM the plan names cannot be read again.
    #[error(transparent)]
    Dem(#[from] crate::terrain::dem::DemError),
    /// Home is not a usable WGS84 position.
    #[error("home: {0}")]
    Frame(#[from] crate::frames::FrameError),
}

/// A DEM's heights AMSL at WGS84 positions, refused where it has no data.
#[derive(Debug, Clone)]
pub struct DemHeights {
    ground: DemGround,
}

impl DemHeights {
    /// The heights of `ground`'s DEM, shifted as the plan's ground is.
    pub fn new(ground: DemGround) -> DemHeights {
        DemHeights { ground }
    }
}

impl HeightSource for DemHeights {
    fn height_amsl(&self, lat_deg: f64, lon_deg: f64) -> Option<f64> {
        let h = self.ground.dem().height(lat_deg, lon_deg).ok()?;
        let h = h + self.ground.shift();
        h.is_finite().then_some(h)
    }
}

/// The ground of a plan as heights AMSL.
pub enum PlanHeights {
    /// The Gaussian terrain through the anchor.
    Peaks(MapHeights<Terrain>),
    /// The DEM.
    Dem(DemHeights),
}

impl PlanHeights {
    /// The heights of `ground`, whose map `anchor` places on the earth.
    pub fn of_ground(ground: Ground, anchor: Anchor) -> PlanHeights {
        match ground {
            Ground::Peaks(t) => PlanHeights::Peaks(MapHeights { surface: t, anchor }),
            Ground::Dem(w) => PlanHeights::Dem(DemHeights::new(w.ground)),
        }
    }

    /// Where the heights come from, for messages: "the plan's terrain" or
    /// "the DEM FILE".
    pub fn describe(&self) -> String {
        match self {
            PlanHeights::Peaks(_) => "the plan's terrain".to_string(),
            PlanHeights::Dem(d) => format!("the DEM {}", d.ground.file().display()),
        }
    }
}

impl HeightSource for PlanHeights {
    fn height_amsl(&self, lat_deg: f64, lon_deg: f64) -> Option<f64> {
        match self {
            PlanHeights::Peaks(m) => m.height_amsl(lat_deg, lon_deg),
            PlanHeights::Dem(d) => d.height_amsl(lat_deg, lon_deg),
        }
    }
}
