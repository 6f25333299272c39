//! QGC WPL 110 `.waypoints` files: Mission Planner's text format, which
//! QGroundControl and pymavlink's `mavwp` read as well.
//!
//! The format: a `QGC WPL 110` header, then one line per item with twelve
//! TAB-separated fields `INDEX CURRENT FRAME COMMAND P1 P2 P3 P4 LAT LON ALT
//! AUTOCONTINUE`. Row 0 is the home position (Mission Planner writes it with
//! CURRENT 1, frame 0, AMSL; QGroundControl reads row 0 as home for every
//! firmware), so it is `RawMission::home` here and never an item.
//!
//! The writer is strict (tabs only, because QGroundControl splits on tabs;
//! 8 decimals of latitude/longitude, about 1 mm). The reader is lenient the
//! way pymavlink is: any whitespace separates fields, blank lines and `#`
//! comment lines are skipped. The old `QGC WPL 120` header (no home row) is
//! read as well.

use crate::mission::raw::{Firmware, RawHome, RawItem, RawMission};
use crate::mission::validate::has_position;
use crate::mission::{
    check_alt, check_lat_lon, frame_name, frame_supported, normalise_frame, MAX_ITEMS,
};
use std::io::{self, Write};

/// What is wrong in a .waypoints text, with the 1-based line and field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WplError {
    /// The first line is not a `QGC WPL 110` (or 120) header.
    #[error("line 1: expected the header \"QGC WPL 110\", found {found:?}")]
    Header {
        /// What the first line holds (truncated).
        found: String,
    },
    /// A line has other than 12 fields.
    #[error("line {line}: expected 12 tab-separated fields, found {found}")]
    FieldCount {
        /// 1-based line number.
        line: usize,
        /// Number of fields found.
        found: usize,
    },
    /// A field does not parse or is out of range.
    #[error("line {line}, field {field} ({name}): {reason}")]
    Field {
        /// 1-based line number.
        line: usize,
        /// 1-based field (column) number.
        field: usize,
        /// The field's name in the format.
        name: &'static str,
        /// Why it is refused.
        reason: String,
    },
    /// The INDEX column is not the row number.
    #[error(
        "line {line}: index {found}, expected {expected} (rows must be numbered 0, 1, 2, ...)"
    )]
    Index {
        /// 1-based line number.
        line: usize,
        /// Index in the file.
        found: u64,
        /// Index expected at this row.
        expected: usize,
    },
    /// More rows than any autopilot accepts.
    #[error("line {line}: more than {limit} mission items")]
    TooManyItems {
        /// 1-based line number of the first item over the limit.
        line: usize,
        /// The limit.
        limit: usize,
    },
}

const FIELD_NAMES: [&str; 12] = [
    "INDEX",
    "CURRENT",
    "FRAME",
    "COMMAND",
    "PARAM1",
    "PARAM2",
    "PARAM3",
    "PARAM4",
    "LATITUDE",
    "LONGITUDE",
    "ALTITUDE",
    "AUTOCONTINUE",
];

/// Parse a .waypoints text. Row 0 of a WPL 110 file becomes `home` (a home
/// at exactly 0, 0 is Mission Planner's "no home" placeholder and reads as
/// `None`); the rest are the items. The format carries no firmware; the
/// mission is taken as ArduPilot's, whose ground stations write it.
pub fn read_wpl(text: &str) -> Result<RawMission, WplError> {
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let header = lines.next().map(|(_, l)| l.trim()).unwrap_or("");
    let has_home_row = match header.split_whitespace().collect::<Vec<_>>().as_slice() {
        ["QGC", "WPL", "110"] => true,
        ["QGC", "WPL", "120"] => false,
        _ => {
            return Err(WplError::Header {
                found: header.chars().take(40).collect(),
            });
        }
    };

    let mut home = None;
    let mut items = Vec::new();
    let mut row = 0usize;
    for (line, text) in lines {
        let text = text.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = text.split_whitespace().collect();
        if fields.len() != 12 {
            return Err(WplError::FieldCount {
                line,
                found: fields.len(),
            });
        }
        let index: u64 = parse_field(line, 0, fields[0])?;
        if index != row as u64 {
            return Err(WplError::Index {
                line,
                found: index,
                expected: row,
            });
        }
        let is_home = row == 0 && has_home_row;
        // Items are numbered as `dhole check` numbers them; home is 0.
        let number = if has_home_row { row } else { row + 1 };
        let item = parse_item(line, &fields, is_home).map_err(|e| match e {
            WplError::Field {
                line,
                field,
                name,
                reason,
            } => WplError::Field {
                line,
                field,
                name,
                reason: if is_home {
                    format!("home: {reason}")
                } else {
                    format!("item {number}: {reason}")
                },
            },
            other => other,
        })?;
        if is_home {
            if item.lat != 0.0 || item.lon != 0.0 {
                let h = RawHome {
                    lat: item.lat,
                    lon: item.lon,
                    alt_amsl: f64::from(item.alt),
                };
                crate::mission::validate::validate_home(&h)
                    .map_err(|e| field_err(line, 10, e.to_string()))?;
                home = Some(h);
            }
        } else {
            if items.len() >= MAX_ITEMS {
                return Err(WplError::TooManyItems {
                    line,
                    limit: MAX_ITEMS,
                });
            }
            items.push(item);
        }
        row += 1;
    }
    Ok(RawMission {
        firmware: Firmware::ArduPilot,
        home,
        items,
    })
}

fn field_err(line: usize, field: usize, reason: String) -> WplError {
    WplError::Field {
        line,
        field: field + 1,
        name: FIELD_NAMES[field],
        reason,
    }
}

fn parse_field<T: std::str::FromStr>(line: usize, field: usize, s: &str) -> Result<T, WplError> {
    s.parse::<T>().map_err(|_| {
        let what = match std::any::type_name::<T>() {
            "u8" => "a whole number 0..=255",
            "u16" => "a whole number 0..=65535",
            "u64" => "a whole number",
            _ => "a number",
        };
        field_err(line, field, format!("{s:?} is not {what}"))
    })
}

/// One row. A NaN (`nan`) latitude, longitude or altitude is refused for
/// home and for commands with a position; only the unused x/y/z of items
/// without one (RTL, DO_*) read NaN as 0.
fn parse_item(line: usize, f: &[&str], is_home: bool) -> Result<RawItem, WplError> {
    let current: u8 = parse_field(line, 1, f[1])?;
    if current > 1 {
        return Err(field_err(line, 1, format!("{current} is not 0 or 1")));
    }
    let raw_frame: u8 = parse_field(line, 2, f[2])?;
    let frame = normalise_frame(raw_frame);
    if !frame_supported(frame) {
        return Err(field_err(
            line,
            2,
            format!(
                "frame {raw_frame} ({}) is not supported",
                frame_name(raw_frame)
            ),
        ));
    }
    let command: u16 = parse_field(line, 3, f[3])?;
    let mut params = [0f32; 4];
    for (i, p) in params.iter_mut().enumerate() {
        *p = parse_field(line, 4 + i, f[4 + i])?;
        if p.is_infinite() {
            return Err(field_err(line, 4 + i, "infinite value".into()));
        }
    }
    let positioned = is_home || has_position(command);
    let unused_nan = |v: f64| if positioned { v } else { nan_to_zero(v) };
    let lat = unused_nan(parse_field(line, 8, f[8])?);
    let lon = unused_nan(parse_field(line, 9, f[9])?);
    if let Err(reason) = check_lat_lon(lat, 0.0) {
        return Err(field_err(line, 8, reason));
    }
    if let Err(reason) = check_lat_lon(0.0, lon) {
        return Err(field_err(line, 9, reason));
    }
    let alt: f64 = parse_field(line, 10, f[10])?;
    let alt = unused_nan(alt);
    if let Err(reason) = check_alt(alt) {
        return Err(field_err(line, 10, reason));
    }
    let autocontinue: u8 = parse_field(line, 11, f[11])?;
    if autocontinue > 1 {
        return Err(field_err(line, 11, format!("{autocontinue} is not 0 or 1")));
    }
    Ok(RawItem {
        command,
        frame,
        params,
        lat,
        lon,
        alt: alt as f32,
        autocontinue: autocontinue == 1,
    })
}

fn nan_to_zero(v: f64) -> f64 {
    if v.is_nan() {
        0.0
    } else {
        v
    }
}

/// Write a mission as QGC WPL 110. Row 0 is home (AMSL, CURRENT 1, the
/// Mission Planner convention); without a home it is written at 0, 0, 0,
/// which Mission Planner and this reader take as "no home". PX4 missions
/// get the home row too: QGroundControl reads row 0 as home whatever the
/// firmware. NaN params are written `NaN`, which Python, Qt and .NET parse.
pub fn write_wpl(w: &mut dyn Write, m: &RawMission) -> io::Result<()> {
    writeln!(w, "QGC WPL 110")?;
    let home = m.home_row();
    writeln!(
        w,
        "0\t1\t0\t16\t0\t0\t0\t0\t{:.8}\t{:.8}\t{:.6}\t1",
        home.lat, home.lon, home.alt_amsl
    )?;
    for (i, it) in m.items.iter().enumerate() {
        write!(w, "{}\t0\t{}\t{}", i + 1, it.frame, it.command)?;
        for p in it.params {
            write!(w, "\t{}", fmt_param(p))?;
        }
        writeln!(
            w,
            "\t{:.8}\t{:.8}\t{:.6}\t{}",
            it.lat,
            it.lon,
            it.alt,
            u8::from(it.autocontinue)
        )?;
    }
    Ok(())
}

fn fmt_param(p: f32) -> String {
    if p.is_nan() {
        "NaN".to_string()
    } else {
        format!("{p:.8}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MISSION_PLANNER: &str = "QGC WPL 110\r\n\
0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584.000000\t1\r\n\
1\t0\t3\t22\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t-35.36326200\t149.16523700\t10.000000\t1\r\n\
2\t0\t6\t16\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t-35.36200000\t149.16400000\t20.000000\t1\r\n\
3\t0\t3\t20\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.000000\t1\r\n";

    #[test]
    fn reads_mission_planner_file_with_home_row() {
        let m = read_wpl(MISSION_PLANNER).unwrap();
        let home = m.home.unwrap();
        assert_eq!(
            (home.lat, home.lon, home.alt_amsl),
            (-35.363262, 149.165237, 584.0)
        );
        assert_eq!(m.items.len(), 3, "home row must not be an item");
        assert_eq!(m.items[0].command, 22);
        assert_eq!(m.items[1].frame, 3, "frame 6 normalises to 3");
        assert_eq!(m.items[2].command, 20);
    }

    #[test]
    fn writer_output_is_tab_separated_twelve_columns() {
        let m = read_wpl(MISSION_PLANNER).unwrap();
        let mut out = Vec::new();
        write_wpl(&mut out, &m).unwrap();
        let text = String::from_utf8(out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("QGC WPL 110"));
        for (row, line) in lines.enumerate() {
            let fields: Vec<&str> = line.split('\t').collect();
            assert_eq!(fields.len(), 12, "{line}");
            assert_eq!(fields[0], row.to_string());
            assert!(fields[8].split('.').nth(1).unwrap().len() >= 7);
        }
        assert_eq!(read_wpl(&text).unwrap(), m);
    }

    #[test]
    fn nan_params_survive() {
        let mut m = read_wpl(MISSION_PLANNER).unwrap();
        m.items[1].params[3] = f32::NAN;
        let mut out = Vec::new();
        write_wpl(&mut out, &m).unwrap();
        let back = read_wpl(std::str::from_utf8(&out).unwrap()).unwrap();
        assert!(back.items[1].params[3].is_nan());
    }

    #[test]
    fn wpl_120_has_no_home_row() {
        let m = read_wpl("QGC WPL 120\n0\t1\t3\t16\t0\t0\t0\t0\t47.1\t8.5\t30\t1\n").unwrap();
        assert!(m.home.is_none());
        assert_eq!(m.items.len(), 1);
    }

    #[test]
    fn zero_home_is_no_home() {
        let m = read_wpl("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t0\t0\t0\t1\n").unwrap();
        assert!(m.home.is_none() && m.items.is_empty());
    }

    #[test]
    fn errors_name_line_and_field() {
        let e = read_wpl("QGC WPL 100\n").unwrap_err();
        assert!(matches!(e, WplError::Header { .. }));
        let e = read_wpl("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\n").unwrap_err();
        assert_eq!(e, WplError::FieldCount { line: 2, found: 11 });
        let e = read_wpl("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t95\t2\t3\t1\n").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("line 2, field 9 (LATITUDE): home: latitude 95"),
            "{e}"
        );
        let e = read_wpl("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n5\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\t1\n")
            .unwrap_err();
        assert_eq!(
            e,
            WplError::Index {
                line: 3,
                found: 5,
                expected: 1
            }
        );
        let e = read_wpl("QGC WPL 110\n0\t1\t1\t16\t0\t0\t0\t0\t1\t2\t3\t1\n").unwrap_err();
        assert!(e.to_string().contains("MAV_FRAME_LOCAL_NED"), "{e}");
        let e = read_wpl("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\tinf\t1\t2\t3\t1\n").unwrap_err();
        assert!(e.to_string().contains("field 8 (PARAM4)"), "{e}");
    }

    proptest::proptest! {
        /// Whatever a file holds, the reader answers Ok or a line-numbered
        /// error; it never panics.
        #[test]
        fn never_panics_on_mangled_files(cut in 0usize..600, junk in "[0-9a-zA-Z.\t\n -]{0,40}") {
            let mut text = MISSION_PLANNER.to_string();
            let at = (0..=cut.min(text.len())).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
            text.insert_str(at, &junk);
            if let Err(e) = read_wpl(&text) {
                proptest::prop_assert!(e.to_string().starts_with("line "), "{}", e);
            }
        }
    }

    #[test]
    fn huge_claimed_index_does_not_allocate() {
        let e =
            read_wpl("QGC WPL 110\n1000000000\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n").unwrap_err();
        assert!(matches!(
            e,
            WplError::Index {
                found: 1_000_000_000,
                ..
            }
        ));
    }
}
