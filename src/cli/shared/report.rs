//! The report lines `dhole check` and `dhole plan` print about a mission.

use dhole::mission::check::CheckReport;
use dhole::mission::fence::Fence;
use dhole::mission::geodesy::{geodesic_legs, track_length};
use dhole::mission::raw::RawMission;
use std::io::Write;

/// The fence line of a report: zones, margin, rally points and the
/// altitude ceiling (a parameter, FENCE_ALT_MAX on ArduPilot, that no
/// mission file carries).
pub(crate) fn fence_line(f: &Fence, rally: usize) -> String {
    let ceiling = f.alt_max_m.map_or(String::new(), |a| {
        format!("; altitude ceiling {a} m above home (set FENCE_ALT_MAX = {a} on ArduPilot)")
    });
    format!(
        "fence            {} inclusion and {} no-fly zone(s), margin {} m; {rally} rally point(s){ceiling}",
        f.inclusion.len(),
        f.exclusion.len(),
        f.margin_m,
    )
}

/// The track line: horizontal length on the ellipsoid and the time it
/// takes at cruise speed.
pub(crate) fn print_track(
    out: &mut dyn Write,
    raw: &RawMission,
    cruise_speed: f64,
) -> std::io::Result<()> {
    let legs = geodesic_legs(raw);
    let length = track_length(raw);
    writeln!(
        out,
        "track            {:.1} m over {} legs from home (geodesic), {:.1} min at {} m/s",
        length,
        legs.len(),
        length / cruise_speed / 60.0,
        cruise_speed
    )
}

/// Print the report: a line per violation, the notes, and one verdict
/// line counting these and the `fenced` fence or rally violations
/// printed before it.
pub(crate) fn print_report(
    out: &mut dyn Write,
    report: &CheckReport,
    fenced: usize,
) -> std::io::Result<()> {
    for v in &report.violations {
        writeln!(out, "{v}")?;
    }
    for n in &report.notes {
        writeln!(out, "note: {n}")?;
    }
    writeln!(out, "{}", report.summary_with(fenced))
}
