//! Missions in geodetic terms over a DEM: start and goal as latitude,
//! longitude and a height above the ground or above mean sea level,
//! resolved into the local map the planner works in.
//!
//! The rules, applied when a mission file names `terrain.dem`:
//! - home is the ground point below the start: the start's latitude and
//!   longitude at the DEM's height there. A `[home]` table may give
//!   another altitude (the one the autopilot will use); the plan warns
//!   when it differs from the DEM by more than [`HOME_WARN_M`], and the
//!   DEM is then shifted by the difference so that the ground under the
//!   start is home;
//! - the map is the box around start and goal in the local east-north
//!   frame at home, plus `terrain.margin` metres on every side; the
//!   planning area in it is the strip within `terrain.margin` of the
//!   start-goal segment ([`Strip`]), and every point of the
//!   strip must have DEM data. The grid, the map projection and the tiles
//!   read cover the strip only, so their cost follows the route's length
//!   (the box of a diagonal route grows with its square); beyond the
//!   strip the grid reads a wall of [`STRIP_WALL_M`] the path keeps out of;
//! - the optimizer's grid step is a quarter of the DEM's north-south
//!   sample spacing (23 m for 3" data, 8 m for 1");
//! - control points and samples grow with the horizontal start-goal
//!   distance D: at least D / [`CONTROL_POINT_SPACING_M`](crate::terrain::strip::CONTROL_POINT_SPACING_M) free control
//!   points (a 5 km mission gets 17) and D / [`SAMPLE_SPACING_M`](crate::terrain::strip::SAMPLE_SPACING_M) path
//!   samples, never fewer than the planner section asks for
//!   ([`route_resolution`]);
//! - the altitude bounds span the map's lowest ground to its highest
//!   plus [`HEADROOM_M`], and always include start and goal.

use super::{ConfigError, HomeConfig, MapConfig, MissionConfig};
use crate::frames::{Geodetic, LocalFrame};
use crate::terrain::dem::ground::{resolve, DemGround};
use crate::terrain::dem::record::DemRecord;
use crate::terrain::dem::{tiles, Dem};
use crate::terrain::obstacle_file;
use crate::terrain::source::DemWorld;
use crate::terrain::strip::{route_resolution, strip_half_width, Strip, STRIP_WALL_M};
use crate::terrain::Grid;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A home altitude this far from the DEM under the start draws a warning, metres.
pub(crate) const HOME_WARN_M: f64 = 3.0;
/// Room above the map's highest ground for the altitude bound, metres.
pub(crate) const HEADROOM_M: f64 = 300.0;

/// A start or goal: local map coordinates, or a geodetic position.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub(crate) enum PointSpec {
    /// [x, y, z] in metres in the map frame (x east, y north, z up).
    Local([f64; 3]),
    /// Latitude, longitude and a height (needs `terrain.dem`).
    Geo(GeoPoint),
}

impl<'de> Deserialize<'de> for PointSpec {
    /// An array of three numbers, or a table with `lat`, `lon` and `agl` or
    /// `amsl`; anything else is refused with what was found and what is
    /// expected.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = PointSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("[x, y, z] in metres or { lat, lon, agl } / { lat, lon, amsl }")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                seq: A,
            ) -> Result<PointSpec, A::Error> {
                let p = <[f64; 3]>::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))?;
                Ok(PointSpec::Local(p))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                map: A,
            ) -> Result<PointSpec, A::Error> {
                let g = GeoPoint::deserialize(serde::de::value::MapAccessDeserializer::new(map))?;
                Ok(PointSpec::Geo(g))
            }
        }
        d.deserialize_any(Visit)
    }
}

impl Default for PointSpec {
    fn default() -> Self {
        PointSpec::Local([0.0; 3])
    }
}

/// A geodetic start or goal: exactly one of `agl` and `amsl`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GeoPoint {
    /// Latitude, degrees (WGS84).
    pub lat: f64,
    /// Longitude, degrees (WGS84).
    pub lon: f64,
    /// Height above the ground (the DEM), metres.
    pub agl: Option<f64>,
    /// Altitude above mean sea level, metres.
    pub amsl: Option<f64>,
}

/// A mission resolved over its DEM.
#[derive(Debug)]
pub struct GeoMission {
    /// The DEM in the map frame and the obstacles.
    pub world: DemWorld,
    /// The optimizer's grid of the ground.
    pub grid: Grid,
    /// Grid spacing, metres.
    pub grid_step: f64,
    /// The DEM file as opened.
    pub(crate) dem_file: PathBuf,
    /// The obstacle file as opened.
    pub(crate) obstacle_file: Option<PathBuf>,
    /// The tiles read when `dem_file` is a tile folder (south-west
    /// corners, whole degrees); empty for a single file.
    pub tiles: Vec<[i32; 2]>,
    /// Home (WGS84, AMSL altitude).
    pub home: HomeConfig,
    /// What the user should know (home altitude differing from the DEM).
    pub warnings: Vec<String>,
}

impl GeoMission {
    /// How plan.json records this ground: the DEM and obstacle files
    /// (absolute when they can be made so), datum, home, shift, strip and
    /// tiles, from which `dhole check` and `dhole export` rebuild it.
    pub fn record(&self) -> DemRecord {
        let abs = |p: &PathBuf| std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
        let ground = &self.world.ground;
        let hm = ground.home_map();
        DemRecord {
            file: abs(&self.dem_file),
            datum: ground.datum(),
            home: [self.home.lat, self.home.lon, self.home.alt_amsl],
            home_map: [hm[0], hm[1]],
            shift_m: ground.shift(),
            obstacle_file: self.obstacle_file.as_ref().map(abs),
            obstacles: self.world.obstacles.clone(),
            area: Some(ground.area()),
            tiles: self.tiles.clone(),
        }
    }
}

/// Resolve `start_at` / `goal_at` into `start` / `goal`; for a mission
/// over a DEM, also the map, home, bounds and scaled planner settings,
/// recorded in `cfg.geo`. `file` is the mission file (DEM and obstacle
/// paths are relative to it).
pub(crate) fn resolve_mission(cfg: &mut MissionConfig, file: &Path) -> Result<(), ConfigError> {
    let bad = |key: &str, reason: String| ConfigError::Invalid {
        file: file.to_path_buf(),
        key: key.to_string(),
        reason,
    };
    let Some(dem_name) = cfg.terrain.dem.clone() else {
        for (key, spec, out) in [
            ("start", cfg.start_at, &mut cfg.start),
            ("goal", cfg.goal_at, &mut cfg.goal),
        ] {
            match spec {
                PointSpec::Local(p) => *out = p,
                PointSpec::Geo(_) => {
                    return Err(bad(
                        key,
                        "a { lat, lon, ... } position needs a DEM: set terrain.dem".into(),
                    ))
                }
            }
        }
        if cfg.terrain.obstacles.is_some() {
            return Err(bad(
                "terrain.obstacles",
                "an obstacle file is placed on a DEM: set terrain.dem".into(),
            ));
        }
        return Ok(());
    };
    if !cfg.terrain.peaks.is_empty() {
        return Err(bad(
            "terrain.peaks",
            "give either terrain.dem or terrain.peaks, not both".into(),
        ));
    }
    let geo = |key: &str, spec: PointSpec| -> Result<GeoPoint, ConfigError> {
        let PointSpec::Geo(g) = spec else {
            return Err(bad(
                key,
                "over a DEM, give { lat, lon, agl } or { lat, lon, amsl }".into(),
            ));
        };
        if !(g.lat.is_finite() && (-90.0..=90.0).contains(&g.lat)) {
            return Err(bad(key, format!("lat must be in [-90, 90], got {}", g.lat)));
        }
        if !(g.lon.is_finite() && (-180.0..=180.0).contains(&g.lon)) {
            return Err(bad(
                key,
                format!("lon must be in [-180, 180], got {}", g.lon),
            ));
        }
        match (g.agl, g.amsl) {
            (Some(h), None) | (None, Some(h)) if h.is_finite() => Ok(g),
            (Some(_), Some(_)) => Err(bad(key, "give agl or amsl, not both".into())),
            (None, None) => Err(bad(key, "needs agl or amsl (metres)".into())),
            _ => Err(bad(key, "the height must be a finite number".into())),
        }
    };
    let d = MapConfig::default();
    let m = &cfg.map;
    if [m.size_x, m.size_y, m.z_min, m.z_max, m.grid_step]
        != [d.size_x, d.size_y, d.z_min, d.z_max, d.grid_step]
    {
        return Err(bad(
            "map",
            "over a DEM the map is the start-goal box plus terrain.margin, and its bounds and grid follow from the DEM: leave [map] out".into(),
        ));
    }
    let start = geo("start", cfg.start_at)?;
    let goal = geo("goal", cfg.goal_at)?;
    let t = &cfg.terrain;
    if !(t.margin.is_finite() && t.margin > 0.0) {
        return Err(bad(
            "terrain.margin",
            format!("must be > 0 metres, got {}", t.margin),
        ));
    }
    let dem_file = resolve(file, &dem_name);
    let (dem, tiles) = if dem_file.is_dir() {
        // The tiles under the strip, found from the start's position (the
        // ground's height there, not yet known, moves the strip by
        // millimetres per kilometre, well inside the tiles' slack).
        let at = Geodetic {
            lat_deg: start.lat,
            lon_deg: start.lon,
            height_m: 0.0,
        };
        let frame = LocalFrame::new(at).map_err(|e| bad("start", e.to_string()))?;
        let g = frame.to_enu(Geodetic {
            lat_deg: goal.lat,
            lon_deg: goal.lon,
            height_m: 0.0,
        });
        let home_xy = [
            -(g.east.min(0.0) - t.margin),
            -(g.north.min(0.0) - t.margin),
        ];
        let goal_xy = [home_xy[0] + g.east, home_xy[1] + g.north];
        let half = strip_half_width(g.east.hypot(g.north), t.margin);
        let need = tiles::needed_tiles(at, home_xy, &Strip::around(home_xy, goal_xy, half));
        let dem = tiles::read(&dem_file, &need).map_err(|e| bad("terrain.dem", e.to_string()))?;
        (dem, need)
    } else {
        let dem = Dem::load(&dem_file).map_err(|e| bad("terrain.dem", e.to_string()))?;
        (dem, Vec::new())
    };
    let dem = dem.with_datum(t.datum);
    let ground_at = |key: &str, g: &GeoPoint| {
        dem.height(g.lat, g.lon)
            .map_err(|e| bad(key, format!("{}: {e}", dem_file.display())))
    };
    let start_dem = ground_at("start", &start)?;
    ground_at("goal", &goal)?;

    let mut warnings = Vec::new();
    let home = match cfg.home {
        None => HomeConfig {
            lat: start.lat,
            lon: start.lon,
            alt_amsl: start_dem,
        },
        Some(h) => {
            let frame = LocalFrame::new(Geodetic {
                lat_deg: start.lat,
                lon_deg: start.lon,
                height_m: start_dem,
            })
            .map_err(|e| bad("start", e.to_string()))?;
            let e = frame.to_enu(Geodetic {
                lat_deg: h.lat,
                lon_deg: h.lon,
                height_m: start_dem,
            });
            if e.east.hypot(e.north) > 1.0 {
                return Err(bad(
                    "home",
                    format!(
                        "home is the ground point below the start, but it is {:.1} m away from it",
                        e.east.hypot(e.north)
                    ),
                ));
            }
            if (h.alt_amsl - start_dem).abs() > HOME_WARN_M {
                warnings.push(format!(
                    "{}: home.alt_amsl {:.1} m differs from the DEM under the start ({:.1} m) by {:.1} m; the ground is taken as home's altitude there, and AMSL altitudes in the mission shift with it",
                    file.display(),
                    h.alt_amsl,
                    start_dem,
                    h.alt_amsl - start_dem
                ));
            }
            h
        }
    };
    let shift = home.alt_amsl - start_dem;
    let home_geo = Geodetic {
        lat_deg: home.lat,
        lon_deg: home.lon,
        height_m: home.alt_amsl,
    };
    let frame = LocalFrame::new(home_geo).map_err(|e| bad("home", e.to_string()))?;
    let g_enu = frame.to_enu(Geodetic {
        lat_deg: goal.lat,
        lon_deg: goal.lon,
        height_m: home.alt_amsl,
    });
    let m = t.margin;
    let lo = [g_enu.east.min(0.0) - m, g_enu.north.min(0.0) - m];
    let size = [g_enu.east.abs() + 2.0 * m, g_enu.north.abs() + 2.0 * m];
    let home_xy = [-lo[0], -lo[1]];
    let goal_xy = [g_enu.east - lo[0], g_enu.north - lo[1]];
    let dem_step_m = dem.lattice().dlat.abs() * 111_320.0;
    let half = strip_half_width((goal_xy[0] - home_xy[0]).hypot(goal_xy[1] - home_xy[1]), m);
    let strip = Strip::around(home_xy, goal_xy, half);
    let needed = Strip::around(home_xy, goal_xy, m);
    let ground = DemGround::over(dem, t.datum, home_geo, home_xy, shift, size, strip)
        .map_err(|e| bad("home", e.to_string()))?;
    let grid_step = (dem_step_m / 4.0).max(1.0);
    let grid = ground
        .strip_grid(&strip, &needed, grid_step, STRIP_WALL_M)
        .map_err(|e| {
            bad(
                "terrain.margin",
                format!(
                    "the ground within {m:.0} m of the start-goal line leaves the DEM {}: {e}",
                    dem_file.display()
                ),
            )
        })?;
    let z_of = |key: &str, g: &GeoPoint, xy: [f64; 2]| -> Result<f64, ConfigError> {
        let ground_z = ground
            .ground(xy[0], xy[1])
            .map_err(|e| bad(key, e.to_string()))?;
        match (g.agl, g.amsl) {
            (Some(agl), _) => Ok(ground_z + agl),
            (_, Some(amsl)) => ground
                .z_of_amsl(xy[0], xy[1], amsl)
                .ok_or_else(|| bad(key, "outside the map".into())),
            _ => Err(bad(key, "needs agl or amsl".into())),
        }
    };
    let start_z = z_of("start", &start, home_xy)?;
    let goal_z = z_of("goal", &goal, goal_xy)?;

    let obstacle_file = t.obstacles.as_ref().map(|o| resolve(file, o));
    let obstacles = match &obstacle_file {
        None => Vec::new(),
        Some(path) => {
            let geo =
                obstacle_file::read(path).map_err(|e| bad("terrain.obstacles", e.to_string()))?;
            let extent = ground.dem().extent();
            for (k, o) in geo.iter().enumerate() {
                if obstacle_file::looks_swapped(o, extent) {
                    warnings.push(format!(
                        "{}: feature {k} ({:?}) lies outside the DEM, but would lie on it with latitude and longitude swapped: GeoJSON positions are [lon, lat]",
                        path.display(),
                        o.name
                    ));
                }
            }
            let to_map = |lat: f64, lon: f64| {
                let h = ground.dem().height(lat, lon).unwrap_or(home.alt_amsl) + shift;
                let p = ground.map_point(Geodetic {
                    lat_deg: lat,
                    lon_deg: lon,
                    height_m: h,
                });
                [p[0], p[1]]
            };
            // Beyond the strip's projection lattice, the exact transform
            // (an obstacle reaching out of the strip is topped over its
            // whole footprint).
            let ground_h = |x: f64, y: f64| {
                ground
                    .ground(x, y)
                    .or_else(|_| ground.ground_exact(x, y))
                    .map_err(|e| e.to_string())
            };
            // Features wholly outside the strip are skipped like those
            // outside the map.
            let (geo, off_strip): (Vec<_>, Vec<_>) = geo
                .into_iter()
                .partition(|o| obstacle_file::reaches_strip(o, &to_map, &strip));
            let off_strip = off_strip.len();
            let amsl = |x: f64, y: f64, h: f64| ground.z_of_amsl(x, y, h).unwrap_or(h);
            let (kept, skipped) =
                obstacle_file::to_map(path, &geo, &to_map, &ground_h, &amsl, 1.0, [[0.0; 2], size])
                    .map_err(|e| bad("terrain.obstacles", e.to_string()))?;
            let skipped = skipped + off_strip;
            if skipped > 0 {
                warnings.push(format!(
                    "{}: skipped {skipped} of {} obstacles wholly outside the planning area (within {half:.0} m of the start-goal line, {:.0} m long); kept {}",
                    path.display(),
                    geo.len() + off_strip,
                    strip.size[0],
                    kept.len()
                ));
            }
            kept
        }
    };

    // Bounds and scaled settings.
    let [zmin, zmax] = grid.range();
    let distance = (goal_xy[0] - home_xy[0]).hypot(goal_xy[1] - home_xy[1]);
    cfg.map.size_x = size[0];
    cfg.map.size_y = size[1];
    cfg.map.grid_step = grid_step;
    cfg.map.z_min = zmin.min(start_z).min(goal_z) - 1.0;
    cfg.map.z_max = (zmax + HEADROOM_M).max(start_z + 1.0).max(goal_z + 1.0);
    cfg.start = [home_xy[0], home_xy[1], start_z];
    cfg.goal = [goal_xy[0], goal_xy[1], goal_z];
    cfg.home = Some(home);
    let p = &mut cfg.planner;
    let r = route_resolution(distance, p.control_points, p.samples);
    p.control_points = r.control_points;
    p.samples = r.samples;
    cfg.geo = Some(Arc::new(GeoMission {
        world: DemWorld::new(ground, obstacles),
        grid,
        grid_step,
        dem_file,
        obstacle_file,
        tiles,
        home,
        warnings,
    }));
    Ok(())
}
