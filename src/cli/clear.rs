//! `dhole clear --connect ADDR`: MISSION_CLEAR_ALL, for a vehicle left with
//! a partial mission or one that must not fly the old one.

use super::shared::link::{describe, driver_error, runtime, LinkArgs};
use super::shared::lists::ListKind;
use super::CliError;
use clap::Args as ClapArgs;
use dhole::link::gcs::driver::Session;
use std::process::ExitCode;

/// Clear the vehicle's mission.
#[derive(ClapArgs, Debug)]
pub struct Args {
    #[command(flatten)]
    pub link: LinkArgs,
    /// Which lists to clear, comma-separated (default: mission, fence and
    /// rally points).
    #[arg(long, value_enum, value_delimiter = ',')]
    pub only: Option<Vec<ListKind>>,
}

pub fn run(args: Args) -> Result<ExitCode, CliError> {
    let cfg = args.link.config()?;
    let rt = runtime()?;
    rt.block_on(async {
        let mut session = Session::open(&cfg).await.map_err(driver_error)?;
        let vehicle = session.vehicle();
        describe(&vehicle);
        let only = args
            .only
            .clone()
            .unwrap_or_else(|| vec![ListKind::Mission, ListKind::Fence, ListKind::Rally]);
        for kind in [ListKind::Mission, ListKind::Fence, ListKind::Rally] {
            if !only.contains(&kind) {
                continue;
            }
            if kind == ListKind::Mission {
                session.clear(&mut |_| {}).await.map_err(driver_error)?;
            } else {
                let t = super::shared::lists::mission_type(kind);
                if session.mavlink1() {
                    eprintln!(
                        "note: the vehicle speaks MAVLink 1: its {} list cannot be addressed",
                        kind.name()
                    );
                    continue;
                }
                match session.clear_list(t, &mut |_| {}).await {
                    Err(e) if super::shared::lists::unsupported(&e) && args.only.is_none() => {
                        eprintln!(
                            "note: the vehicle keeps no {} list (MAV_MISSION_UNSUPPORTED)",
                            kind.name()
                        );
                        continue;
                    }
                    other => other.map_err(driver_error)?,
                }
            }
            println!("cleared the {} on system {}", kind.name(), vehicle.system);
        }
        Ok(ExitCode::SUCCESS)
    })
}
