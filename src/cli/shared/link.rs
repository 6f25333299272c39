//! What the link commands (upload, download, clear, terrain-server) share:
//! the options for reaching a vehicle, the tokio runtime, the progress
//! display, and how a driver error becomes an exit code.

use crate::cli::CliError;
use clap::{Args as ClapArgs, ValueEnum};
use dhole::link::address::Address;
use dhole::link::error::ProtocolError;
use dhole::link::gcs::driver::{DriverError, GcsConfig, VehicleInfo};
use dhole::link::gcs::transaction::{Event, Timing};
use dhole::link::signing::SigningKey;
use dhole::mission::raw::Firmware;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::PathBuf;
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
    #[arg(long, default_value_t = dhole::link::gcs::driver::DENIED_RETRIES)]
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
        | DriverError::Protocol(ProtocolError::TooManyItems { .. })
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
            Event::NoSpace { waited, wait } => {
                self.bar.suspend(|| {
                    eprintln!(
                        "the vehicle has no room (MAV_MISSION_NO_SPACE), as right after it boots; asking again in {} ms ({} s of {} s waited)",
                        wait.as_millis(),
                        waited.as_secs(),
                        dhole::link::gcs::driver::NO_SPACE_WINDOW.as_secs()
                    )
                });
            }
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
