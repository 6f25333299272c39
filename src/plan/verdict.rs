//! The one verdict on a mission: every rule it is held to, in one place.
//! `dhole plan` (through [`super::pipeline`]), `dhole check`, `dhole
//! export` and upload's pre-flight gate all judge through [`judge`], so a
//! mission one of them passes the others pass too.
//!
//! What a mission is judged against ([`Against`]): the exact ground and
//! obstacles it flies over (cylinders and data shapes), the clearance,
//! spacing and vehicle rules, the AGL ceiling when there is one, the
//! fence and the rally points; and, when the vehicle's parameters are
//! known, the flight time and endurance at them and the rules of
//! [`crate::mission::vehicle_check`]. The terrain-frame legs of an
//! ArduPilot mission are judged as the vehicle flies them over its
//! terrain grid ([`crate::apterrain::flown`]), not as straight lines.

use crate::mission::check::{
    check, check_band, check_firmware, CheckReport, Rule, Rules, Surroundings, Violation,
};
use crate::mission::check_shapes::check_shapes;
use crate::mission::fence::check::{check_fence, check_rally, FenceViolation};
use crate::mission::fence::{Fence, RallyPoint};
use crate::mission::flight_time::{endurance_violation, estimate, FlightTime};
use crate::mission::limits::VehicleConfig;
use crate::mission::model::Mission;
use crate::mission::raw::{Firmware, RawMission};
use crate::mission::vehicle_params::FlightParams;
use crate::terrain::{Ground, Surface};

/// What a mission is judged against.
#[derive(Debug, Clone, Copy)]
pub struct Against<'a> {
    /// The exact ground and obstacles (not the planner's grid).
    pub ground: &'a Ground,
    /// Clearance, spacing and the vehicle's limits.
    pub rules: &'a Rules,
    /// The ceiling above the ground, metres, if the mission has one.
    pub max_agl: Option<f64>,
    /// The fence, map metres.
    pub fence: Option<&'a Fence>,
    /// The rally points, map metres.
    pub rally: &'a [RallyPoint],
}

/// The whole verdict on a mission.
#[derive(Debug, Clone)]
pub struct Verdict {
    /// The mission's own rules: legs over the ground, obstacle shapes,
    /// the AGL band, firmware, endurance and the vehicle's parameters,
    /// ordered by item; with the notes and the clearance figures.
    pub report: CheckReport,
    /// Fence and rally rules broken.
    pub fenced: Vec<FenceViolation>,
    /// The flight time, when the vehicle's parameters were given.
    pub flight_time: Option<FlightTime>,
}

impl Verdict {
    /// Whether every rule holds.
    pub fn passed(&self) -> bool {
        self.report.passed() && self.fenced.is_empty()
    }

    /// Every broken rule, one line each: the mission's own, then the
    /// fence and rally ones.
    pub fn failures(&self) -> Vec<String> {
        self.report
            .violations
            .iter()
            .map(|v| v.to_string())
            .chain(self.fenced.iter().map(|v| v.to_string()))
            .collect()
    }
}

/// The TERRAIN_SPACING a mission's terrain-frame legs are flown at: the
/// vehicle's parameters' when they give it, else `vehicle.terrain_spacing`.
pub fn terrain_spacing(vehicle: &VehicleConfig, params: Option<&FlightParams>) -> u16 {
    params.map_or(vehicle.terrain_spacing, |p| {
        p.terrain_spacing_or(vehicle.terrain_spacing)
    })
}

/// Whether a mission has legs the vehicle flies over its terrain grid:
/// an ArduPilot mission with an item in the terrain frame.
fn has_flown_legs(mission: &Mission, raw: &RawMission) -> bool {
    use crate::apterrain::flown::is_terrain_frame;
    raw.firmware == Firmware::ArduPilot
        && raw.items.len() == mission.items.len()
        && raw.items.iter().any(|i| is_terrain_frame(i.frame))
}

/// The terrain-frame legs of an ArduPilot mission judged as the vehicle
/// flies them ([`crate::apterrain::flown`]) over its grid at `spacing`
/// metres placed by `vehicle.terrain_placement`; `None` for a mission
/// without such legs. A mission whose flown legs cannot be judged (no
/// ground where the vehicle's grid needs it) gets a violation saying so.
fn flown_check(
    mission: &Mission,
    raw: &RawMission,
    against: &Against<'_>,
    world: &Surroundings<'_>,
    spacing: u16,
) -> Option<Result<crate::apterrain::flown::FlownCheck, Violation>> {
    use crate::apterrain::flown::{check_flown, flown_legs, is_terrain_frame, FlownTerrain};
    if !has_flown_legs(mission, raw) {
        return None;
    }
    let heights = crate::apterrain::flown::GroundHeights::new(against.ground, mission.anchor);
    let judged = FlownTerrain::new(
        &heights,
        spacing,
        against.rules.vehicle.terrain_placement,
        &mission.anchor,
    )
    .and_then(|model| {
        let terrain = |i: usize| is_terrain_frame(raw.items[i].frame);
        let legs = flown_legs(mission, against.ground, &model, &terrain)?;
        Ok(check_flown(
            mission,
            &legs,
            world,
            against.ground.shapes(),
            against.rules.h_safe,
            against.max_agl,
            &model,
        ))
    });
    Some(judged.map_err(|e| Violation {
        item: 1,
        rule: Rule::VehicleParameter,
        measured: 0.0,
        limit: 0.0,
        detail: format!(
            "the terrain-frame legs cannot be judged as the vehicle flies them over its {spacing} m grid: {e}"
        ),
    }))
}

/// The terrain-frame legs judged as flown at `spacing` ([`flown_check`]):
/// their clearance above the ground and obstacles and their AGL ceiling
/// replace the straight-leg ones in `report` (those judge a line the
/// vehicle does not fly).
fn judge_flown(
    mission: &Mission,
    raw: &RawMission,
    against: &Against<'_>,
    world: &Surroundings<'_>,
    spacing: u16,
    report: &mut CheckReport,
) {
    match flown_check(mission, raw, against, world, spacing) {
        None => {}
        Some(Ok(flown)) => {
            let replaced = |v: &Violation| {
                flown.legs.contains(&v.item)
                    && (matches!(
                        v.rule,
                        Rule::TerrainClearance | Rule::ObstacleClearance | Rule::AglCeiling
                    ) || (v.rule == Rule::BelowSurface
                        && v.detail == "lowest point of the leg to it"))
            };
            report.violations.retain(|v| !replaced(v));
            report.violations.extend(flown.violations);
            if let Some((c, item)) = flown.min_clearance {
                if flown.legs.contains(&report.min_clearance_item)
                    || !report.min_clearance_m.is_finite()
                    || c < report.min_clearance_m
                {
                    report.min_clearance_m = c;
                    report.min_clearance_item = item;
                }
            }
            report.samples += flown.samples;
        }
        Some(Err(v)) => report.violations.push(v),
    }
}

/// The rules that depend on the vehicle's parameters.
#[derive(Debug, Clone)]
pub struct AtParams {
    /// Endurance and [`crate::mission::vehicle_check`] rules broken,
    /// ordered by item.
    pub violations: Vec<Violation>,
    /// Where the vehicle flies differently from what the mission assumes.
    pub notes: Vec<String>,
    /// The estimated flight time, takeoff to landing.
    pub flight_time: FlightTime,
    /// The TERRAIN_SPACING, metres, the terrain-frame legs were judged
    /// at as flown, when the mission has such legs (an ArduPilot mission
    /// with items in the terrain frame).
    pub terrain_spacing: Option<u16>,
}

/// Judge `mission` (and `raw`, it as written for its firmware) against
/// `against`; at `params` too when the vehicle's parameters are known.
pub fn judge(
    mission: &Mission,
    raw: &RawMission,
    against: &Against<'_>,
    params: Option<&FlightParams>,
) -> Verdict {
    let ground = against.ground;
    let world = surroundings_of(ground);
    let mut report = check(mission, &world, against.rules);
    report
        .violations
        .extend(check_shapes(mission, ground.shapes(), against.rules.h_safe));
    if let Some(h) = against.max_agl {
        report.violations.extend(check_band(mission, ground, h));
    }
    let spacing = terrain_spacing(&against.rules.vehicle, params);
    judge_flown(mission, raw, against, &world, spacing, &mut report);
    let stated = against.rules.vehicle.terrain_spacing;
    if spacing != stated && has_flown_legs(mission, raw) {
        report.notes.push(format!(
            "the terrain-frame legs are judged as flown at the parameters' TERRAIN_SPACING {spacing} m, not the mission file's vehicle.terrain_spacing {stated} m"
        ));
    }
    report.violations.extend(check_firmware(raw));
    report
        .violations
        .extend(crate::mission::capacity::capacity_violation(
            raw,
            &against.rules.vehicle,
        ));
    let flight_time = params.map(|p| {
        let at = params_rules(mission, raw, &against.rules.vehicle, p);
        report.violations.extend(at.violations);
        report.notes.extend(at.notes);
        at.flight_time
    });
    report.violations.sort_by_key(|v| v.item);
    let mut fenced = against
        .fence
        .map(|f| check_fence(mission, f))
        .unwrap_or_default();
    let height = |x: f64, y: f64| ground.height(x, y);
    fenced.extend(check_rally(
        against.rally,
        against.fence,
        &height,
        against.rules.h_safe,
    ));
    Verdict {
        report,
        fenced,
        flight_time,
    }
}

/// The rules of a mission at the vehicle's parameters alone: the flight
/// time and `vehicle.endurance_s` on it, the rules of
/// [`crate::mission::vehicle_check`] (heights above terrain known), and,
/// when the parameters give a TERRAIN_SPACING other than the mission
/// file's, the terrain-frame legs as flown over the vehicle's grid at it
/// (at the mission file's they are judged by [`judge`] already). What
/// upload judges once it has read the vehicle's parameters.
pub fn judge_at_params(
    mission: &Mission,
    raw: &RawMission,
    against: &Against<'_>,
    params: &FlightParams,
) -> AtParams {
    let mut at = params_rules(mission, raw, &against.rules.vehicle, params);
    let mission_spacing = against.rules.vehicle.terrain_spacing;
    let spacing = terrain_spacing(&against.rules.vehicle, Some(params));
    if spacing != mission_spacing {
        let world = surroundings_of(against.ground);
        match flown_check(mission, raw, against, &world, spacing) {
            None => {}
            Some(Ok(flown)) => {
                at.notes.push(format!(
                    "the terrain-frame legs are judged as flown at the vehicle's TERRAIN_SPACING {spacing} m, not the mission file's {mission_spacing} m"
                ));
                at.violations.extend(flown.violations);
            }
            Some(Err(v)) => at.violations.push(v),
        }
        at.violations.sort_by_key(|v| v.item);
    }
    at
}

/// [`judge_at_params`] but for the terrain-frame legs as flown, which
/// [`judge`] judges at the spacing in force itself.
fn params_rules(
    mission: &Mission,
    raw: &RawMission,
    vehicle: &VehicleConfig,
    params: &FlightParams,
) -> AtParams {
    let flight_time = estimate(mission, params);
    let mut violations: Vec<Violation> =
        endurance_violation(&flight_time, vehicle, mission.items.len())
            .into_iter()
            .collect();
    let v = crate::mission::vehicle_check::judge(raw, mission, vehicle, params, true);
    violations.extend(v.violations);
    violations.sort_by_key(|v| v.item);
    AtParams {
        violations,
        notes: v.notes,
        flight_time,
        terrain_spacing: has_flown_legs(mission, raw)
            .then(|| terrain_spacing(vehicle, Some(params))),
    }
}

/// The world a plan is judged in: its exact ground and obstacle cylinders
/// (the other obstacles are judged by [`crate::mission::check_shapes`]).
pub fn surroundings_of(ground: &Ground) -> Surroundings<'_> {
    Surroundings {
        surface: ground,
        obstacles: ground.cylinders(),
        map_size: ground.size(),
    }
}
