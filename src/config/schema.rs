//! The mission file's schema: one Rust type per TOML table, with the
//! paper's values (Table 3) as each field's default.
//!
//! Every table refuses unknown keys (`deny_unknown_fields`), so a misspelt
//! key is an error, never silently ignored. The fields resolved on loading
//! (`start`, `goal`, `geo`) are not read from the file; the checks on the
//! values are in `validate.rs`, the reading in `load.rs`.

use super::geo::{GeoMission, PointSpec};
use super::{Algorithm, Profile};
use crate::terrain::dem::VerticalDatum;
use crate::terrain::{Peak, PeakRules, Scenario};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The whole mission file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionConfig {
    /// Free-form scenario name, shown in summaries.
    #[serde(default = "default_name")]
    pub name: String,
    /// Start as the file gives it: local [x, y, z] metres, or
    /// { lat, lon, agl } / { lat, lon, amsl } over a DEM.
    #[serde(rename = "start")]
    pub(crate) start_at: PointSpec,
    /// Goal as the file gives it (as `start`).
    #[serde(rename = "goal")]
    pub(crate) goal_at: PointSpec,
    /// Local start point [x, y, z] in metres (x east, y north, z up above
    /// the map datum), resolved from `start_at`.
    #[serde(skip)]
    pub start: [f64; 3],
    /// Local goal point [x, y, z] in metres, resolved from `goal_at`.
    #[serde(skip)]
    pub goal: [f64; 3],
    /// The DEM world of a mission over a DEM (resolved on loading).
    #[serde(skip)]
    pub geo: Option<std::sync::Arc<GeoMission>>,
    /// Map extent and search bounds.
    #[serde(default)]
    pub map: MapConfig,
    /// Terrain generator (Eq. 1).
    #[serde(default)]
    pub terrain: TerrainConfig,
    /// Where the vehicle stands: the WGS84 ground point below `start`.
    pub home: Option<HomeConfig>,
    /// Fitness and optimizer settings.
    #[serde(default)]
    pub planner: PlannerConfig,
    /// Vehicle limits and mission export settings (`[vehicle]`).
    #[serde(default)]
    pub vehicle: crate::mission::limits::VehicleConfig,
    /// Geofence (`[fence]`); none means no fence is planned or written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fence: Option<crate::mission::fence::FenceConfig>,
    /// Rally points (`[[rally]]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rally: Vec<crate::mission::fence::RallyConfig>,
}

fn default_name() -> String {
    "mission".into()
}

/// Map extent (x in [0, size_x], y in [0, size_y]) and the altitude search bounds.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MapConfig {
    /// East extent, metres.
    pub size_x: f64,
    /// North extent, metres.
    pub size_y: f64,
    /// Lowest altitude a control point may take, metres.
    pub z_min: f64,
    /// Highest altitude a control point may take, metres.
    pub z_max: f64,
    /// Spacing of the terrain grid the optimizer interpolates, metres.
    pub grid_step: f64,
}

impl Default for MapConfig {
    fn default() -> Self {
        MapConfig {
            size_x: 100.0,
            size_y: 100.0,
            z_min: 0.0,
            z_max: 100.0,
            grid_step: 0.5,
        }
    }
}

/// Which surface the fitness reads heights from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(crate) enum TerrainModel {
    /// Bilinear interpolation of Eq. 1 sampled on a grid (the paper's "interpolation").
    Grid,
    /// Eq. 1 evaluated exactly.
    Analytic,
}

/// Terrain generation rules: paper Eq. 1, with the counts, ranges and
/// clear zones that make a scenario.
///
/// The generator's rules are [`PeakRules`]; this table repeats its fields
/// flat, because the file writes them flat in `[terrain]` and serde's
/// `flatten` does not combine with `deny_unknown_fields` (a misspelt key
/// would then pass unseen). The rules are documented once, on
/// [`PeakRules`]; `peak_rules` and `Default` convert each
/// way naming every field, so a rule added there and not here does not
/// compile.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// [`PeakRules::seed`].
    pub seed: u64,
    /// Surface the optimizer uses.
    pub(crate) model: TerrainModel,
    /// [`PeakRules::peaks_min`].
    pub peaks_min: usize,
    /// [`PeakRules::peaks_max`].
    pub peaks_max: usize,
    /// [`PeakRules::peak_height`].
    pub peak_height: [f64; 2],
    /// [`PeakRules::peak_radius`].
    pub peak_radius: [f64; 2],
    /// [`PeakRules::hills`].
    pub hills: usize,
    /// [`PeakRules::hill_height`].
    pub hill_height: [f64; 2],
    /// [`PeakRules::hill_sigma`].
    pub hill_sigma: [f64; 2],
    /// [`PeakRules::peak_spacing`].
    pub peak_spacing: f64,
    /// [`PeakRules::clear_radius`].
    pub clear_radius: f64,
    /// [`PeakRules::max_height`].
    pub max_height: f64,
    /// [`PeakRules::clear_height`].
    pub clear_height: f64,
    /// [`PeakRules::max_retries`].
    pub(crate) max_retries: usize,
    /// [`PeakRules::mirror_x`].
    pub(crate) mirror_x: bool,
    /// Explicit Gaussian terms (`[[terrain.peaks]]`, the fields plan.json
    /// writes); when given, the generator is not used.
    pub peaks: Vec<Peak>,
    /// DEM file (GeoTIFF or SRTM .hgt), relative to the mission file; when
    /// given, the ground is this DEM and start and goal are geodetic.
    pub dem: Option<PathBuf>,
    /// Vertical datum of the DEM's heights: "egm96" (mean sea level, as
    /// SRTM and MAVLink's AMSL frames use) or "wgs84" (the ellipsoid).
    pub datum: VerticalDatum,
    /// GeoJSON obstacle file, relative to the mission file (needs `dem`).
    pub obstacles: Option<PathBuf>,
    /// Margin around the start-goal box for a DEM mission's map, metres.
    pub margin: f64,
}

impl TerrainConfig {
    /// The rules the generator draws this table's peaks under.
    pub(crate) fn peak_rules(&self) -> PeakRules {
        PeakRules {
            seed: self.seed,
            peaks_min: self.peaks_min,
            peaks_max: self.peaks_max,
            peak_height: self.peak_height,
            peak_radius: self.peak_radius,
            hills: self.hills,
            hill_height: self.hill_height,
            hill_sigma: self.hill_sigma,
            peak_spacing: self.peak_spacing,
            clear_radius: self.clear_radius,
            max_height: self.max_height,
            clear_height: self.clear_height,
            max_retries: self.max_retries,
            mirror_x: self.mirror_x,
        }
    }
}

impl Default for TerrainConfig {
    /// The generator's own defaults (the paper's), no DEM.
    fn default() -> Self {
        let PeakRules {
            seed,
            peaks_min,
            peaks_max,
            peak_height,
            peak_radius,
            hills,
            hill_height,
            hill_sigma,
            peak_spacing,
            clear_radius,
            max_height,
            clear_height,
            max_retries,
            mirror_x,
        } = PeakRules::default();
        TerrainConfig {
            seed,
            model: TerrainModel::Grid,
            peaks_min,
            peaks_max,
            peak_height,
            peak_radius,
            hills,
            hill_height,
            hill_sigma,
            peak_spacing,
            clear_radius,
            max_height,
            clear_height,
            max_retries,
            mirror_x,
            peaks: Vec::new(),
            dem: None,
            datum: VerticalDatum::Egm96,
            obstacles: None,
            margin: 500.0,
        }
    }
}

/// The WGS84 position of the ground point below `start`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HomeConfig {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Ground altitude above mean sea level, metres.
    pub alt_amsl: f64,
}

/// Fitness and optimizer settings (paper Table 3).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// Profile; when absent, each command's own default (`dhole plan`:
    /// flight; `dhole compare`: paper).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile: Option<Profile>,
    /// Optimizer used by `dhole plan`; when absent, the profile's own
    /// (see [`PlannerConfig::algorithm_for`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<Algorithm>,
    /// Optimizer seed.
    pub seed: u64,
    /// Population size N.
    pub population: usize,
    /// Iterations T; the evaluation budget is N * T unless `budget` is set.
    pub iterations: usize,
    /// Fitness-evaluation budget; 0 means the profile's (paper:
    /// population * iterations; flight: [`FLIGHT_BUDGET`](super::FLIGHT_BUDGET)).
    pub budget: u64,
    /// Flight profile: independent optimizer runs the budget is split
    /// into, the best of which is polished; 0 means
    /// [`FLIGHT_RESTARTS`](super::FLIGHT_RESTARTS).
    pub restarts: usize,
    /// Free control points n_c.
    pub control_points: usize,
    /// Path samples m.
    pub samples: usize,
    /// Weights of length, safety and smoothness; must sum to 1.
    pub weights: [f64; 3],
    /// Safety height above terrain and obstacle tops, metres.
    pub h_safe: f64,
    /// Highest height above the ground the curve and the mission legs may
    /// fly, metres (a legal ceiling such as 120 m); obstacles do not raise
    /// it. Absent: 120 m over a DEM ([`DEM_MAX_AGL_M`]), none on the
    /// analytic map; `inf` asks for none. See [`MissionConfig::max_agl`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_agl: Option<f64>,
    /// Least distance between adjacent control points, metres.
    pub d_min: f64,
    /// Path-length ratio L / D above which a path counts as a loop.
    pub(crate) r_max: f64,
    /// Width of the proximity band around an obstacle cylinder (Eq. 9), metres.
    pub obstacle_band: f64,
    /// IDOA chaotic-perturbation amplitude alpha0.
    pub(crate) alpha0: f64,
    /// IDOA perturbation decay lambda per iteration.
    pub(crate) lambda: f64,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig {
            profile: None,
            algorithm: None,
            seed: 1,
            population: 50,
            iterations: 250,
            budget: 0,
            restarts: 0,
            control_points: 10,
            samples: 100,
            weights: [0.3, 0.4, 0.3],
            h_safe: 10.0,
            max_agl: None,
            d_min: 5.0,
            r_max: 2.0,
            obstacle_band: 3.0,
            alpha0: 0.05,
            lambda: 0.98,
        }
    }
}

/// The height ceiling above the ground a mission over a DEM keeps unless
/// `planner.max_agl` says otherwise, metres: the EU and UK limit (the US
/// Part 107 limit, 400 ft, is 121.9 m).
pub(crate) const DEM_MAX_AGL_M: f64 = 120.0;

/// Least room between h_safe and the AGL ceiling, metres: a narrower band
/// leaves the curve no room for the waypoints' straight legs.
pub(crate) const MIN_AGL_BAND_M: f64 = 10.0;

impl MissionConfig {
    /// The ceiling above the ground, metres, if the mission has one:
    /// `planner.max_agl`, else [`DEM_MAX_AGL_M`] over a DEM, else none
    /// (the paper's map). `max_agl = inf` asks for none.
    pub fn max_agl(&self) -> Option<f64> {
        let dem = self.terrain.dem.is_some().then_some(DEM_MAX_AGL_M);
        self.planner.max_agl.or(dem).filter(|h| h.is_finite())
    }

    /// What the Gaussian generator is asked for: the map, start and goal,
    /// the `[terrain]` rules and explicit peaks.
    pub fn scenario(&self) -> Scenario {
        let t = &self.terrain;
        Scenario {
            size: [self.map.size_x, self.map.size_y],
            grid_step: self.map.grid_step,
            start: self.start,
            goal: self.goal,
            rules: t.peak_rules(),
            peaks: t.peaks.clone(),
        }
    }

    /// Straight-line distance start -> goal, metres (D of Eq. 14).
    pub fn straight_line(&self) -> f64 {
        dist(self.start, self.goal)
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
