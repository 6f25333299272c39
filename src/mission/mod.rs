//! Missions: the typed model, the raw MAVLink form, and the file formats.
//!
//! The way from a plan to a flyable mission (`plan::pipeline` runs it): `sampling`
//! turns the spline into waypoints and builds the `model::Mission` around
//! them, `repair` raises waypoints to the clearance asked for within the
//! `limits`, `check` judges the result, `lower` writes it as a `raw`
//! mission for one firmware, and the file formats under `formats` write
//! that: `qgc_plan` (QGroundControl .plan), `wpl` (QGC WPL 110
//! .waypoints), `plan_json` (the records plan.json keeps), `geojson` and
//! `kml`. `geodesy` measures imported files on the ellipsoid.
//!
//! Every format file (`qgc_plan`, `wpl`, `plan_json`) reads from a `&str`
//! and writes to an `impl Write`, and knows nothing of paths. This module
//! is the one place that maps a path to a format by its extension, bounds
//! what is read from disk, and writes through a temporary file so that a
//! failed export never leaves half a mission behind.

pub mod capacity;
pub mod check;
pub(crate) mod check_shapes;
pub mod fence;
pub mod flight_time;
pub mod formats;
pub mod geodesy;
pub mod limits;
pub mod lower;
pub mod model;
pub mod raw;
pub(crate) mod repair;
pub mod sampling;
pub(crate) mod speed;
pub mod validate;
pub mod vehicle_check;
pub mod vehicle_params;

use raw::RawMission;
use std::io::{self, Read};
use std::path::{Path, PathBuf};

/// Largest mission file read from disk, bytes. A real mission of
/// [`MAX_ITEMS`] items takes well under this; anything bigger is not a
/// mission and is refused before it is parsed.
pub(crate) const MAX_FILE_BYTES: u64 = 32 * 1024 * 1024;

/// Most items a mission may hold. MISSION_COUNT carries a u16 and
/// ArduPilot spends seq 0 on home, so 65 534 real items is the ceiling any
/// autopilot could accept; readers stop at this count instead of
/// allocating what a file claims.
pub(crate) const MAX_ITEMS: usize = u16::MAX as usize - 1;

/// The mission file formats, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionFormat {
    /// QGroundControl `.plan` (JSON).
    Plan,
    /// QGC WPL 110 `.waypoints` (Mission Planner's text format).
    Waypoints,
    /// dhole's own `plan.json` (`.json`), read through its `waypoints` list.
    PlanJson,
}

impl MissionFormat {
    /// The format a path's extension names (case-insensitive), if any.
    pub fn from_path(path: &Path) -> Option<MissionFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "plan" => Some(MissionFormat::Plan),
            "waypoints" => Some(MissionFormat::Waypoints),
            "json" => Some(MissionFormat::PlanJson),
            _ => None,
        }
    }
}

/// Why a mission file could not be read or written. Every variant names
/// the file; format errors carry the line/column or key and the reason.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MissionFileError {
    /// The extension is not one of .plan, .waypoints, .json.
    #[error("{}: unknown mission file type (expected a .plan, .waypoints or .json file)", path.display())]
    UnknownExtension {
        /// The offending path.
        path: PathBuf,
    },
    /// The extension names a format that cannot be written.
    #[error("{}: cannot write this format here (write .plan or .waypoints)", path.display())]
    NotWritable {
        /// The offending path.
        path: PathBuf,
    },
    /// The file could not be opened or read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error("{}: larger than {limit} bytes, not a mission file", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit in bytes.
        limit: u64,
    },
    /// The file is not UTF-8 text.
    #[error("{}: line {line}, column {column}: not UTF-8 text ({source})", path.display())]
    NotText {
        /// The file.
        path: PathBuf,
        /// 1-based line of the first invalid byte.
        line: usize,
        /// 1-based column (in characters) of the first invalid byte.
        column: usize,
        /// Where the first invalid byte is.
        source: std::str::Utf8Error,
    },
    /// The file or its temporary sibling could not be written or renamed.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: io::Error,
    },
    /// A QGroundControl .plan file is malformed.
    #[error("{}: {source}", path.display())]
    Plan {
        /// The file.
        path: PathBuf,
        /// Key or line/column and reason.
        source: formats::qgc_plan::QgcPlanError,
    },
    /// A QGC WPL 110 .waypoints file is malformed.
    #[error("{}: {source}", path.display())]
    Wpl {
        /// The file.
        path: PathBuf,
        /// Line, field and reason.
        source: formats::wpl::WplError,
    },
    /// The file parses, but a value is not one a vehicle may be given.
    #[error("{}: {source}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Item, field and reason.
        source: validate::ValidationError,
    },
    /// A plan.json file is malformed or holds no mission.
    #[error("{}: {source}", path.display())]
    PlanJson {
        /// The file.
        path: PathBuf,
        /// Line/column or key and reason.
        source: formats::plan_json::PlanJsonError,
    },
}

/// Read a mission file of any supported kind, chosen by extension:
/// `.plan` (QGroundControl), `.waypoints` (QGC WPL 110 as Mission Planner
/// and QGroundControl write it), `.json` (dhole's plan.json).
///
/// Frames come back normalised (5/6/11 -> 0/3/10); the home row of a
/// .waypoints file becomes `home`, never an item.
pub fn read_raw_mission(path: &Path) -> Result<RawMission, MissionFileError> {
    let format =
        MissionFormat::from_path(path).ok_or_else(|| MissionFileError::UnknownExtension {
            path: path.to_path_buf(),
        })?;
    let text = read_bounded_text(path)?;
    let mission = match format {
        MissionFormat::Plan => {
            formats::qgc_plan::read_plan(&text).map_err(|source| MissionFileError::Plan {
                path: path.to_path_buf(),
                source,
            })
        }
        MissionFormat::Waypoints => {
            formats::wpl::read_wpl(&text).map_err(|source| MissionFileError::Wpl {
                path: path.to_path_buf(),
                source,
            })
        }
        MissionFormat::PlanJson => {
            formats::plan_json::read_plan_json_mission(&text).map_err(|source| {
                MissionFileError::PlanJson {
                    path: path.to_path_buf(),
                    source,
                }
            })
        }
    }?;
    validate::validate_mission(&mission).map_err(|source| MissionFileError::Invalid {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(mission)
}

/// Write a mission as `.plan` or `.waypoints`, chosen by extension, through
/// a temporary file in the same directory renamed over `path`.
pub fn write_raw_mission(path: &Path, m: &RawMission) -> Result<(), MissionFileError> {
    let bytes = encode_raw_mission(path, m)?;
    write_file(path, &bytes)
}

/// The bytes of `m` as the `.plan` or `.waypoints` file `path` names, after
/// the mission passes [`validate::validate_mission`]: nothing invalid is
/// ever written as a mission file.
pub(crate) fn encode_raw_mission(path: &Path, m: &RawMission) -> Result<Vec<u8>, MissionFileError> {
    validate::validate_mission(m).map_err(|source| MissionFileError::Invalid {
        path: path.to_path_buf(),
        source,
    })?;
    let mut bytes = Vec::new();
    match MissionFormat::from_path(path) {
        Some(MissionFormat::Plan) => {
            let options = formats::qgc_plan::QgcPlanOptions::for_mission(m);
            formats::qgc_plan::write_plan(&mut bytes, m, &options)
                .map_err(|e| write_err(path, io::Error::other(e)))?;
        }
        Some(MissionFormat::Waypoints) => {
            formats::wpl::write_wpl(&mut bytes, m).map_err(|e| write_err(path, e))?
        }
        Some(MissionFormat::PlanJson) => {
            return Err(MissionFileError::NotWritable {
                path: path.to_path_buf(),
            })
        }
        None => {
            return Err(MissionFileError::UnknownExtension {
                path: path.to_path_buf(),
            })
        }
    }
    Ok(bytes)
}

/// Write finished bytes to `path` atomically (temporary file + rename).
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), MissionFileError> {
    crate::util::atomic_write::write_atomic(path, bytes).map_err(|e| write_err(path, e))
}

fn write_err(path: &Path, source: io::Error) -> MissionFileError {
    MissionFileError::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Read a whole file as UTF-8, refusing anything over [`MAX_FILE_BYTES`]
/// before allocating for it. A leading byte-order mark is dropped.
pub fn read_bounded_text(path: &Path) -> Result<String, MissionFileError> {
    let read_err = |source| MissionFileError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = crate::util::input::open_regular_file(path).map_err(read_err)?;
    let mut bytes = Vec::new();
    // Read one byte past the limit to tell "exactly at the limit" from "over".
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(read_err)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(MissionFileError::TooLarge {
            path: path.to_path_buf(),
            limit: MAX_FILE_BYTES,
        });
    }
    let mut text = String::from_utf8(bytes).map_err(|e| {
        let source = e.utf8_error();
        // The bytes before the bad one are text: count lines in them.
        let valid = std::str::from_utf8(&e.as_bytes()[..source.valid_up_to()]).unwrap_or("");
        let line = valid.matches('\n').count() + 1;
        let column = valid.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        MissionFileError::NotText {
            path: path.to_path_buf(),
            line,
            column,
            source,
        }
    })?;
    // Windows Notepad and some .NET tools start UTF-8 files with a
    // byte-order mark; it is not part of the text.
    if text.starts_with('\u{feff}') {
        text.drain(..'\u{feff}'.len_utf8());
    }
    Ok(text)
}

/// Normalise a MAV_FRAME read from a file: the `_INT` forms (5, 6, 11)
/// mean the same as 0, 3, 10 in a file, where coordinates are decimal.
pub(crate) fn normalise_frame(frame: u8) -> u8 {
    match frame {
        5 => 0,
        6 => 3,
        11 => 10,
        f => f,
    }
}

/// The frames a mission file may use after normalisation: 0 global AMSL,
/// 2 mission (no position), 3 relative to home, 10 above terrain.
pub(crate) fn frame_supported(frame: u8) -> bool {
    matches!(frame, 0 | 2 | 3 | 10)
}

/// Name of a MAV_FRAME for messages.
pub(crate) fn frame_name(frame: u8) -> &'static str {
    match frame {
        0 => "MAV_FRAME_GLOBAL",
        1 => "MAV_FRAME_LOCAL_NED",
        2 => "MAV_FRAME_MISSION",
        3 => "MAV_FRAME_GLOBAL_RELATIVE_ALT",
        4 => "MAV_FRAME_LOCAL_ENU",
        5 => "MAV_FRAME_GLOBAL_INT",
        6 => "MAV_FRAME_GLOBAL_RELATIVE_ALT_INT",
        7 => "MAV_FRAME_LOCAL_OFFSET_NED",
        8 => "MAV_FRAME_BODY_NED",
        9 => "MAV_FRAME_BODY_OFFSET_NED",
        10 => "MAV_FRAME_GLOBAL_TERRAIN_ALT",
        11 => "MAV_FRAME_GLOBAL_TERRAIN_ALT_INT",
        _ => "unknown frame",
    }
}

/// Check a latitude/longitude pair read from a file. Items without a
/// position (DO commands, RTL) often carry 0 or NaN there; NaN is mapped to
/// 0 by the callers before this check.
pub(crate) fn check_lat_lon(lat: f64, lon: f64) -> Result<(), String> {
    if lat.is_nan() || lon.is_nan() {
        let which = if lat.is_nan() {
            "latitude"
        } else {
            "longitude"
        };
        return Err(format!(
            "{which} is NaN (nan or null); a position needs a number"
        ));
    }
    if !lat.is_finite() || !(-90.0..=90.0).contains(&lat) {
        return Err(format!("latitude {lat} is outside -90..90 degrees"));
    }
    if !lon.is_finite() || !(-180.0..=180.0).contains(&lon) {
        return Err(format!("longitude {lon} is outside -180..180 degrees"));
    }
    Ok(())
}

/// Check an altitude read from a file (metres in the item's frame): a
/// number within [`validate::ITEM_ALT_M`].
pub(crate) fn check_alt(alt: f64) -> Result<(), String> {
    if alt.is_nan() {
        return Err("altitude is NaN (nan or null); a position needs a number".into());
    }
    if !validate::ITEM_ALT_M.contains(&alt) {
        return Err(format!(
            "altitude {alt:e} m is outside {}..={} m",
            validate::ITEM_ALT_M.start(),
            validate::ITEM_ALT_M.end()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use raw::{Firmware, RawHome, RawItem};

    use std::fs;
    fn sample() -> RawMission {
        RawMission {
            firmware: Firmware::ArduPilot,
            home: Some(RawHome {
                lat: -35.363262,
                lon: 149.165237,
                alt_amsl: 584.0,
            }),
            items: vec![
                RawItem {
                    command: 22,
                    frame: 3,
                    params: [0.0, 0.0, 0.0, f32::NAN],
                    lat: -35.363262,
                    lon: 149.165237,
                    alt: 10.0,
                    autocontinue: true,
                },
                RawItem {
                    command: 16,
                    frame: 3,
                    params: [0.0, 2.0, 0.0, f32::NAN],
                    lat: -35.3631234,
                    lon: 149.1653456,
                    alt: 12.5,
                    autocontinue: true,
                },
                RawItem {
                    command: 20,
                    frame: 2,
                    params: [0.0; 4],
                    lat: 0.0,
                    lon: 0.0,
                    alt: 0.0,
                    autocontinue: true,
                },
            ],
        }
    }

    fn same(a: &RawMission, b: &RawMission) {
        assert_eq!(a.items.len(), b.items.len());
        let (ha, hb) = (a.home.unwrap(), b.home.unwrap());
        assert!((ha.lat - hb.lat).abs() < 1e-7 && (ha.lon - hb.lon).abs() < 1e-7);
        assert!((ha.alt_amsl - hb.alt_amsl).abs() < 1e-3);
        for (x, y) in a.items.iter().zip(&b.items) {
            assert_eq!(
                (x.command, x.frame, x.autocontinue),
                (y.command, y.frame, y.autocontinue)
            );
            assert!((x.lat - y.lat).abs() < 1e-7 && (x.lon - y.lon).abs() < 1e-7);
            assert!((x.alt - y.alt).abs() < 1e-3);
            for (p, q) in x.params.iter().zip(&y.params) {
                assert!(
                    p.is_nan() && q.is_nan() || (p - q).abs() < 1e-6,
                    "{p} vs {q}"
                );
            }
        }
    }

    #[test]
    fn plan_and_waypoints_round_trip_through_files() {
        let dir = tempfile::tempdir().unwrap();
        let m = sample();
        for name in ["m.plan", "m.waypoints", "M.PLAN"] {
            let path = dir.path().join(name);
            write_raw_mission(&path, &m).unwrap();
            let back = read_raw_mission(&path).unwrap();
            same(&m, &back);
            // Only the outputs themselves are in the directory: no
            // temporary file is left next to them.
            let names: Vec<String> = fs::read_dir(dir.path())
                .unwrap()
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect();
            assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
        }
    }

    #[test]
    fn unknown_extension_and_missing_file_name_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("mission.txt");
        let e = read_raw_mission(&path).unwrap_err().to_string();
        assert!(
            e.contains("mission.txt") && e.contains("unknown mission file type"),
            "{e}"
        );
        let path = dir.path().join("missing.plan");
        let e = read_raw_mission(&path).unwrap_err().to_string();
        assert!(
            e.contains("missing.plan") && e.contains("cannot read"),
            "{e}"
        );
        let e = write_raw_mission(&dir.path().join("x.json"), &sample()).unwrap_err();
        assert!(matches!(e, MissionFileError::NotWritable { .. }));
    }

    #[test]
    fn failed_write_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let blocker = dir.path().join("not-a-dir");
        fs::write(&blocker, "x").unwrap();
        let e = write_raw_mission(&blocker.join("m.waypoints"), &sample()).unwrap_err();
        assert!(matches!(e, MissionFileError::Write { .. }));
        assert!(e.to_string().contains("m.waypoints"), "{e}");
        assert_eq!(fs::read_to_string(&blocker).unwrap(), "x");
    }

    #[test]
    fn errors_name_file_and_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.waypoints");
        fs::write(
            &path,
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tabc\t149.0\t584\t1\n",
        )
        .unwrap();
        let e = read_raw_mission(&path).unwrap_err().to_string();
        assert!(
            e.contains("bad.waypoints") && e.contains("line 2") && e.contains("abc"),
            "{e}"
        );
    }

    #[test]
    fn frames_normalise() {
        assert_eq!(
            (normalise_frame(5), normalise_frame(6), normalise_frame(11)),
            (0, 3, 10)
        );
        assert_eq!(normalise_frame(2), 2);
    }
}
