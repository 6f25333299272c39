//! `dhole mock-autopilot --listen ADDR`: a mock ArduPilot or PX4 vehicle
//! for trying uploads without hardware, and for the integration tests. The
//! first line on stdout is `listening on ADDR` with the bound address (the
//! OS-assigned port filled in when PORT is 0).

use super::CliError;
use clap::{Args as ClapArgs, ValueEnum};
use dhole::link::address::Address;
use dhole::link::error::{parse_result, result_name};
use dhole::link::signing::{SignerState, SigningKey};
use dhole::link::vehicle::mock::{Faults, MockConfig, MockVehicle, Personality};
use dhole::link::vehicle::mock_runner::{serve, ServeOptions};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

/// Which autopilot to imitate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PersonalityArg {
    /// ArduPilot (ArduCopter).
    Ardupilot,
    /// PX4.
    Px4,
}

/// Run a mock autopilot that speaks the mission protocol.
#[derive(ClapArgs, Debug)]
pub struct Args {
    /// Address to serve on: udpin:HOST:PORT, tcpin:HOST:PORT (PORT 0 = any),
    /// udpout:, tcpout: or serial:DEVICE:BAUD.
    #[arg(long)]
    pub listen: String,
    /// Autopilot personality.
    #[arg(long, value_enum, default_value = "ardupilot")]
    pub firmware: PersonalityArg,
    /// Vehicle system id.
    #[arg(long, default_value_t = 1)]
    pub sysid: u8,
    /// Probability that a message (either direction) is lost.
    #[arg(long, default_value_t = 0.0)]
    pub loss: f64,
    /// Probability that a sent message is duplicated.
    #[arg(long, default_value_t = 0.0)]
    pub duplicate: f64,
    /// Delay each sent message by a uniform 0..=D ms (reorders them).
    #[arg(long, default_value_t = 0)]
    pub delay_ms: u64,
    /// Reject the upload of this item (seq as on the wire; ArduPilot's home is 0).
    #[arg(long)]
    pub reject_seq: Option<u16>,
    /// MAV_MISSION_RESULT for --reject-seq, e.g. MAV_MISSION_INVALID_PARAM5_X.
    #[arg(long, requires = "reject_seq", default_value = "MAV_MISSION_ERROR")]
    pub result: String,
    /// Lose the ACK that ends each accepted upload (the GCS must settle it otherwise).
    #[arg(long)]
    pub lose_final_ack: bool,
    /// Store paramN of every NAV_WAYPOINT as VALUE instead of what was
    /// sent (N in 1..=4, e.g. `2=50`), and still accept the upload: a
    /// vehicle that only `dhole upload --verify` can catch.
    #[arg(long, value_name = "N=VALUE")]
    pub alter_param: Option<String>,
    /// Refuse every upload with MAV_MISSION_NO_SPACE for this long after
    /// start, as ArduPilot does for a moment after it boots.
    #[arg(long, default_value_t = 0, value_name = "MS")]
    pub no_space_ms: u64,
    /// Answer PARAM_REQUEST_READ for NAME with VALUE (the firmware's
    /// units, e.g. `WPNAV_SPEED_UP=150`) instead of the firmware's default;
    /// repeatable.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Seed for the fault injection.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Write the held mission as .plan (or .waypoints) here after each accepted upload or clear.
    #[arg(long)]
    pub store: Option<PathBuf>,
    /// MAVLink 2 signing key file (32 raw bytes or 64 hex characters); sign what we send.
    #[arg(long)]
    pub signing_key: Option<PathBuf>,
    /// Ignore unsigned messages (needs --signing-key). Wrongly signed and
    /// replayed messages are ignored whenever a key is given.
    #[arg(long, requires = "signing_key")]
    pub require_signing: bool,
    /// Terrain mode: once a terrain-frame mission is stored, ask for its
    /// terrain with TERRAIN_REQUEST at this grid spacing (metres), as
    /// ArduPilot does, and print `terrain complete: ...` when it has it all.
    /// The mock's TERRAIN_SPACING parameter is this spacing.
    #[arg(long, value_name = "SPACING_M", value_parser = clap::value_parser!(u16).range(1..))]
    pub request_terrain: Option<u16>,
    /// File that keeps the signing timestamps across restarts, so a replay
    /// of frames accepted before a restart is still refused (default, with
    /// --store FILE: FILE.signing beside it; without either, nothing is
    /// kept and a restart accepts replays up to a minute old).
    #[arg(long, requires = "signing_key")]
    pub signing_state: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let address: Address = args.listen.parse().map_err(CliError::bad_input)?;
    for (name, p) in [("--loss", args.loss), ("--duplicate", args.duplicate)] {
        if !(0.0..=1.0).contains(&p) {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "{name} {p}: expected a probability in [0, 1]"
            )));
        }
    }
    let reject = match args.reject_seq {
        None => None,
        Some(seq) => {
            let r = parse_result(&args.result).ok_or_else(|| {
                CliError::bad_input(anyhow::anyhow!(
                    "--result {}: not a MAV_MISSION_RESULT name or number",
                    args.result
                ))
            })?;
            Some((seq, r))
        }
    };
    let alter_param = match &args.alter_param {
        None => None,
        Some(spec) => Some(parse_alter(spec).map_err(|reason| {
            CliError::bad_input(anyhow::anyhow!("--alter-param {spec}: {reason}"))
        })?),
    };
    let mut params = Vec::new();
    for spec in &args.params {
        let parsed = spec.split_once('=').and_then(|(n, v)| {
            let n = n.trim();
            let v: f32 = v.trim().parse().ok()?;
            let ok = !n.is_empty()
                && n.len() <= 16
                && n.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && v.is_finite();
            ok.then(|| (n.to_ascii_uppercase(), v))
        });
        params.push(parsed.ok_or_else(|| {
            CliError::bad_input(anyhow::anyhow!(
                "--param {spec}: expected NAME=VALUE (a parameter name of 1 to 16 letters, digits and `_`, and a finite number)"
            ))
        })?);
    }
    // The grid the mock asks its terrain at is its TERRAIN_SPACING, as on
    // the vehicle: --request-terrain sets the parameter unless --param
    // gives it, and the two may not disagree.
    if let Some(spacing) = args.request_terrain {
        match params.iter().find(|(n, _)| n == "TERRAIN_SPACING") {
            Some((_, v)) if *v != f32::from(spacing) => {
                return Err(CliError::bad_input(anyhow::anyhow!(
                    "--request-terrain {spacing} and --param TERRAIN_SPACING={v} disagree: the vehicle asks for its terrain at its TERRAIN_SPACING"
                )));
            }
            Some(_) => {}
            None => params.push(("TERRAIN_SPACING".to_string(), f32::from(spacing))),
        }
    }
    if let Some(store) = &args.store {
        let ext = store.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !matches!(ext, "plan" | "waypoints") {
            return Err(CliError::bad_input(anyhow::anyhow!(
                "--store {}: must be a .plan or .waypoints file",
                store.display()
            )));
        }
    }
    let signing = match &args.signing_key {
        Some(p) => Some(SigningKey::load(p).map_err(CliError::bad_input)?),
        None => None,
    };
    let personality = match args.firmware {
        PersonalityArg::Ardupilot => Personality::ArduPilot,
        PersonalityArg::Px4 => Personality::Px4,
    };
    let cfg = MockConfig {
        personality,
        system: args.sysid,
        component: 1,
        faults: Faults {
            loss: args.loss,
            duplicate: args.duplicate,
            delay: Duration::from_millis(args.delay_ms),
        },
        seed: args.seed,
        reject,
        lose_final_ack: args.lose_final_ack,
        alter_param,
        no_space_until: Duration::from_millis(args.no_space_ms),
        params,
    };
    let on_store =
        args.store.clone().map(|path| {
            Box::new(move |m: &dhole::mission::raw::RawMission| {
                match dhole::mission::write_raw_mission(&path, m) {
                    Ok(()) => eprintln!("stored {} items in {}", m.items.len(), path.display()),
                    Err(e) => eprintln!("error: --store: {e}"),
                }
            }) as dhole::link::vehicle::mock_runner::OnStore
        });
    let state_path = match (&args.signing_key, &args.signing_state, &args.store) {
        (None, _, _) => None,
        (Some(_), Some(p), _) => Some(p.clone()),
        (Some(_), None, Some(store)) => {
            let mut name = store.file_name().unwrap_or_default().to_os_string();
            name.push(".signing");
            Some(store.with_file_name(name))
        }
        (Some(_), None, None) => None,
    };
    let signing_state = match &state_path {
        Some(p) => Some(SignerState::load(p).map_err(CliError::bad_input)?),
        None => None,
    };
    let on_signing_state = state_path.map(|path| {
        Box::new(move |st: &SignerState| {
            if let Err(e) = st.save(&path) {
                eprintln!("error: --signing-state: {e}");
            }
        }) as dhole::link::vehicle::mock_runner::OnSigningState
    });
    let rt = super::shared::link::runtime()?;
    rt.block_on(async {
        let server = serve(
            &address,
            MockVehicle::new(cfg),
            ServeOptions {
                signing,
                require_signing: args.require_signing,
                on_store,
                terrain: args.request_terrain,
                signing_state,
                on_signing_state,
            },
        )
        .await
        .map_err(CliError::link)?;
        println!("listening on {}", server.address());
        let _ = std::io::stdout().flush();
        if let Some((seq, r)) = reject {
            eprintln!("will reject item {seq} with {}", result_name(r));
        }
        if args.request_terrain.is_none() {
            server.wait().await;
            return Ok(ExitCode::SUCCESS);
        }
        // Terrain mode: say on stdout when the stored mission's terrain is
        // all here, once per mission.
        let mut reported = false;
        let mut tick = tokio::time::interval(Duration::from_millis(100));
        loop {
            tick.tick().await;
            match server.terrain_progress() {
                Some(p) if p.complete == p.blocks => {
                    if !reported {
                        println!(
                            "terrain complete: {} blocks, {} sub-grids, {} requests, in {:.2} s",
                            p.blocks,
                            p.subgrids,
                            p.requests,
                            p.done_ms.unwrap_or(0.0) / 1000.0
                        );
                        let _ = std::io::stdout().flush();
                        reported = true;
                    }
                }
                // A new mission, not yet complete: report it again when it is.
                Some(_) | None => reported = false,
            }
        }
    })
}

/// `N=VALUE` with N in 1..=4 as (0-based param index, value).
fn parse_alter(spec: &str) -> Result<(usize, f32), String> {
    let (n, v) = spec.split_once('=').ok_or("expected N=VALUE, e.g. 2=50")?;
    let n: usize = n
        .trim()
        .parse()
        .ok()
        .filter(|n| (1..=4).contains(n))
        .ok_or("N must be 1, 2, 3 or 4")?;
    let v: f32 = v
        .trim()
        .parse()
        .ok()
        .filter(|v: &f32| v.is_finite())
        .ok_or("VALUE must be a finite number")?;
    Ok((n - 1, v))
}
