//! From an optimised plan to a flyable mission, in one place: sample the
//! spline into waypoints (cutting out turn-backs), build the mission around
//! them, repair the clearance margins, slow down for steep legs, lower it
//! for a firmware and judge the result (the one verdict of
//! [`super::verdict`], fence and rally points included). `dhole plan` and `dhole export`
//! both go through here, so what is written is always what was checked.

use super::verdict::{judge, surroundings_of, Against, Verdict};
use super::PlanRecord;
use crate::frames::FrameError;
use crate::mission::check::{Rules, Surroundings};
use crate::mission::fence::raw::{RawFence, RawRally};
use crate::mission::formats::plan_json::{CheckSummary, SlowedLeg, WaypointRecord};
use crate::mission::limits::{AltitudeReference, LimitsError, VehicleConfig};
use crate::mission::lower::{lower, records, LowerError};
use crate::mission::model::{Anchor, ImportError, MapPoint, Mission};
use crate::mission::raw::{Firmware, RawHome, RawMission};
use crate::mission::repair::{repair, RepairReport};
use crate::mission::sampling::{build_mission, sample_curve, Sampled, SamplingError};
use crate::mission::speed::slow_steep_legs;
use crate::mission::vehicle_params::FlightParams;
use crate::terrain::dem::DemError;
use crate::terrain::{Ground, Surface};

/// Why a mission could not be made from a plan.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PipelineError {
    /// The vehicle settings are unusable.
    #[error(transparent)]
    Limits(#[from] LimitsError),
    /// Home is not a usable WGS84 position.
    #[error("home: {0}")]
    Frame(#[from] FrameError),
    /// The spline could not be sampled.
    #[error(transparent)]
    Sampling(#[from] SamplingError),
    /// The mission cannot be written for the firmware.
    #[error(transparent)]
    Lower(#[from] LowerError),
    /// A stored mission could not be read back into the model.
    #[error(transparent)]
    Import(#[from] ImportError),
    /// The DEM the plan was made over cannot be read again.
    #[error(transparent)]
    Dem(#[from] DemError),
}

/// A mission made from a plan, with everything learned on the way.
#[derive(Debug, Clone)]
pub struct PlannedMission {
    /// The repaired mission over the map.
    pub mission: Mission,
    /// It, lowered for the firmware.
    pub raw: RawMission,
    /// plan.json's `waypoints`.
    pub records: Vec<WaypointRecord>,
    /// The sampling of the spline.
    pub sampled: Sampled,
    /// What margin repair did.
    pub repair: RepairReport,
    /// (item, speed m/s) of the legs flown below cruise speed.
    pub slowed: Vec<(usize, f64)>,
    /// The verdict on the repaired mission (see [`super::verdict`]): its
    /// flight time is always there, the parameters being given.
    pub verdict: Verdict,
    /// Altitude reference of `raw`.
    pub alt_ref: AltitudeReference,
    /// The TERRAIN_SPACING, metres, terrain-frame legs were repaired and
    /// judged at as flown: the parameters' when they give it, else
    /// `vehicle.terrain_spacing`.
    pub terrain_spacing: u16,
}

/// The anchor of a plan's map: `home` is the ground point below the start.
pub fn anchor_for(
    start: [f64; 3],
    terrain: &dyn Surface,
    home: RawHome,
) -> Result<Anchor, FrameError> {
    Anchor::new(
        home,
        MapPoint {
            x: start[0],
            y: start[1],
            z: terrain.height(start[0], start[1]),
        },
    )
}

/// The rules a plan's mission is held to.
pub fn rules_for(plan: &PlanRecord, vehicle: &VehicleConfig) -> Rules {
    Rules {
        h_safe: plan.settings.h_safe,
        d_min: vehicle.spacing(plan.settings.d_min),
        vehicle: vehicle.clone(),
    }
}

/// Make the mission for `plan`: sample, build, repair, check, lower; the
/// flight time is estimated with the firmware's default parameters.
pub fn plan_mission(
    plan: &PlanRecord,
    home: RawHome,
    vehicle: &VehicleConfig,
    firmware: Firmware,
    alt_ref: AltitudeReference,
) -> Result<PlannedMission, PipelineError> {
    plan_mission_with(
        plan,
        home,
        vehicle,
        firmware,
        alt_ref,
        &FlightParams::defaults(firmware),
    )
}

/// [`plan_mission`] for a vehicle flying with the parameters `params`
/// (its flight time, and the endurance check on it).
pub fn plan_mission_with(
    plan: &PlanRecord,
    home: RawHome,
    vehicle: &VehicleConfig,
    firmware: Firmware,
    alt_ref: AltitudeReference,
    params: &FlightParams,
) -> Result<PlannedMission, PipelineError> {
    vehicle.validate()?;
    let terrain = plan.ground()?;
    let anchor = anchor_for(plan.start, &terrain, home)?;
    let rules = rules_for(plan, vehicle);
    let sampled = sample_curve(
        &plan.spline(),
        rules.d_min,
        vehicle.chord_tolerance,
        vehicle.max_turn_angle_deg,
    )?;
    let ground = |x: f64, y: f64| terrain.height(x, y);
    let mut mission = build_mission(&sampled.points, vehicle, anchor, &ground);
    // Repair lifts over the data obstacles too, each seen as the cylinder
    // around it (the check then judges their exact shapes).
    let mut lift_over = terrain.cylinders().to_vec();
    lift_over.extend(terrain.shape_cylinders());
    let repair_world = Surroundings {
        obstacles: &lift_over,
        ..surroundings_of(&terrain)
    };
    let mut repair = repair(&mut mission, &repair_world, rules.h_safe, vehicle);
    let terrain_spacing = super::verdict::terrain_spacing(vehicle, Some(params));
    if alt_ref == AltitudeReference::Terrain && firmware == Firmware::ArduPilot {
        repair_terrain_frame(
            &mut mission,
            &terrain,
            &repair_world,
            &rules,
            plan.settings.max_agl_m,
            terrain_spacing,
            &mut repair,
        );
    }
    let slowed = if vehicle.slow_steep_legs {
        slow_steep_legs(&mut mission, vehicle)
    } else {
        Vec::new()
    };
    if !slowed.is_empty() && !repair.unresolved.is_empty() {
        // The inserted speed changes renumbered the items: say what is
        // left in the numbers of the mission as written (a second repair
        // finds the same problems and nothing more to lift).
        let again =
            crate::mission::repair::repair(&mut mission, &repair_world, rules.h_safe, vehicle);
        repair.unresolved = again.unresolved;
        repair.lifted.extend(again.lifted);
    }
    let raw = lower(&mission, firmware, alt_ref)?;
    let against = Against {
        ground: &terrain,
        rules: &rules,
        max_agl: plan.settings.max_agl_m,
        fence: plan.fence.as_ref(),
        rally: &plan.rally,
    };
    let verdict = judge(&mission, &raw, &against, Some(params));
    let records = records(&mission, &raw);
    Ok(PlannedMission {
        mission,
        raw,
        records,
        sampled,
        repair,
        slowed,
        verdict,
        alt_ref,
        terrain_spacing,
    })
}

impl PlannedMission {
    /// plan.json's `mission_check`.
    pub fn summary(&self) -> CheckSummary {
        let check = &self.verdict.report;
        CheckSummary {
            passed: self.verdict.passed(),
            violations: self.verdict.failures(),
            min_clearance_m: Some(check.min_clearance_m).filter(|c| c.is_finite()),
            min_clearance_item: check.min_clearance_item,
            legs: check.legs,
            max_chord_error_m: self.sampled.max_chord_error,
            turnbacks_cut: self.sampled.cut,
            slowed_legs: self
                .slowed
                .iter()
                .map(|&(item, speed_mps)| SlowedLeg { item, speed_mps })
                .collect(),
            total_lift_m: self.repair.total_lift(),
            max_lift_m: self.repair.max_lift(),
            unresolved: self.repair.unresolved.clone(),
            alt_ref: self.alt_ref,
            flight_time_s: self.verdict.flight_time.as_ref().map(|t| t.total_s()),
            landing_s: self.verdict.flight_time.as_ref().map(|t| t.landing_s),
        }
    }

    /// Record the mission in `plan` (home, firmware, vehicle, waypoints,
    /// check summary). The vehicle is recorded with the TERRAIN_SPACING
    /// the mission was made for, so that plan.json is judged, drawn and
    /// exported again at the grid it was judged at.
    pub fn record_in(&self, plan: &mut PlanRecord, vehicle: &VehicleConfig) {
        plan.home = Some(self.mission.anchor.home());
        plan.firmware = Some(self.raw.firmware);
        plan.vehicle = Some(VehicleConfig {
            terrain_spacing: self.terrain_spacing,
            ..vehicle.clone()
        });
        plan.waypoints = Some(self.records.clone());
        plan.mission_check = Some(self.summary());
    }
}

/// Repair a terrain-frame ArduPilot mission against its legs as the
/// vehicle flies them ([`crate::apterrain::flown::repair_flown`], over the
/// vehicle's grid at `spacing` metres and the vehicle's placement), after
/// the straight-leg repair; what is raised joins
/// `report`, what cannot be fixed is left in it for the verdict to fail.
fn repair_terrain_frame(
    mission: &mut Mission,
    terrain: &Ground,
    world: &Surroundings<'_>,
    rules: &Rules,
    max_agl: Option<f64>,
    spacing: u16,
    report: &mut RepairReport,
) {
    use crate::apterrain::flown::{repair_flown, FlownTerrain, GroundHeights};
    let anchor = mission.anchor;
    let heights = GroundHeights::new(terrain, anchor);
    let repaired = FlownTerrain::new(&heights, spacing, rules.vehicle.terrain_placement, &anchor)
        .and_then(|model| {
            repair_flown(
                mission,
                world,
                terrain.shapes(),
                rules.h_safe,
                max_agl,
                &rules.vehicle,
                rules.d_min,
                &model,
            )
        });
    match repaired {
        Ok((flown, slopes)) => {
            report.lifted.extend(flown.lifted);
            report.lifted.extend(slopes.lifted);
            report.unresolved = slopes.unresolved;
            if !flown.resolved {
                report.unresolved.push(format!(
                    "the terrain-frame legs still leave their clearance or ceiling as flown after {} rounds of repair",
                    flown.rounds
                ));
            }
        }
        Err(e) => report.unresolved.push(format!(
            "the terrain-frame legs cannot be repaired as flown: {e}"
        )),
    }
}

/// The mission recorded in a plan.json, read back into the model (for
/// export in another firmware or altitude reference, and for check).
pub fn recorded_mission(
    plan: &PlanRecord,
    raw: &RawMission,
    home: RawHome,
) -> Result<Mission, PipelineError> {
    let terrain = plan.ground()?;
    let anchor = anchor_for(plan.start, &terrain, home)?;
    let ground = |x: f64, y: f64| terrain.height(x, y);
    let mut m = Mission::from_raw(raw, anchor, &ground)?;
    // Lifts are not part of a raw mission; plan.json keeps them per item.
    if let Some(recs) = &plan.waypoints {
        for (item, rec) in m.items.iter_mut().zip(recs) {
            match item {
                crate::mission::model::Item::Takeoff { lift_m, .. }
                | crate::mission::model::Item::Waypoint { lift_m, .. }
                | crate::mission::model::Item::LoiterTime { lift_m, .. } => *lift_m = rec.lift_m,
                _ => {}
            }
        }
    }
    Ok(m)
}

/// The plan's fence and rally points in WGS84 through `anchor`, as they
/// are written to a mission file and uploaded (an empty fence and no rally
/// points when the plan has none).
pub fn geo_of(plan: &PlanRecord, anchor: &Anchor) -> (RawFence, Vec<RawRally>) {
    let fence = plan
        .fence
        .as_ref()
        .map(|f| RawFence::from_fence(f, anchor))
        .unwrap_or_default();
    let rally = plan
        .rally
        .iter()
        .map(|r| RawRally::from_point(r, anchor))
        .collect();
    (fence, rally)
}
