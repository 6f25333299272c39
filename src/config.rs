//! The mission file (TOML): every scenario and algorithm setting, with the
//! paper's values (Table 3) as defaults, validated into a checked
//! configuration before any work starts.
//!
//! Errors name the file, the key (as a dotted path) and the reason, so a user
//! can fix a broken file without reading the source.

use crate::terrain::dem::VerticalDatum;
use crate::terrain::geo_mission::PointSpec;
use crate::terrain::Peak;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A mission file could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read at all.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The mission file.
        file: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed, or a key is unknown or has the wrong type.
    #[error("{file}: {location}{reason}")]
    Parse {
        /// The mission file.
        file: PathBuf,
        /// `line L, column C: key `k`: `, each part when known.
        location: String,
        /// Dotted key path (`planner.population`), empty for the top level.
        key: String,
        /// What is wrong.
        reason: String,
    },
    /// The values parse but make no sense together.
    #[error("{file}: key `{key}`: {reason}")]
    Invalid {
        /// The mission file.
        file: PathBuf,
        /// Dotted key path.
        key: String,
        /// What is wrong.
        reason: String,
    },
}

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
    pub start_at: PointSpec,
    /// Goal as the file gives it (as `start`).
    #[serde(rename = "goal")]
    pub goal_at: PointSpec,
    /// Local start point [x, y, z] in metres (x east, y north, z up above
    /// the map datum), resolved from `start_at`.
    #[serde(skip)]
    pub start: [f64; 3],
    /// Local goal point [x, y, z] in metres, resolved from `goal_at`.
    #[serde(skip)]
    pub goal: [f64; 3],
    /// The DEM world of a mission over a DEM (resolved on loading).
    #[serde(skip)]
    pub geo: Option<std::sync::Arc<crate::terrain::geo_mission::GeoMission>>,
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
pub enum TerrainModel {
    /// Bilinear interpolation of Eq. 1 sampled on a grid (the paper's "interpolation").
    Grid,
    /// Eq. 1 evaluated exactly.
    Analytic,
}

/// Terrain generation rules (paper Eq. 1 and the reading notes).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TerrainConfig {
    /// Seed of the terrain generator.
    pub seed: u64,
    /// Surface the optimizer uses.
    pub model: TerrainModel,
    /// Fewest main peaks.
    pub peaks_min: usize,
    /// Most main peaks.
    pub peaks_max: usize,
    /// Main-peak height range [min, max], metres.
    pub peak_height: [f64; 2],
    /// Main-peak radius range [min, max], metres.
    pub peak_radius: [f64; 2],
    /// Number of small hills.
    pub hills: usize,
    /// Hill height range, metres.
    pub hill_height: [f64; 2],
    /// Hill sigma_x / sigma_y range, metres.
    pub hill_sigma: [f64; 2],
    /// Least horizontal distance between main-peak centres, metres.
    pub peak_spacing: f64,
    /// Least horizontal distance of any peak centre from start and goal, metres.
    pub clear_radius: f64,
    /// Highest the summed surface may be anywhere, metres (else regenerate).
    pub max_height: f64,
    /// Highest the surface may be under start and goal, metres (else regenerate).
    pub clear_height: f64,
    /// Regenerations allowed before giving up with an error.
    pub max_retries: usize,
    /// Mirror the generated terrain east-west (x -> size_x - x). With start
    /// and goal mirrored too, this is the same scenario seen in a mirror:
    /// an optimizer without a bias towards the origin scores the same on
    /// both (see missions/paper-mirrored.toml).
    pub mirror_x: bool,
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

impl Default for TerrainConfig {
    fn default() -> Self {
        TerrainConfig {
            seed: 1,
            model: TerrainModel::Grid,
            peaks_min: 5,
            peaks_max: 8,
            peak_height: [30.0, 60.0],
            peak_radius: [8.0, 15.0],
            hills: 3,
            hill_height: [10.0, 25.0],
            hill_sigma: [6.0, 11.0],
            peak_spacing: 25.0,
            clear_radius: 20.0,
            max_height: 60.0,
            clear_height: 1.0,
            max_retries: 1000,
            mirror_x: false,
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

/// What the planner optimises, and how long.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Built for flying: an objective along the whole curve's arc length,
    /// decision variables in the start–goal frame, a converged budget, a
    /// local polish and a final lift to full clearance (`dhole plan`'s
    /// default).
    Flight,
    /// The paper's method exactly: fitness at u-uniform samples, absolute
    /// control points, N x T evaluations (`dhole compare`'s default).
    Paper,
}

impl Profile {
    /// Lower-case name as used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Profile::Flight => "flight",
            Profile::Paper => "paper",
        }
    }
}

/// Largest evaluation budget a mission file or `--budget` may ask for.
pub const MAX_BUDGET: u64 = 100_000_000;

/// The flight profile's default optimizer.
pub const FLIGHT_ALGORITHM: Algorithm = Algorithm::Pso;
/// Evaluations the flight profile's optimizer gets when `planner.budget`
/// is 0 (see docs/planner.md for the measurement that chose it).
pub const FLIGHT_BUDGET: u64 = 20_000;
/// Independent optimizer runs of the flight profile (see
/// [`PlannerConfig::restarts`]).
pub const FLIGHT_RESTARTS: usize = 2;
/// Evaluations of the flight profile's local polish after the optimizer.
pub const FLIGHT_POLISH: u64 = 4_000;

/// Optimizer choice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Improved Dhole Optimization Algorithm (the paper's method).
    Idoa,
    /// The original Dhole Optimization Algorithm.
    Doa,
    /// Real-coded genetic algorithm (baseline).
    Ga,
    /// ACO_R, ant colony optimisation for continuous domains (baseline).
    Aco,
    /// Particle swarm optimisation (baseline).
    Pso,
}

impl Algorithm {
    /// Lower-case name as used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Idoa => "idoa",
            Algorithm::Doa => "doa",
            Algorithm::Ga => "ga",
            Algorithm::Aco => "aco",
            Algorithm::Pso => "pso",
        }
    }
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
    /// population * iterations; flight: [`FLIGHT_BUDGET`]).
    pub budget: u64,
    /// Flight profile: independent optimizer runs the budget is split
    /// into, the best of which is polished; 0 means [`FLIGHT_RESTARTS`].
    pub restarts: usize,
    /// Free control points n_c.
    pub control_points: usize,
    /// Path samples m.
    pub samples: usize,
    /// Weights of length, safety and smoothness; must sum to 1.
    pub weights: [f64; 3],
    /// Safety height above terrain and obstacle tops, metres.
    pub h_safe: f64,
    /// Least distance between adjacent control points, metres.
    pub d_min: f64,
    /// Path-length ratio L / D above which a path counts as a loop.
    pub r_max: f64,
    /// Width of the proximity band around an obstacle cylinder (Eq. 9), metres.
    pub obstacle_band: f64,
    /// IDOA chaotic-perturbation amplitude alpha0.
    pub alpha0: f64,
    /// IDOA perturbation decay lambda per iteration.
    pub lambda: f64,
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
            d_min: 5.0,
            r_max: 2.0,
            obstacle_band: 3.0,
            alpha0: 0.05,
            lambda: 0.98,
        }
    }
}

impl PlannerConfig {
    /// The optimizer under `profile`: `algorithm` when set, else the
    /// profile's default (paper: IDOA, the paper's method; flight: the
    /// algorithm that planned best in the flight-profile experiment,
    /// docs/planner.md).
    pub fn algorithm_for(&self, profile: Profile) -> Algorithm {
        self.algorithm.unwrap_or(match profile {
            Profile::Paper => Algorithm::Idoa,
            Profile::Flight => FLIGHT_ALGORITHM,
        })
    }

    /// The evaluation budget of the optimizer under `profile`: `budget`
    /// when set, else the profile's default (paper: N x T).
    pub fn budget_for(&self, profile: Profile) -> u64 {
        match profile {
            Profile::Paper => self.budget(),
            Profile::Flight if self.budget > 0 => self.budget,
            Profile::Flight => FLIGHT_BUDGET,
        }
    }

    /// Independent optimizer runs under the flight profile.
    pub fn restarts(&self) -> usize {
        if self.restarts > 0 {
            self.restarts
        } else {
            FLIGHT_RESTARTS
        }
    }

    /// The evaluation budget every algorithm gets under the paper profile.
    pub fn budget(&self) -> u64 {
        if self.budget > 0 {
            self.budget
        } else {
            (self.population * self.iterations) as u64
        }
    }
}

/// Largest magnitude of any number in a mission file, metres or plain
/// (home latitude and longitude have their own ranges): a 1000 km map is
/// far beyond what the planner is for.
pub const MAX_MAGNITUDE: f64 = 1.0e6;

/// Highest planner.h_safe, metres.
pub const MAX_H_SAFE_M: f64 = 10_000.0;

/// Most terrain regenerations (`terrain.max_retries`): a few seconds of
/// draws at the paper's settings before a scenario that cannot be met is
/// reported.
pub const MAX_TERRAIN_RETRIES: usize = 100_000;

/// Largest mission file read, bytes. A real one is a few kilobytes;
/// anything bigger is refused before it is read into memory.
pub const MAX_FILE_BYTES: u64 = 1024 * 1024;

/// Read and validate a mission file. A leading UTF-8 byte-order mark (as
/// Windows Notepad writes) is dropped; text that is not UTF-8 is refused
/// with the line and column of the first bad byte.
pub fn load(path: &Path) -> Result<MissionConfig, ConfigError> {
    use std::io::Read;
    let io = |source| ConfigError::Io {
        file: path.to_path_buf(),
        source,
    };
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .map_err(io)?
        .take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {MAX_FILE_BYTES} bytes, not a mission file"),
        )));
    }
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        // The valid prefix is text, so the position can be counted in it.
        let valid = std::str::from_utf8(&bytes[..e.valid_up_to()]).unwrap_or("");
        let (line, col) = line_col(valid, valid.len());
        ConfigError::Parse {
            file: path.to_path_buf(),
            location: format!("line {line}, column {col}: "),
            key: String::new(),
            reason: "not UTF-8 text (save the file as UTF-8)".to_string(),
        }
    })?;
    parse(text, path)
}

/// Parse and validate mission-file text; `file` is used in messages only.
pub fn parse(text: &str, file: &Path) -> Result<MissionConfig, ConfigError> {
    check_shapes(text, file)?;
    let de = toml::Deserializer::new(text);
    let mut cfg: MissionConfig = serde_path_to_error::deserialize(de).map_err(|e| {
        let key = match e.path().to_string() {
            k if k == "." => String::new(),
            k => k,
        };
        let inner = e.into_inner();
        let mut location = inner
            .span()
            .map(|s| {
                let (line, col) = line_col(text, s.start);
                format!("line {line}, column {col}: ")
            })
            .unwrap_or_default();
        if !key.is_empty() {
            location.push_str(&format!("key `{key}`: "));
        }
        ConfigError::Parse {
            file: file.to_path_buf(),
            location,
            key,
            reason: inner.message().trim().to_string(),
        }
    })?;
    crate::terrain::geo_mission::resolve_mission(&mut cfg, file)?;
    cfg.validate(file)?;
    Ok(cfg)
}

/// Fixed-length arrays of the mission file, with their lengths: serde
/// would read the first N values of a longer array and drop the rest.
const ARRAY_KEYS: [(&str, usize); 7] = [
    ("start", 3),
    ("goal", 3),
    ("planner.weights", 3),
    ("terrain.peak_height", 2),
    ("terrain.peak_radius", 2),
    ("terrain.hill_height", 2),
    ("terrain.hill_sigma", 2),
];

/// Sections that must be tables: serde would read `home = [lat, lon, alt]`
/// as a struct by position, which is not a documented form.
const TABLE_KEYS: [&str; 5] = ["home", "map", "terrain", "planner", "vehicle"];

/// Refuse arrays of the wrong length and sections written as arrays,
/// before serde reads the file. Syntax errors are left to serde, which
/// gives their line and column.
fn check_shapes(text: &str, file: &Path) -> Result<(), ConfigError> {
    let Ok(doc) = text.parse::<toml::Table>() else {
        return Ok(());
    };
    let bad = |key: &str, reason: String| ConfigError::Invalid {
        file: file.to_path_buf(),
        key: key.to_string(),
        reason,
    };
    let lookup = |key: &str| {
        let mut parts = key.split('.');
        let first = doc.get(parts.next()?)?;
        parts.try_fold(first, |v, k| v.as_table()?.get(k))
    };
    for key in TABLE_KEYS {
        if let Some(v) = doc.get(key) {
            if !v.is_table() {
                return Err(bad(
                    key,
                    format!(
                        "must be a [{key}] section (a table of named keys), found {}",
                        v.type_str()
                    ),
                ));
            }
        }
    }
    for (key, len) in ARRAY_KEYS {
        if let Some(toml::Value::Array(a)) = lookup(key) {
            if a.len() != len {
                return Err(bad(
                    key,
                    format!("must have exactly {len} values, found {}", a.len()),
                ));
            }
        }
    }
    Ok(())
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

impl MissionConfig {
    /// Check every value and every cross-key rule; terrain-dependent rules
    /// (start/goal below the surface) are checked once the terrain exists.
    pub fn validate(&self, file: &Path) -> Result<(), ConfigError> {
        let bad = |key: &str, reason: String| ConfigError::Invalid {
            file: file.to_path_buf(),
            key: key.to_string(),
            reason,
        };
        for (key, v) in self.floats() {
            if !v.is_finite() {
                return Err(bad(key, format!("must be a finite number, got {v}")));
            }
            if v.abs() > MAX_MAGNITUDE {
                return Err(bad(
                    key,
                    format!(
                        "{} is beyond ±{MAX_MAGNITUDE:e}, the largest number any key takes",
                        crate::mission::validate::show(v)
                    ),
                ));
            }
        }
        if self.planner.h_safe > MAX_H_SAFE_M {
            return Err(bad(
                "planner.h_safe",
                format!(
                    "{} m is above {MAX_H_SAFE_M} m",
                    crate::mission::validate::show(self.planner.h_safe)
                ),
            ));
        }
        let m = &self.map;
        for (key, v) in [
            ("map.size_x", m.size_x),
            ("map.size_y", m.size_y),
            ("map.grid_step", m.grid_step),
        ] {
            if v <= 0.0 {
                return Err(bad(key, format!("must be > 0, got {v}")));
            }
        }
        if m.z_max <= m.z_min {
            return Err(bad(
                "map.z_max",
                format!("must be above map.z_min ({}), got {}", m.z_min, m.z_max),
            ));
        }
        let cells = (m.size_x / m.grid_step).ceil() * (m.size_y / m.grid_step).ceil();
        if cells > 4.0e7 {
            return Err(bad(
                "map.grid_step",
                format!("gives {cells:.0} grid cells; at most 4e7 (use a coarser step)"),
            ));
        }
        for (key, p) in [("start", self.start), ("goal", self.goal)] {
            if p[0] < 0.0 || p[0] > m.size_x || p[1] < 0.0 || p[1] > m.size_y {
                return Err(bad(
                    key,
                    format!(
                        "({}, {}) is outside the map [0, {}] x [0, {}]",
                        p[0], p[1], m.size_x, m.size_y
                    ),
                ));
            }
            if p[2] < m.z_min || p[2] > m.z_max {
                return Err(bad(
                    key,
                    format!(
                        "altitude {} is outside [map.z_min, map.z_max] = [{}, {}]",
                        p[2], m.z_min, m.z_max
                    ),
                ));
            }
        }
        if dist(self.start, self.goal) <= 0.0 {
            return Err(bad("goal", "must differ from start".into()));
        }
        self.validate_terrain(file)?;
        self.validate_planner(file)?;
        self.vehicle
            .validate()
            .map_err(|e| bad(&format!("vehicle.{}", e.key), e.reason))?;
        self.validate_fence(file)?;
        if let Some(h) = &self.home {
            if !(-90.0..=90.0).contains(&h.lat) {
                return Err(bad(
                    "home.lat",
                    format!("must be in [-90, 90] degrees, got {}", h.lat),
                ));
            }
            if !(-180.0..=180.0).contains(&h.lon) {
                return Err(bad(
                    "home.lon",
                    format!("must be in [-180, 180] degrees, got {}", h.lon),
                ));
            }
        }
        Ok(())
    }

    /// The fence of the mission, checked, with start, goal and the rally
    /// points held to it; `None` without a `[fence]` table.
    pub fn fence(
        &self,
    ) -> Result<Option<crate::mission::fence::Fence>, crate::mission::fence::FenceError> {
        use crate::mission::fence;
        let Some(f) = &self.fence else {
            fence::rally_points(&self.rally, None)?;
            return Ok(None);
        };
        let mut fence = f.fence(
            [self.map.size_x, self.map.size_y],
            self.vehicle.max_alt_above_home,
        )?;
        // The obstacle file's no-fly zones are exclusion zones too: the
        // autopilot's fence is a full vertical column, as they are.
        if let Some(geo) = &self.geo {
            use crate::terrain::obstacles::{Footprint, Top};
            for o in &geo.world.obstacles {
                if o.top != Top::NoFly {
                    continue;
                }
                let shape = match &o.footprint {
                    Footprint::Polygon(v) => fence::Shape::Polygon(v.clone()),
                    Footprint::Circle { centre, radius } => fence::Shape::Circle {
                        center: *centre,
                        radius: *radius,
                    },
                };
                fence.exclusion.push(fence::Zone {
                    name: o.name.clone(),
                    shape,
                });
            }
        }
        fence::check_point(&fence, "start", self.start)?;
        fence::check_point(&fence, "goal", self.goal)?;
        fence::rally_points(&self.rally, Some(&fence))?;
        Ok(Some(fence))
    }

    fn validate_fence(&self, file: &Path) -> Result<(), ConfigError> {
        self.fence().map(|_| ()).map_err(|e| ConfigError::Invalid {
            file: file.to_path_buf(),
            key: e.key,
            reason: e.reason,
        })
    }

    fn validate_terrain(&self, file: &Path) -> Result<(), ConfigError> {
        let bad = |key: &str, reason: String| ConfigError::Invalid {
            file: file.to_path_buf(),
            key: format!("terrain.{key}"),
            reason,
        };
        let t = &self.terrain;
        if t.peaks_min > t.peaks_max {
            return Err(bad(
                "peaks_min",
                format!(
                    "{} is above terrain.peaks_max ({})",
                    t.peaks_min, t.peaks_max
                ),
            ));
        }
        if t.peaks_max > 1000 || t.hills > 1000 {
            return Err(bad("peaks_max", "at most 1000 peaks and 1000 hills".into()));
        }
        for (key, r) in [
            ("peak_height", t.peak_height),
            ("peak_radius", t.peak_radius),
            ("hill_height", t.hill_height),
            ("hill_sigma", t.hill_sigma),
        ] {
            if r[0] > r[1] {
                return Err(bad(
                    key,
                    format!("range [{}, {}] has min above max", r[0], r[1]),
                ));
            }
            if r[0] < 0.0 || (key.ends_with("radius") || key.ends_with("sigma")) && r[0] <= 0.0 {
                return Err(bad(
                    key,
                    format!("must be positive, got [{}, {}]", r[0], r[1]),
                ));
            }
        }
        for (key, v) in [
            ("peak_spacing", t.peak_spacing),
            ("clear_radius", t.clear_radius),
            ("max_height", t.max_height),
        ] {
            if v < 0.0 {
                return Err(bad(key, format!("must be >= 0, got {v}")));
            }
        }
        for (k, p) in t.peaks.iter().enumerate() {
            let ok = [p.x, p.y, p.height, p.sigma_x, p.sigma_y]
                .iter()
                .all(|v| v.is_finite())
                && p.sigma_x > 0.0
                && p.sigma_y > 0.0;
            if !ok {
                return Err(bad(
                    &format!("peaks[{k}]"),
                    format!(
                        "x, y and height must be finite and sigma_x, sigma_y > 0, got {:?}",
                        p
                    ),
                ));
            }
        }
        if t.max_retries == 0 || t.max_retries > MAX_TERRAIN_RETRIES {
            return Err(bad(
                "max_retries",
                format!(
                    "must be in 1..={MAX_TERRAIN_RETRIES}, got {}",
                    t.max_retries
                ),
            ));
        }
        Ok(())
    }

    fn validate_planner(&self, file: &Path) -> Result<(), ConfigError> {
        let bad = |key: &str, reason: String| ConfigError::Invalid {
            file: file.to_path_buf(),
            key: format!("planner.{key}"),
            reason,
        };
        let p = &self.planner;
        if p.population < 2 {
            return Err(bad(
                "population",
                format!("must be at least 2, got {}", p.population),
            ));
        }
        if p.iterations == 0 {
            return Err(bad("iterations", "must be at least 1".into()));
        }
        if p.budget() < p.population as u64 {
            return Err(bad(
                "budget",
                format!("{} is below one population ({})", p.budget(), p.population),
            ));
        }
        if p.budget() > MAX_BUDGET {
            return Err(bad(
                "budget",
                format!("{} evaluations is more than {MAX_BUDGET}", p.budget()),
            ));
        }
        if p.restarts > 100 {
            return Err(bad(
                "restarts",
                format!("must be in 0..=100, got {}", p.restarts),
            ));
        }
        if p.budget_for(Profile::Flight) / (p.restarts() as u64) < p.population as u64 {
            return Err(bad(
                "restarts",
                format!(
                    "{} runs leave less than one population ({}) of the budget each",
                    p.restarts(),
                    p.population
                ),
            ));
        }
        if p.control_points < 2 || p.control_points > 100 {
            return Err(bad(
                "control_points",
                format!("must be in 2..=100, got {}", p.control_points),
            ));
        }
        if p.samples < 3 || p.samples > 100_000 {
            return Err(bad(
                "samples",
                format!("must be in 3..=100000, got {}", p.samples),
            ));
        }
        if p.weights.iter().any(|w| *w < 0.0) {
            return Err(bad(
                "weights",
                format!("must be non-negative, got {:?}", p.weights),
            ));
        }
        let sum: f64 = p.weights.iter().sum();
        if (sum - 1.0).abs() > 1e-9 {
            return Err(bad("weights", format!("must sum to 1, got {sum}")));
        }
        for (key, v) in [
            ("h_safe", p.h_safe),
            ("d_min", p.d_min),
            ("obstacle_band", p.obstacle_band),
            ("alpha0", p.alpha0),
        ] {
            if v < 0.0 {
                return Err(bad(key, format!("must be >= 0, got {v}")));
            }
        }
        if p.r_max <= 1.0 {
            return Err(bad("r_max", format!("must be above 1, got {}", p.r_max)));
        }
        if !(0.0..=1.0).contains(&p.lambda) || p.lambda == 0.0 {
            return Err(bad(
                "lambda",
                format!("must be in (0, 1], got {}", p.lambda),
            ));
        }
        Ok(())
    }

    fn floats(&self) -> Vec<(&'static str, f64)> {
        let (m, t, p) = (&self.map, &self.terrain, &self.planner);
        let mut v = vec![
            ("start", self.start[0]),
            ("start", self.start[1]),
            ("start", self.start[2]),
            ("goal", self.goal[0]),
            ("goal", self.goal[1]),
            ("goal", self.goal[2]),
            ("map.size_x", m.size_x),
            ("map.size_y", m.size_y),
            ("map.z_min", m.z_min),
            ("map.z_max", m.z_max),
            ("map.grid_step", m.grid_step),
            ("terrain.peak_height", t.peak_height[0]),
            ("terrain.peak_height", t.peak_height[1]),
            ("terrain.peak_radius", t.peak_radius[0]),
            ("terrain.peak_radius", t.peak_radius[1]),
            ("terrain.hill_height", t.hill_height[0]),
            ("terrain.hill_height", t.hill_height[1]),
            ("terrain.hill_sigma", t.hill_sigma[0]),
            ("terrain.hill_sigma", t.hill_sigma[1]),
            ("terrain.peak_spacing", t.peak_spacing),
            ("terrain.clear_radius", t.clear_radius),
            ("terrain.max_height", t.max_height),
            ("terrain.clear_height", t.clear_height),
            ("planner.weights", p.weights[0]),
            ("planner.weights", p.weights[1]),
            ("planner.weights", p.weights[2]),
            ("planner.h_safe", p.h_safe),
            ("planner.d_min", p.d_min),
            ("planner.r_max", p.r_max),
            ("planner.obstacle_band", p.obstacle_band),
            ("planner.alpha0", p.alpha0),
            ("planner.lambda", p.lambda),
        ];
        if let Some(h) = &self.home {
            v.extend([
                ("home.lat", h.lat),
                ("home.lon", h.lon),
                ("home.alt_amsl", h.alt_amsl),
            ]);
        }
        v
    }

    /// Straight-line distance start -> goal, metres (D of Eq. 14).
    pub fn straight_line(&self) -> f64 {
        dist(self.start, self.goal)
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
