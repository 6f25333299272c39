//! `dhole export PLAN.json --format plan|waypoints|geojson|kml
//! [--firmware ardupilot|px4] [--alt-ref relative|amsl|terrain] -o FILE`,
//! and the mission step of `dhole plan` (sample, repair, check, write
//! mission.plan and mission.waypoints next to plan.json).

use super::CliError;
use anyhow::anyhow;
use clap::{Args as ClapArgs, ValueEnum};
use dhole::config::MissionConfig;
use dhole::frames::Geodetic;
use dhole::mission::geofence::{RawFence, RawRally};
use dhole::mission::limits::AltitudeReference;
use dhole::mission::lower::{lower, records};
use dhole::mission::model::{Anchor, MapPoint, Mission};
use dhole::mission::plan_json::read_plan_json_mission;
use dhole::mission::raw::{Firmware, RawHome};
use dhole::mission::validate::validate_mission;
use dhole::mission::{fence_export, geojson, kml, plan_file, read_bounded_text, wpl, write_file};
use dhole::plan::pipeline::{anchor_for, plan_mission, recorded_mission, PlannedMission};
use dhole::plan::validate_plan_record;
use dhole::plan::PlanFile;
use dhole::terrain::Surface;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Output formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// QGroundControl .plan.
    Plan,
    /// QGC WPL 110 .waypoints (Mission Planner).
    Waypoints,
    /// GeoJSON (path, legs, items).
    Geojson,
    /// KML with absolute altitudes.
    Kml,
    /// ArduPilot terrain files (per-degree .DAT of AP_Terrain) into the
    /// directory given by -o, for a vehicle's SD card `terrain/` folder.
    ArdupilotTerrain,
}

/// Autopilot the items are written for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFirmware {
    /// ArduPilot: TAKEOFF first, home row.
    Ardupilot,
    /// PX4: RTL/DO items in MAV_FRAME_MISSION, no terrain frame.
    Px4,
}

/// Export the mission of a plan.json as a mission or GIS file.
#[derive(ClapArgs)]
pub struct Args {
    /// plan.json written by `dhole plan`.
    pub plan: PathBuf,
    /// Output format (default: from the output file's extension).
    #[arg(long, value_enum)]
    pub format: Option<ExportFormat>,
    /// Firmware (default: the one the plan's mission was made for).
    #[arg(long, value_enum)]
    pub firmware: Option<ExportFirmware>,
    /// Altitude reference of the position items (default: the plan's).
    #[arg(long, value_enum)]
    pub alt_ref: Option<AltitudeReference>,
    /// Output file (a directory for ardupilot-terrain).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Grid spacing of ardupilot-terrain files, metres (the vehicle's
    /// TERRAIN_SPACING; ArduPilot's default is 100).
    #[arg(long, default_value_t = dhole::apterrain::DEFAULT_SPACING_M, value_parser = clap::value_parser!(u16).range(1..))]
    pub grid_spacing: u16,
    /// How the vehicle places its terrain grid, for ardupilot-terrain:
    /// "4.1" for ArduPilot 4.1 and later, "pre-4.1" for older firmware
    /// (a block placed the other way is not found by the vehicle).
    /// Default: the plan's `vehicle.terrain_placement`, else 4.1.
    #[arg(long, value_enum)]
    pub terrain_placement: Option<dhole::apterrain::Placement>,
}

fn format_of(path: &Path) -> Option<ExportFormat> {
    match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
        "plan" => Some(ExportFormat::Plan),
        "waypoints" => Some(ExportFormat::Waypoints),
        "geojson" => Some(ExportFormat::Geojson),
        "kml" => Some(ExportFormat::Kml),
        _ => None,
    }
}

/// The plan's spline samples as WGS84 positions.
fn path_geodetic(plan: &PlanFile, mission: &Mission) -> Vec<Geodetic> {
    plan.path
        .iter()
        .map(|&p| mission.anchor.to_geodetic(MapPoint::from_array(p)))
        .collect()
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let format = args
        .format
        .or_else(|| format_of(&args.output))
        .ok_or_else(|| {
            CliError::bad_input(anyhow!(
                "{}: cannot tell the format from the extension; pass --format",
                args.output.display()
            ))
        })?;
    let text = read_bounded_text(&args.plan).map_err(CliError::bad_input)?;
    let plan: PlanFile = serde_json::from_str(&text).map_err(|e| {
        CliError::bad_input(anyhow!(
            "{}: line {}, column {}: {e}",
            args.plan.display(),
            e.line(),
            e.column()
        ))
    })?;
    validate_plan_record(&plan)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", args.plan.display())))?;
    let home = plan.home.ok_or_else(|| {
        CliError::bad_input(anyhow!(
            "{}: key `home`: missing; add a [home] section to the mission file and plan again",
            args.plan.display()
        ))
    })?;
    let vehicle = plan.vehicle.clone().unwrap_or_default();
    let firmware = match args.firmware {
        Some(ExportFirmware::Ardupilot) => Firmware::ArduPilot,
        Some(ExportFirmware::Px4) => Firmware::Px4,
        None => plan.firmware.unwrap_or(vehicle.firmware),
    };
    let alt_ref = args
        .alt_ref
        .or(plan.mission_check.as_ref().map(|c| c.alt_ref))
        .unwrap_or(vehicle.alt_ref);
    let named =
        |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", args.plan.display()));

    // The mission as plan.json recorded it, or made afresh from the spline
    // for a plan written without one.
    let mission = if plan.waypoints.is_some() {
        let raw = read_plan_json_mission(&text).map_err(|e| named(&e))?;
        recorded_mission(&plan, &raw, home).map_err(|e| named(&e))?
    } else {
        plan_mission(&plan, home, &vehicle, firmware, alt_ref)
            .map_err(|e| named(&e))?
            .mission
    };
    let raw = lower(&mission, firmware, alt_ref).map_err(|e| named(&e))?;
    validate_mission(&raw).map_err(|e| named(&e))?;
    let recs = records(&mission, &raw);
    let (fence, rally) = geo_of(&plan, &mission.anchor);
    firmware_limits(&fence, &rally, firmware, &args.plan.display().to_string())?;
    if format == ExportFormat::ArdupilotTerrain {
        return write_terrain_files(&args, &plan, &mission, &rally, &fence);
    }
    let mut bytes = Vec::new();
    let io = |e: std::io::Error| CliError::failed(anyhow!("{}: {e}", args.output.display()));
    match format {
        ExportFormat::Plan => plan_file::write_plan_with(
            &mut bytes,
            &raw,
            &plan_options(vehicle.cruise_speed),
            &fence,
            &rally,
        )
        .map_err(|e| CliError::failed(anyhow!("{}: {e}", args.output.display())))?,
        ExportFormat::Waypoints => wpl::write_wpl(&mut bytes, &raw).map_err(io)?,
        ExportFormat::Geojson => {
            let mut fc = geojson::feature_collection(home, &recs, &path_geodetic(&plan, &mission));
            fc.features
                .extend(fence_export::features(&fence, &rally, home));
            serde_json::to_writer_pretty(&mut bytes, &fc)
                .map_err(|e| io(std::io::Error::other(e)))?;
            bytes.push(b'\n');
        }
        ExportFormat::Kml => kml::write_kml_with(
            &mut bytes,
            &plan.mission,
            home,
            &recs,
            &path_geodetic(&plan, &mission),
            &fence,
            &rally,
        )
        .map_err(io)?,
        ExportFormat::ArdupilotTerrain => unreachable!("written above"),
    }
    write_file(&args.output, &bytes).map_err(CliError::bad_input)?;
    println!(
        "wrote {} ({} items, {:?}, altitudes {})",
        args.output.display(),
        raw.items.len(),
        firmware,
        alt_ref.name()
    );
    Ok(ExitCode::SUCCESS)
}

/// `--format ardupilot-terrain`: the AP_Terrain blocks a vehicle asks for
/// around every positioned item, rally point, fence vertex and home, with
/// the plan's terrain heights AMSL, as per-degree .DAT files in the
/// output directory.
fn write_terrain_files(
    args: &Args,
    plan: &PlanFile,
    mission: &Mission,
    rally: &[RawRally],
    fence: &RawFence,
) -> Result<ExitCode, CliError> {
    use dhole::apterrain::dat;
    use dhole::apterrain::ground::PlanHeights;
    let mut positions: Vec<(f64, f64)> = mission
        .items
        .iter()
        .filter_map(|i| i.position())
        .map(|p| {
            let g = mission.anchor.to_geodetic(p.map);
            (g.lat_deg, g.lon_deg)
        })
        .collect();
    let home = mission.anchor.home();
    positions.push((home.lat, home.lon));
    positions.extend(rally.iter().map(|r| (r.lat, r.lon)));
    positions.extend(
        fence
            .polygons
            .iter()
            .flat_map(|p| p.vertices.iter().map(|v| (v[0], v[1]))),
    );
    positions.extend(fence.circles.iter().map(|c| (c.center[0], c.center[1])));
    // The ground the plan was made over: over a DEM the DEM itself, whose
    // gaps and edges leave sub-grids out rather than invent heights.
    let ground = plan
        .ground()
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", args.plan.display())))?;
    let source = PlanHeights::of_ground(ground, mission.anchor);
    let placement = super::terrain_server::placement_for(args.terrain_placement, plan);
    let blocks: Vec<dat::GridBlock> = dat::blocks_for(&positions, args.grid_spacing, placement)
        .into_iter()
        .map(|id| dat::GridBlock::fill(id, &source))
        .collect();
    let missing: u32 = blocks
        .iter()
        .map(|b| dhole::apterrain::SUBGRIDS - b.bitmap.count_ones())
        .sum();
    std::fs::create_dir_all(&args.output).map_err(|e| {
        CliError::bad_input(anyhow!(
            "{}: cannot create directory: {e}",
            args.output.display()
        ))
    })?;
    for (name, bytes) in dat::files(&blocks) {
        let path = args.output.join(&name);
        write_file(&path, &bytes).map_err(CliError::bad_input)?;
        println!("wrote {} ({} bytes)", path.display(), bytes.len());
    }
    let full = blocks.iter().filter(|b| b.complete()).count();
    println!(
        "terrain          {} blocks of 28 x 32 points at {} m spacing ({} complete), placed as ArduPilot {}, heights AMSL from {}",
        blocks.len(),
        args.grid_spacing,
        full,
        placement,
        source.describe()
    );
    if missing > 0 {
        println!(
            "terrain gaps     {missing} sub-grid(s) of 4 x 4 points left out: the ground data does not cover them; \
             the vehicle asks a ground station for them (dhole terrain-server)"
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The plan's fence and rally points in WGS84 through `anchor` (an empty
/// fence and no rally points when the plan has none).
pub(super) fn geo_of(plan: &PlanFile, anchor: &Anchor) -> (RawFence, Vec<RawRally>) {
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

/// Refuse (exit 2) a fence or rally list the mission's firmware would
/// refuse at upload; `what` (the file) is what the message names.
pub(super) fn firmware_limits(
    fence: &RawFence,
    rally: &[RawRally],
    firmware: Firmware,
    what: &str,
) -> Result<(), CliError> {
    dhole::link::fence_items::check_firmware_limits(fence, rally, firmware).map_err(|e| {
        CliError::bad_input(anyhow!(
            "{what}: {e} (mission firmware {firmware:?}: an upload would be refused)"
        ))
    })
}

/// Refuse (exit 2), before planning, a mission file whose fence or rally
/// points its firmware (`vehicle.firmware`) would refuse at upload.
pub(super) fn check_firmware_limits(
    cfg: &MissionConfig,
    terrain: &dyn Surface,
    file: &Path,
) -> Result<(), CliError> {
    let Some(h) = cfg.home else {
        // No home, no mission: nothing is written for a vehicle.
        return Ok(());
    };
    let named = |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", file.display()));
    let home = RawHome {
        lat: h.lat,
        lon: h.lon,
        alt_amsl: h.alt_amsl,
    };
    let anchor = anchor_for(cfg.start, terrain, home).map_err(|e| named(&e))?;
    let fence = cfg
        .fence()
        .map_err(|e| named(&e))?
        .map(|f| RawFence::from_fence(&f, &anchor))
        .unwrap_or_default();
    let rally: Vec<RawRally> = dhole::mission::fence::rally_points(&cfg.rally, None)
        .map_err(|e| named(&e))?
        .iter()
        .map(|r| RawRally::from_point(r, &anchor))
        .collect();
    firmware_limits(
        &fence,
        &rally,
        cfg.vehicle.firmware,
        &file.display().to_string(),
    )
}

/// Refuse a mission file whose rally points sit less than h_safe above
/// the ground (the exact ground, DEM or Gaussian: it exists only once the
/// world is made).
pub(super) fn check_rally(
    cfg: &MissionConfig,
    terrain: &dyn Surface,
    file: &Path,
) -> Result<(), CliError> {
    let rally = dhole::mission::fence::rally_points(&cfg.rally, None)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", file.display())))?;
    let ground = |x: f64, y: f64| terrain.height(x, y);
    dhole::mission::fence::check_rally_clearance(&rally, &ground, cfg.planner.h_safe)
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", file.display())))
}

/// .plan settings for a vehicle cruising at `speed` m/s: QGroundControl
/// estimates a multirotor's flight time from hoverSpeed.
fn plan_options(speed: f64) -> plan_file::PlanOptions {
    plan_file::PlanOptions {
        cruise_speed: speed,
        hover_speed: speed,
        ground_station: "dhole".to_string(),
    }
}

/// What the mission step of `dhole plan` produced.
pub(super) struct PlanMission {
    planned: PlannedMission,
    /// Fence and rally rules the mission breaks.
    fenced: Vec<dhole::mission::fence_check::FenceViolation>,
    /// The fence it was held to.
    fence: Option<dhole::mission::fence::Fence>,
    /// Rally points.
    rally: usize,
    /// mission.plan and mission.waypoints, for the caller to write.
    pub(super) files: Vec<(PathBuf, Vec<u8>)>,
    cruise_speed: f64,
    params: dhole::mission::vehicle_params::FlightParams,
    /// The judgment at `params` (the rules `dhole upload` refuses a
    /// mission by, [`dhole::mission::vehicle_check`]), when they came from
    /// a parameter file.
    params_verdict: Option<dhole::mission::vehicle_check::ParamsVerdict>,
    /// The parameter file, for messages.
    params_file: Option<PathBuf>,
}

/// The mission step of `dhole plan`: when the mission file has a home,
/// make the mission from the optimised spline, record it in `record`
/// (plan.json), judge its rally points over `terrain` (the exact ground),
/// and give mission.plan and mission.waypoints for `out`. With
/// `params_file` (where `params` were read from), the mission is also
/// judged at those parameters as `dhole upload` judges it at the
/// vehicle's: its broken rules fail the mission like the check's.
pub(super) fn mission_for_plan(
    cfg: &MissionConfig,
    record: &mut PlanFile,
    terrain: &dyn Surface,
    out: &Path,
    params: &dhole::mission::vehicle_params::FlightParams,
    params_file: Option<&Path>,
) -> Result<Option<PlanMission>, CliError> {
    let Some(h) = cfg.home else { return Ok(None) };
    let home = RawHome {
        lat: h.lat,
        lon: h.lon,
        alt_amsl: h.alt_amsl,
    };
    let v = &cfg.vehicle;
    let planned =
        dhole::plan::pipeline::plan_mission_with(record, home, v, v.firmware, v.alt_ref, params)
            .map_err(CliError::bad_input)?;
    // The planner's own items pass the same gate as a file's.
    validate_mission(&planned.raw).map_err(|e| {
        CliError::bad_input(anyhow!("the planned mission for {}: {e}", out.display()))
    })?;
    planned.record_in(record, v);
    let plan_path = out.join("mission.plan");
    let mut plan_bytes = Vec::new();
    let (fence, rally) = geo_of(record, &planned.mission.anchor);
    plan_file::write_plan_with(
        &mut plan_bytes,
        &planned.raw,
        &plan_options(v.cruise_speed),
        &fence,
        &rally,
    )
    .map_err(|e| CliError::failed(anyhow!("{}: {e}", plan_path.display())))?;
    let wpl_path = out.join("mission.waypoints");
    let mut wpl_bytes = Vec::new();
    wpl::write_wpl(&mut wpl_bytes, &planned.raw)
        .map_err(|e| CliError::failed(anyhow!("{}: {e}", wpl_path.display())))?;
    let ground = |x: f64, y: f64| terrain.height(x, y);
    let mut fenced = record
        .fence
        .as_ref()
        .map(|f| dhole::mission::fence_check::check_fence(&planned.mission, f))
        .unwrap_or_default();
    fenced.extend(dhole::mission::fence_check::check_rally(
        &record.rally,
        record.fence.as_ref(),
        &ground,
        record.settings.h_safe,
    ));
    let params_verdict = params_file.map(|_| {
        dhole::mission::vehicle_check::judge(&planned.raw, &planned.mission, v, params, true)
    });
    Ok(Some(PlanMission {
        fenced,
        fence: record.fence.clone(),
        rally: record.rally.len(),
        planned,
        files: vec![(plan_path, plan_bytes), (wpl_path, wpl_bytes)],
        cruise_speed: v.cruise_speed,
        params: params.clone(),
        params_verdict,
        params_file: params_file.map(Path::to_path_buf),
    }))
}

impl PlanMission {
    /// The warning for a mission above the firmware's usual room when
    /// the vehicle's own is not given (see `dhole::mission::capacity`).
    pub(super) fn capacity_warning(
        &self,
        vehicle: &dhole::mission::limits::VehicleConfig,
    ) -> Option<String> {
        dhole::mission::capacity::capacity_warning(&self.planned.raw, vehicle)
    }

    /// Whether the mission as written passes the check.
    pub(super) fn passed(&self) -> bool {
        self.planned.check.passed() && self.fenced.is_empty() && self.params_broken().is_empty()
    }

    /// The rules broken at the parameter file's values.
    fn params_broken(&self) -> &[dhole::mission::check::Violation] {
        self.params_verdict
            .as_ref()
            .map_or(&[], |v| v.violations.as_slice())
    }

    /// Every rule the mission as written breaks, one line each: the
    /// check's violations, the fence and rally ones, then those at the
    /// parameter file's values.
    pub(super) fn failures(&self) -> Vec<String> {
        let check = self.planned.check.violations.iter().map(|v| v.to_string());
        let file = self
            .params_file
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        check
            .chain(self.fenced.iter().map(|v| v.to_string()))
            .chain(
                self.params_broken().iter().map(|v| {
                    format!("{v} (parameters from {file}: `dhole upload` would refuse it)")
                }),
            )
            .collect()
    }

    /// The mission lines of `dhole plan`'s summary.
    pub(super) fn print(&self, out: &mut dyn Write) -> std::io::Result<()> {
        let p = &self.planned;
        let waypoints = p.sampled.points.len();
        writeln!(
            out,
            "mission          {} items, {} waypoints from start to goal, chord error <= {:.2} m, lift {:.2} m max ({:.2} m total)",
            p.raw.items.len(),
            waypoints,
            p.sampled.max_chord_error,
            p.repair.max_lift(),
            p.repair.total_lift()
        )?;
        if p.sampled.cut > 0 {
            writeln!(
                out,
                "turn-backs       {} waypoint(s) cut where the path turned by more than the turn limit",
                p.sampled.cut
            )?;
        }
        if let Some(slowest) = p.slowed.iter().map(|s| s.1).reduce(f64::min) {
            writeln!(
                out,
                "steep legs       {} flown below cruise speed (DO_CHANGE_SPEED, slowest {:.1} m/s)",
                p.slowed.len(),
                slowest
            )?;
        }
        for u in &p.repair.unresolved {
            writeln!(out, "repair failed    {u}")?;
        }
        super::check::print_track(out, &p.raw, self.cruise_speed)?;
        super::vehicle_params::print_flight_time(
            out,
            &p.flight_time,
            &self.params,
            self.params_file.as_deref(),
        )?;
        if let (Some(v), Some(file)) = (&self.params_verdict, &self.params_file) {
            for n in &v.notes {
                writeln!(out, "params note      {n}")?;
            }
            for b in &v.violations {
                writeln!(out, "params refused   {b}")?;
            }
            if v.violations.is_empty() {
                writeln!(
                    out,
                    "params           passed at {}: `dhole upload` would send it to a vehicle with these parameters",
                    file.display()
                )?;
            }
        }
        if let Some(f) = &self.fence {
            writeln!(out, "{}", super::check::fence_line(f, self.rally))?;
        }
        for v in &self.fenced {
            writeln!(out, "{v}")?;
        }
        super::check::print_report(out, &p.check, self.fenced.len())?;
        let names: Vec<String> = self
            .files
            .iter()
            .map(|(f, _)| f.display().to_string())
            .collect();
        writeln!(out, "wrote            {}", names.join(", "))
    }
}
