//! `dhole upload`'s pre-flight gate: the mission about to be sent is
//! judged before any link opens, and one that breaks a rule is refused
//! (exit 1) unless `--force` is given.
//!
//! What it is judged against, and the message says which:
//! - with a plan.json (the file itself, or the one `dhole plan` wrote
//!   beside a .plan or .waypoints): every rule of `dhole check`: terrain,
//!   obstacles, vehicle limits, and the fence (a .plan's own `geoFence`,
//!   which is what would be sent with it);
//! - without one: a .plan's own fence and rally points, leg by leg, over
//!   the whole length of each leg (the terrain is unknown, so clearance
//!   above it is not judged, and the message says so);
//! - a .waypoints file without a plan.json carries nothing to judge it
//!   against: it is sent with a warning that it was not checked.
//!
//! Once the link is open, the mission is judged again at the vehicle's own
//! parameters, read from it ([`params_gate`]): the flight time against
//! `vehicle.endurance_s`, terrain-frame items against TERRAIN_ENABLE, the
//! highest and farthest points against the vehicle's fence, the
//! terrain-frame legs as flown over the vehicle's grid at its own
//! TERRAIN_SPACING when that is not the mission file's
//! `vehicle.terrain_spacing`, and notes where it climbs, descends or
//! cruises slower than the file assumes.

use super::judge::{judge_against_plan, judge_params_against_plan, ParamsJudgment};
use super::lists::{ListKind, Lists};
use super::plan_json::plan_json_of;
use crate::cli::CliError;
use anyhow::anyhow;
use dhole::mission::fence::check::{check_fence, check_rally};
use dhole::mission::fence::DEFAULT_MARGIN_M;
use dhole::mission::limits::VehicleConfig;
use dhole::mission::model::{Anchor, MapPoint, Mission};
use dhole::mission::raw::{Firmware, RawHome};
use dhole::mission::vehicle_params::FlightParams;
use dhole::mission::MissionFormat;
use std::path::Path;

/// The gate's verdict on a file.
pub(crate) struct Verdict {
    /// What the file was judged against, in words.
    pub against: String,
    /// Every broken rule of the lists being sent, one line each.
    pub failures: Vec<String>,
}

/// Judge what `dhole upload` is about to send of `file` (`send`: the
/// lists chosen). Bad input (a plan.json that cannot be read, a home
/// that does not stand on its terrain) is exit 2 as for `dhole check`.
pub(crate) fn judge(file: &Path, lists: &Lists, send: &[ListKind]) -> Result<Verdict, CliError> {
    let keep = |rally: bool| {
        if rally {
            send.contains(&ListKind::Rally)
        } else {
            send.contains(&ListKind::Mission)
        }
    };
    if let Some(plan) = plan_json_of(file) {
        let lines = judge_against_plan(file, &lists.mission, &plan)?;
        return Ok(Verdict {
            against: format!(
                "the terrain, obstacles, limits and fence of {}",
                plan.display()
            ),
            failures: lines
                .into_iter()
                .filter(|(r, _)| keep(*r))
                .map(|(_, l)| l)
                .collect(),
        });
    }
    if MissionFormat::from_path(file) != Some(MissionFormat::Plan) || lists.fence.is_empty() {
        return Ok(Verdict {
            against: String::new(),
            failures: Vec::new(),
        });
    }
    // The fence is a horizontal matter: the map is put with home at its
    // origin over flat ground, and only positions are compared.
    let home = lists.mission.home.ok_or_else(|| {
        CliError::bad_input(anyhow!(
            "{}: no home position to place the fence",
            file.display()
        ))
    })?;
    let (anchor, mission) = on_flat_ground(file, lists, home)?;
    let fence = lists.fence.to_fence(&anchor, DEFAULT_MARGIN_M, None);
    let rally: Vec<_> = lists
        .rally
        .iter()
        .enumerate()
        .map(|(i, r)| r.to_point(&anchor, format!("rally {}", i + 1)))
        .collect();
    let mut fenced = check_fence(&mission, &fence);
    // No terrain: rally points are held to the fence only.
    let below_all = |_: f64, _: f64| f64::NEG_INFINITY;
    fenced.extend(check_rally(&rally, Some(&fence), &below_all, 0.0));
    Ok(Verdict {
        against: format!(
            "the fence in {} (margin {DEFAULT_MARGIN_M} m; no plan.json beside it, so not the terrain)",
            file.display()
        ),
        failures: fenced
            .iter()
            .filter(|v| keep(v.rally))
            .map(|v| v.to_string())
            .collect(),
    })
}

/// Apply the gate: `Ok(())` when the file may be sent (it passed, or
/// `force` overrides, which is said on standard error), else exit 1 with
/// every broken rule.
pub(crate) fn gate(
    file: &Path,
    lists: &Lists,
    send: &[ListKind],
    force: bool,
) -> Result<(), CliError> {
    let v = judge(file, lists, send)?;
    if v.against.is_empty() {
        eprintln!(
            "warning: {}: not checked before upload: no plan.json beside it and no fence in it (run `dhole check {} --mission MISSION.toml`)",
            file.display(),
            file.display()
        );
        return Ok(());
    }
    if v.failures.is_empty() {
        eprintln!("pre-flight check passed against {}", v.against);
        return Ok(());
    }
    refuse_unless_forced(
        &v.failures,
        force,
        |n, list| {
            format!(
                "warning: --force: sending {} although it fails its check against {} ({n} broken rule(s)):{list}",
                file.display(),
                v.against
            )
        },
        |n, list| {
            format!(
                "{}: refused: the mission fails its check against {} ({n} broken rule(s)); nothing was sent (--force sends it anyway):{list}",
                file.display(),
                v.against
            )
        },
    )
}

/// The end of a gate whose judgment found `failures`: with `force`,
/// `Ok` after the warning `forced` makes on standard error, else exit 1
/// with the message `refused` makes. Both are given the count and the
/// failures as indented lines.
fn refuse_unless_forced(
    failures: &[String],
    force: bool,
    forced: impl FnOnce(usize, &str) -> String,
    refused: impl FnOnce(usize, &str) -> String,
) -> Result<(), CliError> {
    let list = failures
        .iter()
        .map(|f| format!("\n  {f}"))
        .collect::<String>();
    if force {
        eprintln!("{}", forced(failures.len(), &list));
        return Ok(());
    }
    Err(CliError::failed(anyhow!(
        "{}",
        refused(failures.len(), &list)
    )))
}

/// The mission of `lists` on a map put with `home` at its origin over flat
/// ground: where there is no plan.json, only positions and the items'
/// own rules can be judged.
fn on_flat_ground(
    file: &Path,
    lists: &Lists,
    home: RawHome,
) -> Result<(Anchor, Mission), CliError> {
    let named = |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", file.display()));
    let anchor = Anchor::new(home, MapPoint::ORIGIN).map_err(|e| named(&e))?;
    let flat = |_: f64, _: f64| 0.0;
    let mission = Mission::from_raw(&lists.mission, anchor, &flat).map_err(|e| named(&e))?;
    Ok((anchor, mission))
}

/// The mission judged at the vehicle's parameters (`params`, read from
/// `source`, e.g. "the vehicle"): against the plan.json's terrain and
/// `[vehicle]` when there is one, else over flat ground at home (heights
/// above terrain then not judged against the ceiling). Only the mission
/// list is judged.
fn judge_params(
    file: &Path,
    lists: &Lists,
    params: &FlightParams,
) -> Result<(String, ParamsJudgment), CliError> {
    if let Some(plan) = plan_json_of(file) {
        let j = judge_params_against_plan(file, &lists.mission, &plan, params)?;
        return Ok((
            format!("the terrain and [vehicle] of {}", plan.display()),
            j,
        ));
    }
    let Some(home) = lists.mission.home else {
        // Without home the frames cannot be placed: only TERRAIN_ENABLE.
        let terrain = lists.mission.items.iter().any(|i| i.frame == 10);
        let mut failures = Vec::new();
        if terrain && params.firmware != Firmware::Px4 && !params.terrain_enabled {
            failures.push(
                "items above terrain, but the vehicle has TERRAIN_ENABLE 0: it has no terrain to follow and fails the mission in flight".to_string(),
            );
        }
        return Ok((
            "its own items (no home in the file, no plan.json beside it)".into(),
            ParamsJudgment {
                failures,
                notes: Vec::new(),
                flight_time: None,
                terrain_spacing: None,
            },
        ));
    };
    let (_, mission) = on_flat_ground(file, lists, home)?;
    let v = dhole::mission::vehicle_check::judge(
        &lists.mission,
        &mission,
        &VehicleConfig::default(),
        params,
        false,
    );
    Ok((
        "its own items over flat ground at home (no plan.json beside it: no terrain, no [vehicle])"
            .into(),
        ParamsJudgment {
            failures: v.violations.iter().map(|v| v.to_string()).collect(),
            notes: v.notes,
            flight_time: None,
            terrain_spacing: None,
        },
    ))
}

/// Apply the judgment at the vehicle's parameters: notes on standard
/// error, the flight time when known; `Ok` when the mission may be sent
/// (it passed, or `force` overrides, which is said), else exit 1 with
/// every broken rule. `source` says where the parameters came from.
pub(crate) fn params_gate(
    file: &Path,
    lists: &Lists,
    params: &FlightParams,
    source: &str,
    force: bool,
) -> Result<(), CliError> {
    let (against, j) = judge_params(file, lists, params)?;
    eprintln!("vehicle parameters ({source}): {params}");
    if let Some(t) = &j.flight_time {
        eprintln!(
            "flight time at the vehicle's parameters: {:.1} min, takeoff to landing ({:.0} s)",
            t.total_s() / 60.0,
            t.total_s()
        );
    }
    if let Some(s) = j.terrain_spacing {
        let whose = if params.terrain_spacing.is_some() {
            "the vehicle's TERRAIN_SPACING"
        } else {
            "the mission file's vehicle.terrain_spacing (the parameters do not give TERRAIN_SPACING)"
        };
        eprintln!("terrain-frame legs judged as flown over a {s} m grid: {whose}");
    }
    for n in &j.notes {
        eprintln!("note: {n}");
    }
    if j.failures.is_empty() {
        eprintln!("parameter check passed against {against}");
        return Ok(());
    }
    refuse_unless_forced(
        &j.failures,
        force,
        |n, list| {
            format!(
                "warning: --force: sending {} although the vehicle's parameters ({source}) cannot fly it as planned ({n} broken rule(s)):{list}",
                file.display()
            )
        },
        |n, list| {
            format!(
                "{}: refused: the mission assumes more than the vehicle will do at its parameters ({source}; judged against {against}; {n} broken rule(s)); nothing was sent (--force sends it anyway):{list}",
                file.display()
            )
        },
    )
}
