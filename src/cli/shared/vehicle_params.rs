//! `--params FILE` of `dhole plan` and `dhole check`: the autopilot's own
//! flight parameters (Mission Planner / MAVProxy `.param`, QGC `.params`)
//! for the flight-time estimate, and the lines that report it.

use crate::cli::CliError;
use anyhow::anyhow;
use dhole::mission::flight_time::FlightTime;
use dhole::mission::raw::Firmware;
use dhole::mission::read_bounded_text;
use dhole::mission::vehicle_params::{parse_param_file, FlightParams};
use std::io::Write;
use std::path::Path;

/// The flight parameters for `firmware`: from `path` when given (over the
/// firmware's defaults), else the defaults. A file without a single
/// parameter of this firmware is bad input (most likely the other
/// firmware's file).
pub(crate) fn load(path: Option<&Path>, firmware: Firmware) -> Result<FlightParams, CliError> {
    let Some(path) = path else {
        return Ok(FlightParams::defaults(firmware));
    };
    let text = read_bounded_text(path).map_err(CliError::bad_input)?;
    let name = path.display().to_string();
    let set = parse_param_file(&text, &name).map_err(CliError::bad_input)?;
    if !FlightParams::recognises_any(firmware, &set) {
        return Err(CliError::bad_input(anyhow!(
            "{name}: none of the {} flight parameters ({}) is set; is it a parameter file of this firmware?",
            firmware_name(firmware),
            dhole::mission::vehicle_params::parameter_names(firmware).join(", ")
        )));
    }
    FlightParams::from_params(firmware, &set).map_err(CliError::bad_input)
}

fn firmware_name(firmware: Firmware) -> &'static str {
    match firmware {
        Firmware::Px4 => "PX4",
        _ => "ArduCopter",
    }
}

/// The `flight time` line of a report.
pub(crate) fn print_flight_time(
    out: &mut dyn Write,
    time: &FlightTime,
    params: &FlightParams,
    source: Option<&Path>,
) -> std::io::Result<()> {
    let from = source.map_or_else(
        || format!("{} defaults", firmware_name(params.firmware)),
        |p| p.display().to_string(),
    );
    writeln!(
        out,
        "flight time      {:.1} min estimated, takeoff to landing ({:.0} s: takeoff {:.0} s, legs {:.0} s, landing {:.0} s) at {params} ({from})",
        time.total_s() / 60.0,
        time.total_s(),
        time.takeoff_s,
        time.legs_s,
        time.landing_s,
    )
}
