//! `dhole export PLAN.json --format plan|waypoints|geojson|kml
//! [--firmware ardupilot|px4] [--alt-ref relative|amsl|terrain] -o FILE`,
//! or the vehicle's side of a terrain-frame mission: `--format
//! ardupilot-terrain` (its terrain files) and `--format terrain-targets`
//! (where it aims for each item).
//! The mission as exported (for its firmware and altitude reference) is
//! judged by the one verdict of `dhole check` first; one that fails it is
//! refused (exit 1) and nothing is written.

use super::shared::judge::{firmware_limits, from_plan};
use super::shared::mission_files::plan_options;
use super::CliError;
use anyhow::anyhow;
use clap::{Args as ClapArgs, ValueEnum};
use dhole::frames::Geodetic;
use dhole::mission::fence::export as fence_export;
use dhole::mission::fence::raw::{RawFence, RawRally};
use dhole::mission::formats::plan_json::read_plan_json_mission;
use dhole::mission::formats::{geojson, kml, qgc_plan, wpl};
use dhole::mission::limits::AltitudeReference;
use dhole::mission::lower::{lower, records};
use dhole::mission::model::{MapPoint, Mission};
use dhole::mission::raw::Firmware;
use dhole::mission::validate::validate_mission;
use dhole::mission::{read_bounded_text, write_file};
use dhole::plan::pipeline::{geo_of, plan_mission, recorded_mission};
use dhole::plan::validate_plan_record;
use dhole::plan::verdict;
use dhole::plan::PlanRecord;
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
    /// CSV of where an ArduPilot vehicle aims for each terrain-frame
    /// item: its height above terrain on the vehicle's own terrain grid
    /// (at --grid-spacing and --terrain-placement) shifted by the
    /// reference offset of a vehicle armed at home.
    TerrainTargets,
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
    /// TERRAIN_SPACING). Default: the plan's `vehicle.terrain_spacing`,
    /// else ArduPilot's 100.
    #[arg(long, value_parser = clap::value_parser!(u16).range(1..=i64::from(dhole::mission::limits::MAX_TERRAIN_SPACING_M)))]
    pub grid_spacing: Option<u16>,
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
fn path_geodetic(plan: &PlanRecord, mission: &Mission) -> Vec<Geodetic> {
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
    let plan: PlanRecord = serde_json::from_str(&text).map_err(|e| {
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
    if format == ExportFormat::TerrainTargets {
        return write_terrain_targets(&args, &plan, &mission, &raw);
    }
    // The mission as it is written, for this firmware and altitude
    // reference, is held to the rules `dhole plan` and `dhole check` hold
    // it to (the vehicle's parameters are judged at check and upload).
    let ctx = from_plan(&plan, args.plan.display().to_string())?;
    let verdict = verdict::judge(&mission, &raw, &ctx.against(), None);
    if !verdict.passed() {
        let failures = verdict.failures();
        eprintln!(
            "error: {}: the mission for {firmware:?} with altitudes {} fails its check ({} broken rule(s)); nothing was written:",
            args.plan.display(),
            alt_ref.name(),
            failures.len()
        );
        for f in &failures {
            eprintln!("  {f}");
        }
        return Ok(ExitCode::from(1));
    }
    let mut bytes = Vec::new();
    let io = |e: std::io::Error| CliError::failed(anyhow!("{}: {e}", args.output.display()));
    match format {
        ExportFormat::Plan => qgc_plan::write_plan_with(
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
        ExportFormat::ArdupilotTerrain | ExportFormat::TerrainTargets => {
            unreachable!("written above")
        }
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

/// The vehicle's grid spacing: `--grid-spacing`, else the plan's
/// `vehicle.terrain_spacing` (ArduPilot's default for a plan without it).
fn grid_spacing(args: &Args, plan: &PlanRecord) -> u16 {
    args.grid_spacing.unwrap_or_else(|| {
        plan.vehicle
            .as_ref()
            .map_or(dhole::apterrain::DEFAULT_SPACING_M, |v| v.terrain_spacing)
    })
}

/// `--format terrain-targets`: one CSV row per positioned terrain-frame
/// item of the mission as exported, with the altitude AMSL the vehicle
/// aims for ([`dhole::apterrain::flown::terrain_targets`]); `#` lines
/// before the header say the grid it was computed on. A mission without
/// terrain-frame items is bad input (export it with `--alt-ref terrain`).
fn write_terrain_targets(
    args: &Args,
    plan: &PlanRecord,
    mission: &Mission,
    raw: &dhole::mission::raw::RawMission,
) -> Result<ExitCode, CliError> {
    use std::fmt::Write as _;
    let named =
        |e: &dyn std::fmt::Display| CliError::bad_input(anyhow!("{}: {e}", args.plan.display()));
    if raw.firmware != Firmware::ArduPilot {
        return Err(named(
            &"terrain targets are ArduPilot's (PX4 has no terrain frame); export with --firmware ardupilot",
        ));
    }
    let ground = plan.ground().map_err(|e| named(&e))?;
    let placement = super::shared::terrain::placement_for(args.terrain_placement, plan);
    let spacing = grid_spacing(args, plan);
    let targets =
        dhole::apterrain::flown::terrain_targets(raw, &ground, &mission.anchor, spacing, placement)
            .map_err(|e| named(&e))?;
    if targets.is_empty() {
        return Err(named(
            &"the mission has no terrain-frame items (export with --alt-ref terrain)",
        ));
    }
    let home = mission.anchor.home();
    let mut text = String::new();
    let _ = writeln!(
        text,
        "# terrain targets over the vehicle's {spacing} m grid placed as ArduPilot {placement}, for a vehicle armed at home ({:.7}, {:.7}, {:.2} m AMSL): reference offset {:+.3} m",
        home.lat, home.lon, home.alt_amsl, targets[0].offset
    );
    text.push_str(
        "item,lat,lon,alt_terrain_m,vehicle_terrain_amsl_m,reference_offset_m,target_amsl_m,ground_amsl_m\n",
    );
    for t in &targets {
        let _ = writeln!(
            text,
            "{},{:.7},{:.7},{:.3},{:.3},{:.3},{:.3},{:.3}",
            t.item,
            t.lat,
            t.lon,
            t.alt_terrain,
            t.vehicle_terrain,
            t.offset,
            t.target_amsl,
            t.ground_amsl
        );
    }
    write_file(&args.output, text.as_bytes()).map_err(CliError::bad_input)?;
    println!(
        "wrote {} ({} terrain-frame items, targets over a {spacing} m grid placed as ArduPilot {placement})",
        args.output.display(),
        targets.len()
    );
    Ok(ExitCode::SUCCESS)
}

/// `--format ardupilot-terrain`: the AP_Terrain blocks a vehicle asks for
/// around every positioned item, rally point, fence vertex and home, with
/// the plan's terrain heights AMSL, as per-degree .DAT files in the
/// output directory.
fn write_terrain_files(
    args: &Args,
    plan: &PlanRecord,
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
    positions.extend(fence.circles.iter().map(|c| (c.centre[0], c.centre[1])));
    // The ground the plan was made over: over a DEM the DEM itself, whose
    // gaps and edges leave sub-grids out rather than invent heights.
    let ground = plan
        .ground()
        .map_err(|e| CliError::bad_input(anyhow!("{}: {e}", args.plan.display())))?;
    let source = PlanHeights::of_ground(ground, mission.anchor);
    let placement = super::shared::terrain::placement_for(args.terrain_placement, plan);
    let spacing = grid_spacing(args, plan);
    let blocks: Vec<dat::GridBlock> = dat::blocks_for(&positions, spacing, placement)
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
        spacing,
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
