//! `dhole upload FILE --connect ADDR [--verify]`: put a mission file on a
//! vehicle with the MAVLink mission protocol and, with `--verify`, download
//! it back and compare. Also holds the link options that `download` and
//! `clear` share.

use super::lists::{check_lists, read_lists, ListKind};
use super::CliError;
use clap::{Args as ClapArgs, ValueEnum};
use dhole::link::address::Address;
use dhole::link::driver::{DriverError, GcsConfig, Session, VehicleInfo};
use dhole::link::error::ProtocolError;
use dhole::link::fence_items::{fence_items, rally_items};
use dhole::link::signing::SigningKey;
use dhole::link::transaction::{Event, Timing};
use dhole::link::verify::compare;
use dhole::mission::raw::Firmware;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use mavlink::dialects::ardupilotmega::MavMissionType;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Firmware conventions to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FirmwareArg {
    /// From the vehicle's HEARTBEAT.autopilot.
    Auto,
    /// ArduPilot: home at seq 0.
    Ardupilot,
    /// PX4: no home item.
    Px4,
    /// A plain MAVLink vehicle: no home item.
    Generic,
}

impl FirmwareArg {
    fn firmware(self) -> Option<Firmware> {
        match self {
            FirmwareArg::Auto => None,
            FirmwareArg::Ardupilot => Some(Firmware::ArduPilot),
            FirmwareArg::Px4 => Some(Firmware::Px4),
            FirmwareArg::Generic => Some(Firmware::Generic),
        }
    }
}

/// Most `--busy-retries`.
pub const MAX_BUSY_RETRIES: u8 = 10;

/// Longest `--timeout-ms` and `--wait-ms`: ten minutes.
pub const MAX_TIMEOUT_MS: u64 = 600_000;

/// Options for reaching a vehicle (upload, download, clear).
#[derive(ClapArgs, Debug, Clone)]
pub struct LinkArgs {
    /// Vehicle address: udpin:HOST:PORT, udpout:HOST:PORT, tcpin:HOST:PORT,
    /// tcpout:HOST:PORT or serial:DEVICE:BAUD.
    #[arg(long)]
    pub connect: String,
    /// Firmware conventions (default: from the vehicle's HEARTBEAT).
    #[arg(long, value_enum, default_value = "auto")]
    pub firmware: FirmwareArg,
    /// Our MAVLink system id.
    #[arg(long, default_value_t = 255)]
    pub sysid: u8,
    /// Our MAVLink component id (190 = MAV_COMP_ID_MISSIONPLANNER).
    #[arg(long, default_value_t = 190)]
    pub compid: u8,
    /// Talk to this vehicle system id only (when several are on the link).
    #[arg(long)]
    pub target_system: Option<u8>,
    /// Per-message timeout in milliseconds.
    #[arg(long, default_value_t = 1500)]
    pub timeout_ms: u64,
    /// Re-sends per message before giving up on a silent link; four times
    /// as many while the vehicle's messages (its HEARTBEAT) still arrive.
    #[arg(long, default_value_t = 5)]
    pub retries: u8,
    /// Uploads re-started when the vehicle answers DENIED (busy), with a
    /// back-off of 0.5, 1, 2, 4, 4... s (at most 10).
    #[arg(long, default_value_t = dhole::link::driver::DENIED_RETRIES)]
    pub busy_retries: u8,
    /// How long to wait for the vehicle's first HEARTBEAT, in milliseconds.
    #[arg(long, default_value_t = 5000)]
    pub wait_ms: u64,
    /// MAVLink 2 signing key file: 32 raw bytes or 64 hex characters. With
    /// a key everything we send is signed and only frames signed with it
    /// are accepted.
    #[arg(long)]
    pub signing_key: Option<PathBuf>,
}

impl LinkArgs {
    /// Check the options and build the driver configuration.
    pub fn config(&self) -> Result<GcsConfig, CliError> {
        let address: Address = self.connect.parse().map_err(CliError::bad_input)?;
        if self.timeout_ms == 0 {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "--timeout-ms must be at least 1"
            )));
        }
        if self.busy_retries > MAX_BUSY_RETRIES {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "--busy-retries {}: at most {MAX_BUSY_RETRIES}",
                self.busy_retries
            )));
        }
        if self.timeout_ms > MAX_TIMEOUT_MS || self.wait_ms > MAX_TIMEOUT_MS {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "--timeout-ms and --wait-ms: at most {MAX_TIMEOUT_MS} ms"
            )));
        }
        let signing = match &self.signing_key {
            Some(p) => Some(SigningKey::load(p).map_err(CliError::bad_input)?),
            None => None,
        };
        Ok(GcsConfig {
            address,
            own_system: self.sysid,
            own_component: self.compid,
            target_system: self.target_system,
            firmware: self.firmware.firmware(),
            wait: Duration::from_millis(self.wait_ms),
            timing: Timing {
                timeout: Duration::from_millis(self.timeout_ms),
                retries: self.retries,
            },
            signing,
            busy_retries: self.busy_retries,
        })
    }
}

/// Upload a mission file (.plan, .waypoints or plan.json) to a vehicle.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Mission file: plan.json, .plan or .waypoints.
    pub file: PathBuf,
    #[command(flatten)]
    pub link: LinkArgs,
    /// Download the mission back and compare it with the file.
    #[arg(long)]
    pub verify: bool,
    /// After the upload, stay connected and answer the vehicle's
    /// TERRAIN_REQUEST with the plan's terrain until it has stopped asking
    /// for --terrain-idle seconds.
    #[arg(long)]
    pub serve_terrain: bool,
    /// plan.json with the terrain to serve (default: the file itself if it
    /// is one, or the plan.json beside it).
    #[arg(long, requires = "serve_terrain")]
    pub plan: Option<PathBuf>,
    /// Seconds without a terrain request after which serving ends.
    #[arg(long, default_value_t = 5.0, requires = "serve_terrain")]
    pub terrain_idle: f64,
    #[command(flatten)]
    pub terrain: super::terrain_server::TerrainArgs,
    /// Which lists to send, comma-separated (default: every list the file
    /// carries: mission, fence and rally for .plan and plan.json, the
    /// mission for .waypoints). An empty fence or rally list is sent too,
    /// and clears the vehicle's.
    #[arg(long, value_enum, value_delimiter = ',')]
    pub only: Option<Vec<ListKind>>,
}

/// A tokio runtime for one command.
pub fn runtime() -> Result<tokio::runtime::Runtime, CliError> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| CliError::link(anyhow::anyhow!("cannot start the async runtime: {e}")))
}

/// The exit code a driver error maps to: a refusal is 1, a bad mission 2,
/// silence or a broken link 3.
pub fn driver_error(e: DriverError) -> CliError {
    match e {
        DriverError::Protocol(ProtocolError::Rejected { .. })
        | DriverError::UnreadableItem { .. } => CliError::failed(e),
        DriverError::Items(_) => CliError::bad_input(e),
        _ => CliError::link(e),
    }
}

/// A progress bar on stderr (hidden when stderr is not a terminal) and an
/// event printer for retries.
pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar labelled `what`.
    pub fn new(what: &str) -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
        if let Ok(style) = ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} items") {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(what.to_string());
        Progress { bar }
    }

    /// Show one event.
    pub fn event(&self, e: &Event) {
        match e {
            Event::Progress { done, total } => {
                self.bar.set_length(u64::from(*total));
                self.bar.set_position(u64::from(*done));
            }
            Event::Retry {
                waiting_for,
                attempt,
                of,
            } => {
                self.bar
                    .suspend(|| eprintln!("retry {attempt}/{of}: no {waiting_for} yet"));
            }
            Event::InvalidSequence => {
                self.bar.suspend(|| {
                    eprintln!(
                        "note: the vehicle answered an item with INVALID_SEQUENCE; continuing"
                    )
                });
            }
            Event::Ignored(_) => {}
            Event::Busy { attempt, of, wait } => {
                self.bar.suspend(|| {
                    eprintln!(
                        "retry {attempt}/{of}: the vehicle is busy (MAV_MISSION_DENIED); asking again in {} ms",
                        wait.as_millis()
                    )
                });
            }
        }
    }

    /// Remove the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Tell the user which vehicle we found.
pub fn describe(v: &VehicleInfo) {
    eprintln!(
        "vehicle: system {} component {}, MAV_AUTOPILOT {} ({})",
        v.system,
        v.component,
        v.autopilot,
        match v.firmware {
            Firmware::ArduPilot => "ArduPilot conventions: home at seq 0",
            Firmware::Px4 => "PX4 conventions: no home item",
            Firmware::Generic => "generic MAVLink vehicle: no home item",
        }
    );
}

const PARTIAL: &str = "warning: the vehicle may now hold a partial or broken mission \
(ArduPilot replaces its mission as soon as MISSION_COUNT arrives): upload again, or run `dhole clear`, before flying";

/// The plan.json whose terrain `--serve-terrain` serves.
fn terrain_plan(args: &Args) -> PathBuf {
    if let Some(p) = &args.plan {
        return p.clone();
    }
    if dhole::mission::MissionFormat::from_path(&args.file)
        == Some(dhole::mission::MissionFormat::PlanJson)
    {
        return args.file.clone();
    }
    args.file
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join("plan.json")
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let cfg = args.link.config()?;
    let lists = read_lists(&args.file)?;
    let send = lists.selected(&args.only);
    if !lists.has_geo && send.iter().any(|k| *k != ListKind::Mission) {
        return Err(CliError::bad_input(anyhow::anyhow!(
            "{}: a .waypoints file carries no fence or rally points (use a .plan or plan.json)",
            args.file.display()
        )));
    }
    check_lists(&args.file, &lists, &send)?;
    let mission = lists.mission.clone();
    // Everything the terrain step needs is checked before anything is sent.
    let heights = if args.serve_terrain {
        if !(args.terrain_idle.is_finite() && args.terrain_idle > 0.0) {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "--terrain-idle {}: expected a positive number of seconds",
                args.terrain_idle
            )));
        }
        Some(super::terrain_server::heights_of(&terrain_plan(&args))?)
    } else {
        None
    };
    let rt = runtime()?;
    rt.block_on(async {
        let mut session = Session::open(&cfg).await.map_err(driver_error)?;
        // The fence and rally lists for this vehicle's firmware, refused
        // before anything is sent if the firmware cannot take them.
        let firmware = session.vehicle().firmware;
        let bad = |e: &dyn std::fmt::Display| {
            CliError::bad_input(anyhow::anyhow!(
                "{}: {e}; nothing was uploaded",
                args.file.display()
            ))
        };
        let mut others = Vec::new();
        let explicit = args.only.is_some();
        let mut send = send.clone();
        if session.mavlink1() && send.iter().any(|k| *k != ListKind::Mission) {
            if explicit {
                return Err(CliError::bad_input(anyhow::anyhow!(
                    "the vehicle speaks MAVLink 1, whose frames carry no mission_type: its fence and rally lists cannot be addressed; nothing was uploaded"
                )));
            }
            eprintln!("note: the vehicle speaks MAVLink 1, whose frames carry no mission_type: sending the mission only");
            send.retain(|k| *k == ListKind::Mission);
        }
        if send.contains(&ListKind::Fence) {
            let items = fence_items(&lists.fence, firmware).map_err(|e| bad(&e))?;
            others.push((
                ListKind::Fence,
                MavMissionType::MAV_MISSION_TYPE_FENCE,
                items,
            ));
        }
        if send.contains(&ListKind::Rally) {
            let items = rally_items(&lists.rally, firmware).map_err(|e| bad(&e))?;
            others.push((
                ListKind::Rally,
                MavMissionType::MAV_MISSION_TYPE_RALLY,
                items,
            ));
        }
        let mut code = ExitCode::SUCCESS;
        if send.contains(&ListKind::Mission) {
            code = upload_and_verify(&args, &mission, &mut session).await?;
        } else {
            describe(&session.vehicle());
        }
        for (kind, t, items) in others {
            upload_list(&args, kind, t, &items, explicit, &mut session).await?;
        }
        if let Some(heights) = heights {
            let until = dhole::link::terrain_driver::ServeUntil {
                idle: Some(Duration::from_secs_f64(args.terrain_idle)),
            };
            super::terrain_server::serve(&mut session, heights, &args.terrain, until).await?;
        }
        Ok(code)
    })
}

/// Upload one fence or rally list and, with `--verify`, read it back and
/// compare (exit 1 on a difference).
async fn upload_list(
    args: &Args,
    kind: ListKind,
    mission_type: MavMissionType,
    items: &[dhole::mission::raw::RawItem],
    explicit: bool,
    session: &mut Session,
) -> Result<(), CliError> {
    let name = kind.name();
    let system = session.vehicle().system;
    let progress = Progress::new(name);
    let result = session
        .upload_list(items, mission_type, &mut |e| progress.event(e))
        .await;
    progress.finish();
    let confirmed = match result {
        Ok(_) => {
            println!("{name}: uploaded {} items to system {system}", items.len());
            true
        }
        Err(DriverError::Protocol(e @ ProtocolError::Unconfirmed { .. })) => {
            eprintln!("warning: {name}: {e}; downloading the list to check");
            false
        }
        // An empty list for a vehicle that keeps none: nothing to do.
        Err(e) if super::lists::unsupported(&e) && items.is_empty() && !explicit => {
            eprintln!("note: the vehicle keeps no {name} list (MAV_MISSION_UNSUPPORTED); the file has none");
            return Ok(());
        }
        Err(e) => return Err(driver_error(e)),
    };
    if !args.verify && confirmed {
        return Ok(());
    }
    let progress = Progress::new(&format!("verify {name}"));
    let back = session
        .download_list(mission_type, &mut |e| progress.event(e))
        .await;
    progress.finish();
    let back = back.map_err(driver_error)?;
    let as_list = |items: Vec<dhole::mission::raw::RawItem>| dhole::mission::raw::RawMission {
        firmware: Firmware::Generic,
        home: None,
        items,
    };
    let diffs = compare(&as_list(items.to_vec()), &as_list(back));
    if !diffs.is_empty() {
        for d in &diffs {
            eprintln!("mismatch: {name}: {d}");
        }
        return Err(CliError::failed(anyhow::anyhow!(
            "verify failed: {} difference(s) between the {name} of {} and the vehicle's",
            diffs.len(),
            args.file.display()
        )));
    }
    if !confirmed {
        println!(
            "{name}: uploaded {} items to system {system} (confirmed by download)",
            items.len()
        );
    }
    println!(
        "verified {name}: the vehicle holds the {} items sent",
        items.len()
    );
    Ok(())
}

async fn upload_and_verify(
    args: &Args,
    mission: &dhole::mission::raw::RawMission,
    session: &mut Session,
) -> Result<ExitCode, CliError> {
    let mission = mission.clone();
    {
        let vehicle = session.vehicle();
        describe(&vehicle);
        if mission.firmware != vehicle.firmware && mission.firmware != Firmware::Generic {
            eprintln!(
                "warning: {} is written for {:?} but the vehicle gets {:?} conventions",
                args.file.display(),
                mission.firmware,
                vehicle.firmware
            );
        }
        let progress = Progress::new("upload");
        let result = session.upload(&mission, &mut |e| progress.event(e)).await;
        progress.finish();
        let home = if vehicle.firmware == Firmware::ArduPilot {
            " (plus ArduPilot's home at seq 0)"
        } else {
            ""
        };
        let confirmed = match result {
            Ok(uploaded) => {
                let opaque = if uploaded.opaque_id != 0 {
                    format!(", opaque_id {}", uploaded.opaque_id)
                } else {
                    String::new()
                };
                println!(
                    "uploaded {} items{home} to system {}{opaque}",
                    mission.items.len(),
                    vehicle.system
                );
                if !args.verify {
                    return Ok(ExitCode::SUCCESS);
                }
                true
            }
            Err(e @ DriverError::Items(_)) => return Err(driver_error(e)),
            // Every item went out but the ACK never came: download and see.
            Err(DriverError::Protocol(e @ ProtocolError::Unconfirmed { .. })) => {
                eprintln!("warning: {e}; downloading the mission to check");
                false
            }
            Err(e) => {
                eprintln!("{PARTIAL}");
                return Err(driver_error(e));
            }
        };
        let progress = Progress::new("verify");
        let result = session.download(&mut |e| progress.event(e)).await;
        progress.finish();
        let (stored, opaque_id) = result.map_err(|e| {
            if confirmed {
                eprintln!("warning: the upload was accepted but could not be verified");
            } else {
                eprintln!("{PARTIAL}");
            }
            driver_error(e)
        })?;
        if !confirmed && compare(&mission, &stored).is_empty() {
            println!(
                "uploaded {} items{home} to system {} (confirmed by download)",
                mission.items.len(),
                vehicle.system
            );
        }
        let diffs = compare(&mission, &stored);
        if diffs.is_empty() {
            let opaque = if opaque_id != 0 {
                format!(" (opaque_id {opaque_id})")
            } else {
                String::new()
            };
            println!(
                "verified: the vehicle holds the {} items sent{opaque}",
                mission.items.len()
            );
            Ok(ExitCode::SUCCESS)
        } else {
            for d in &diffs {
                eprintln!("mismatch: {d}");
            }
            eprintln!("{PARTIAL}");
            Err(CliError::failed(anyhow::anyhow!(
                "verify failed: {} difference(s) between {} and the vehicle's mission",
                diffs.len(),
                args.file.display()
            )))
        }
    }
}
