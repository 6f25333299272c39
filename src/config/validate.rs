//! Validation of a parsed mission file: every value in range and every
//! rule between keys, with the limits a file may not pass.
//!
//! A [`MissionConfig`] that passes [`MissionConfig::validate`] plans
//! without further checks on its own values; only the rules that need the
//! terrain (start and goal below the surface) are left for later.

use super::{ConfigError, MissionConfig, Profile};
use std::path::Path;

/// Largest evaluation budget a mission file or `--budget` may ask for.
pub const MAX_BUDGET: u64 = 100_000_000;

/// Largest magnitude of any number in a mission file, metres or plain
/// (home latitude and longitude have their own ranges): a 1000 km map is
/// far beyond what the planner is for.
pub(crate) const MAX_MAGNITUDE: f64 = 1.0e6;

/// Highest planner.h_safe, metres.
pub(crate) const MAX_H_SAFE_M: f64 = 10_000.0;

/// Most terrain regenerations (`terrain.max_retries`): a few seconds of
/// draws at the paper's settings before a scenario that cannot be met is
/// reported.
pub(crate) const MAX_TERRAIN_RETRIES: usize = 100_000;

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
        if self.straight_line() <= 0.0 {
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

    /// The fence penalty the objectives add, if the file has a `[fence]`:
    /// the fence's margin plus the vehicle's chord tolerance (how far the
    /// mission's straight legs may stray from the curve), so that the legs
    /// flown keep the margin too. A fence the file cannot give is left to
    /// the file's validation to refuse.
    pub(crate) fn fence_penalty(&self) -> Option<crate::mission::fence::penalty::FencePenalty> {
        let fence = self.fence().ok().flatten()?;
        let margin = fence.margin_m + self.vehicle.chord_tolerance;
        Some(crate::mission::fence::penalty::FencePenalty::new(
            fence, margin,
        ))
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
                        centre: *centre,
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
            if !p.is_well_formed() {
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
        if let Some(h) = p.max_agl {
            let least = p.h_safe + super::MIN_AGL_BAND_M;
            if h.is_nan() || h < least {
                return Err(bad(
                    "max_agl",
                    format!(
                        "{} m leaves less than {} m above h_safe ({} m); the least is {least} m, or inf for no ceiling",
                        crate::mission::validate::show(h),
                        super::MIN_AGL_BAND_M,
                        p.h_safe
                    ),
                ));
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
}
