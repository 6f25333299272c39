//! A mission file judged against what it flies over: the context (the
//! terrain, home, rules, fence and rally points of a plan.json or a
//! mission file), the file placed on it, and the one verdict of
//! [`dhole::plan::verdict`]. Shared by `dhole check` and upload's
//! pre-flight gate.

use super::plan_json::read_plan_file;
use crate::cli::CliError;
use anyhow::anyhow;
use dhole::frames::Geodetic;
use dhole::mission::check::Rules;
use dhole::mission::fence::raw::{RawFence, RawRally};
use dhole::mission::fence::{Fence, RallyPoint, Shape, DEFAULT_MARGIN_M};
use dhole::mission::formats::qgc_plan::read_plan_fence;
use dhole::mission::model::{Anchor, MapPoint, Mission};
use dhole::mission::raw::{Firmware, RawHome, RawMission};
use dhole::mission::validate::{validate_home, validate_home_on_terrain};
use dhole::mission::vehicle_params::FlightParams;
use dhole::mission::{read_bounded_text, MissionFormat};
use dhole::plan::pipeline::{anchor_for, rules_for};
use dhole::plan::verdict::{self, Against, Verdict};
use dhole::plan::PlanRecord;
use dhole::terrain::{Ground, Surface};
use std::path::Path;

/// What a mission is judged against.
pub(crate) struct Context {
    pub(crate) terrain: Ground,
    pub(crate) start: [f64; 3],
    pub(crate) home: Option<RawHome>,
    pub(crate) rules: Rules,
    pub(crate) source: String,
    /// The fence the mission is held to, map metres.
    pub(crate) fence: Option<Fence>,
    /// Rally points, map metres.
    pub(crate) rally: Vec<RallyPoint>,
    /// The ceiling above the ground, metres, if any.
    pub(crate) max_agl: Option<f64>,
}

impl Context {
    /// What the one verdict holds a mission to: this context's ground,
    /// rules, band, fence and rally points.
    pub(crate) fn against(&self) -> Against<'_> {
        Against {
            ground: &self.terrain,
            rules: &self.rules,
            max_agl: self.max_agl,
            fence: self.fence.as_ref(),
            rally: &self.rally,
        }
    }
}

/// The context of a plan.json: its terrain, home, rules, fence and rally
/// points; `source` names it in messages.
pub(crate) fn from_plan(plan: &PlanRecord, source: String) -> Result<Context, CliError> {
    let vehicle = plan.vehicle.clone().unwrap_or_default();
    let terrain = plan
        .ground()
        .map_err(|e| CliError::bad_input(anyhow!("{source}: {e}")))?;
    Ok(Context {
        terrain,
        start: plan.start,
        home: plan.home,
        rules: rules_for(plan, &vehicle),
        source,
        fence: plan.fence.clone(),
        rally: plan.rally.clone(),
        max_agl: plan.settings.max_agl_m,
    })
}

/// The fence and rally points a mission file is held to: a .plan's own
/// `geoFence` and `rallyPoints` (what would be uploaded with it), with the
/// margin of the plan or mission file; for other files, the plan's or
/// mission file's.
fn fence_of(
    file: &Path,
    ctx: &Context,
    anchor: &Anchor,
) -> Result<(Option<Fence>, Vec<RallyPoint>), CliError> {
    if MissionFormat::from_path(file) != Some(MissionFormat::Plan) {
        return Ok((ctx.fence.clone(), ctx.rally.clone()));
    }
    let named = |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", file.display()));
    let text = read_bounded_text(file).map_err(CliError::bad_input)?;
    let (raw_fence, raw_rally) = read_plan_fence(&text).map_err(|e| named(&e))?;
    raw_fence.validate().map_err(|e| named(&e))?;
    let margin = ctx.fence.as_ref().map_or(DEFAULT_MARGIN_M, |f| f.margin_m);
    let alt_max = ctx.fence.as_ref().and_then(|f| f.alt_max_m);
    let mut fence = (!raw_fence.is_empty()).then(|| raw_fence.to_fence(anchor, margin, alt_max));
    // A file carries no zone names: take the plan's for the zones it has.
    if let (Some(f), Some(named)) = (fence.as_mut(), ctx.fence.as_ref()) {
        for z in f.inclusion.iter_mut().chain(f.exclusion.iter_mut()) {
            if let Some(n) = named
                .zones()
                .map(|(n, _)| n)
                .find(|n| same_shape(&n.shape, &z.shape))
            {
                z.name = n.name.clone();
            }
        }
    }
    let rally = raw_rally
        .iter()
        .enumerate()
        .map(|(i, r)| r.to_point(anchor, format!("rally {}", i + 1)))
        .collect();
    Ok((fence, rally))
}

/// Whether two zone shapes are the same to 5 cm (a file's degrees give
/// back the plan's metres to well under that).
fn same_shape(a: &Shape, b: &Shape) -> bool {
    let near = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 0.05;
    match (a, b) {
        (Shape::Polygon(p), Shape::Polygon(q)) => {
            p.len() == q.len() && p.iter().zip(q).all(|(p, q)| near(*p, *q))
        }
        (
            Shape::Circle {
                centre: c,
                radius: r,
            },
            Shape::Circle {
                centre: d,
                radius: s,
            },
        ) => near(*c, *d) && (r - s).abs() < 0.05,
        _ => false,
    }
}

/// Everything `dhole check` judges of one mission file.
pub(crate) struct Judgment {
    /// The verdict (see [`dhole::plan::verdict`]).
    pub(crate) verdict: Verdict,
    /// The fence it was held to.
    pub(crate) fence: Option<Fence>,
    /// The rally points it was held to.
    pub(crate) rally: Vec<RallyPoint>,
}

/// Judge `raw`, read from `file`, against `ctx`: home on the terrain,
/// then the one verdict of [`dhole::plan::verdict::judge`] (at `params`
/// when they are given) with the fence and rally points of [`fence_of`].
/// The one judgment behind `dhole check` and upload's pre-flight gate.
pub(crate) fn judge(
    file: &Path,
    raw: &RawMission,
    ctx: &Context,
    params: Option<&FlightParams>,
) -> Result<Judgment, CliError> {
    let (mission, anchor) = mission_in(file, raw, ctx)?;
    let (fence, rally) = fence_of(file, ctx, &anchor)?;
    let against = Against {
        ground: &ctx.terrain,
        rules: &ctx.rules,
        max_agl: ctx.max_agl,
        fence: fence.as_ref(),
        rally: &rally,
    };
    let verdict = verdict::judge(&mission, raw, &against, params);
    Ok(Judgment {
        verdict,
        fence,
        rally,
    })
}

/// What `dhole upload` holds a file to before it opens a link: the rules
/// of `dhole check` against `plan_json` (its terrain, obstacles, fence,
/// h_safe and vehicle limits, with a .plan's own fence), each broken one
/// as a line, flagged `true` when it concerns a rally point only. The
/// same judgment as `dhole check`.
pub(crate) fn judge_against_plan(
    file: &Path,
    raw: &RawMission,
    plan_json: &Path,
) -> Result<Vec<(bool, String)>, CliError> {
    let plan = read_plan_file(plan_json)?;
    let ctx = from_plan(&plan, plan_json.display().to_string())?;
    let Judgment { verdict, .. } = judge(file, raw, &ctx, None)?;
    let mut out: Vec<(bool, String)> = verdict
        .report
        .violations
        .iter()
        .map(|v| (false, v.to_string()))
        .collect();
    out.extend(verdict.fenced.iter().map(|v| (v.rally, v.to_string())));
    Ok(out)
}

/// What `dhole upload` holds a file to once it has read the vehicle's
/// parameters: [`dhole::plan::verdict::judge_at_params`] against
/// `plan_json`'s terrain and `[vehicle]`. Broken rules as lines, the
/// notes, and the flight time.
pub(crate) fn judge_params_against_plan(
    file: &Path,
    raw: &RawMission,
    plan_json: &Path,
    params: &FlightParams,
) -> Result<ParamsJudgment, CliError> {
    let plan = read_plan_file(plan_json)?;
    let ctx = from_plan(&plan, plan_json.display().to_string())?;
    let (mission, _) = mission_in(file, raw, &ctx)?;
    let at = verdict::judge_at_params(&mission, raw, &ctx.against(), params);
    Ok(ParamsJudgment {
        failures: at.violations.iter().map(|v| v.to_string()).collect(),
        notes: at.notes,
        flight_time: Some(at.flight_time),
        terrain_spacing: at.terrain_spacing,
    })
}

/// The judgment on a mission at the vehicle's parameters.
pub(crate) struct ParamsJudgment {
    /// Broken rules, one line each.
    pub(crate) failures: Vec<String>,
    /// Where the vehicle flies differently from what the file assumes.
    pub(crate) notes: Vec<String>,
    /// The estimate, when the terrain under the mission is known.
    pub(crate) flight_time: Option<dhole::mission::flight_time::FlightTime>,
    /// The TERRAIN_SPACING, metres, the terrain-frame legs were judged at
    /// as flown (none: no such legs, or no terrain to judge them over).
    pub(crate) terrain_spacing: Option<u16>,
}

/// `raw`, read from `file`, placed on `ctx`'s terrain: home checked (its
/// own and the file's on this terrain), the mission in map metres and
/// the anchor that places it.
fn mission_in(file: &Path, raw: &RawMission, ctx: &Context) -> Result<(Mission, Anchor), CliError> {
    let home = ctx.home.or(raw.home).ok_or_else(|| {
        CliError::bad_input(anyhow!(
            "{}: no home position (the file has none and {} gives none)",
            file.display(),
            ctx.source
        ))
    })?;
    validate_home(&home).map_err(|e| CliError::bad_input(anyhow!("{}: {e}", ctx.source)))?;
    let anchor = anchor_for(ctx.start, &ctx.terrain, home)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", ctx.source)))?;
    // The file's own home is what its relative altitudes count from; it
    // must stand on this terrain, or every clearance is off by the gap.
    if let Some(h) = raw.home {
        let at = anchor.to_map(Geodetic {
            lat_deg: h.lat,
            lon_deg: h.lon,
            height_m: h.alt_amsl,
        });
        let ground = anchor.to_geodetic(MapPoint {
            z: ctx.terrain.height(at.x, at.y),
            ..at
        });
        validate_home_on_terrain(&h, ground.height_m).map_err(|e| {
            CliError::bad_input(anyhow!(
                "{}: {e} (terrain from {})",
                file.display(),
                ctx.source
            ))
        })?;
    }
    let ground = |x: f64, y: f64| ctx.terrain.height(x, y);
    let mission = Mission::from_raw(raw, anchor, &ground)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", file.display())))?;
    Ok((mission, anchor))
}

/// Refuse (exit 2) a fence or rally list the mission's firmware would
/// refuse at upload; `what` (the file) is what the message names.
pub(crate) fn firmware_limits(
    fence: &RawFence,
    rally: &[RawRally],
    firmware: Firmware,
    what: &str,
) -> Result<(), CliError> {
    dhole::mission::fence::items::check_firmware_limits(fence, rally, firmware).map_err(|e| {
        CliError::bad_input(anyhow!(
            "{what}: {e} (mission firmware {firmware:?}: an upload would be refused)"
        ))
    })
}
