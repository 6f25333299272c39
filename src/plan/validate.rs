//! Whether a plan.json is a plan: sizes within range, every number
//! finite, a home that would pass as a mission's, and a path that is the
//! spline through its control points. What fails here is never judged,
//! exported, rendered or sent.

use super::PlanRecord;
use crate::flight::curve;
use crate::mission::validate::{show, validate_home, ValidationError};
use std::ops::RangeInclusive;

/// Control points a plan.json may hold (the mission file's
/// `planner.control_points` range).
pub const PLAN_CONTROL_POINTS: RangeInclusive<usize> = 2..=100;

/// Path samples a plan.json may hold (the mission file's `planner.samples`
/// range).
pub const PLAN_SAMPLES: RangeInclusive<usize> = 3..=100_000;

/// How far (metres) a recorded path sample may lie from the spline through
/// the recorded control points: the file keeps full f64 precision, so any
/// real difference means the file was edited.
pub const PLAN_PATH_TOLERANCE_M: f64 = 1e-3;

/// Why a plan.json is not a plan, with the key at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `{key}`: {reason}")]
pub struct PlanRecordError {
    /// Dotted key (`control_points`, `settings.h_safe`, `path[3]`).
    pub key: String,
    /// Why.
    pub reason: String,
}

/// Check a plan.json as a whole: sizes within range, every number finite,
/// a non-negative h_safe, a home that passes [`validate_home`], and a path
/// that is the spline through start, the control points and goal sampled
/// `settings.samples` times. A file that fails is not judged, exported or
/// rendered.
pub fn validate_plan_record(plan: &PlanRecord) -> Result<(), PlanRecordError> {
    let bad = |key: &str, reason: String| PlanRecordError {
        key: key.to_string(),
        reason,
    };
    let finite3 = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
    if !PLAN_CONTROL_POINTS.contains(&plan.control_points.len()) {
        return Err(bad(
            "control_points",
            format!(
                "{} points; a plan has {}..={}",
                plan.control_points.len(),
                PLAN_CONTROL_POINTS.start(),
                PLAN_CONTROL_POINTS.end()
            ),
        ));
    }
    let s = &plan.settings;
    if !PLAN_SAMPLES.contains(&s.samples) {
        return Err(bad(
            "settings.samples",
            format!(
                "{}; a plan has {}..={}",
                s.samples,
                PLAN_SAMPLES.start(),
                PLAN_SAMPLES.end()
            ),
        ));
    }
    if plan.path.len() != s.samples {
        return Err(bad(
            "path",
            format!(
                "{} samples, but settings.samples is {}",
                plan.path.len(),
                s.samples
            ),
        ));
    }
    for (key, p) in [("start", &plan.start), ("goal", &plan.goal)] {
        if !finite3(p) {
            return Err(bad(key, "coordinates must be finite numbers".into()));
        }
    }
    for (name, pts) in [
        ("control_points", &plan.control_points),
        ("path", &plan.path),
    ] {
        if let Some(i) = pts.iter().position(|p| !finite3(p)) {
            return Err(bad(
                &format!("{name}[{i}]"),
                "coordinates must be finite numbers".into(),
            ));
        }
    }
    for (key, v) in [
        ("settings.h_safe", s.h_safe),
        ("settings.d_min", s.d_min),
        ("settings.obstacle_band", s.obstacle_band),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(
                key,
                format!("must be a finite number >= 0, got {}", show(v)),
            ));
        }
    }
    let [sx, sy] = plan.terrain.size;
    if !(sx > 0.0 && sy > 0.0 && sx.is_finite() && sy.is_finite()) {
        return Err(bad(
            "terrain.size",
            format!("must be positive and finite, got [{sx}, {sy}]"),
        ));
    }
    for (i, p) in plan.terrain.peaks.iter().enumerate() {
        if !p.is_well_formed() {
            return Err(bad(
                &format!("terrain.peaks[{i}]"),
                "needs finite numbers and positive sigmas".into(),
            ));
        }
    }
    if let Some(h) = &plan.home {
        validate_home(h).map_err(|e| match e {
            ValidationError::Home { field, reason } => {
                let key = match field {
                    "latitude" => "home.lat",
                    "longitude" => "home.lon",
                    _ => "home.alt_amsl",
                };
                bad(key, format!("{field} {reason}"))
            }
            other => bad("home", other.to_string()),
        })?;
    }
    // The path as the planner made it: the paper profile's u-uniform
    // samples, or the flight profile's arc samples at its spacing.
    let expected: Vec<[f64; 3]> = match s.spacing_m {
        Some(spacing) if spacing.is_finite() && spacing > 0.0 => {
            let mut poly = vec![plan.start];
            poly.extend_from_slice(&plan.control_points);
            poly.push(plan.goal);
            curve::sample(&poly, spacing)
        }
        _ => plan
            .spline()
            .sample(s.samples)
            .iter()
            .map(|v| [v.x, v.y, v.z])
            .collect(),
    };
    if expected.len() != plan.path.len() {
        return Err(bad(
            "path",
            format!(
                "holds {} samples where the spline through start, control_points and goal gives {}; the file was changed after planning (plan again)",
                plan.path.len(),
                expected.len()
            ),
        ));
    }
    for (i, (want, got)) in expected.iter().zip(&plan.path).enumerate() {
        let off = (nalgebra::Vector3::from(*want) - nalgebra::Vector3::from(*got)).norm();
        if off.is_nan() || off > PLAN_PATH_TOLERANCE_M {
            return Err(bad(
                &format!("path[{i}]"),
                format!(
                    "lies {off:.3} m from the spline through start, control_points and goal; the file was changed after planning (plan again)"
                ),
            ));
        }
    }
    Ok(())
}
