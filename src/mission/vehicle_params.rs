//! The autopilot parameters that shape how a mission is flown, in SI units.
//!
//! A mission file says what the plan assumes (`[vehicle]`); the autopilot
//! flies at its own parameters. These are read from a parameter file
//! (Mission Planner / MAVProxy `.param`, QGC `.params`) or from the vehicle
//! itself, and feed the flight-time estimate and the checks before upload.
//!
//! Units and defaults are the firmware's own:
//! - ArduCopter (AC_WPNav, mode_land): WPNAV_SPEED 1000 cm/s, WPNAV_SPEED_UP
//!   250 cm/s, WPNAV_SPEED_DN 150 cm/s, WPNAV_ACCEL 250 cm/s/s, WPNAV_ACCEL_Z
//!   100 cm/s/s, WPNAV_JERK 1 m/s/s/s, WPNAV_RADIUS 200 cm, LAND_SPEED 50 cm/s,
//!   LAND_SPEED_HIGH 0 cm/s (= WPNAV_SPEED_DN), LAND_ALT_LOW 1000 cm,
//!   WP_YAW_BEHAVIOR 2, FENCE_ENABLE 0, FENCE_TYPE 7, FENCE_ALT_MAX 100 m,
//!   FENCE_RADIUS 300 m, FENCE_MARGIN 2 m, TERRAIN_ENABLE 1, TERRAIN_SPACING
//!   100 m, PILOT_TKOFF_ALT 0 cm.
//! - PX4 (mc_pos_control, navigator, land_detector), all in SI already:
//!   MPC_XY_CRUISE 5 m/s, MPC_Z_V_AUTO_UP 3 m/s, MPC_Z_V_AUTO_DN 1.5 m/s,
//!   MPC_Z_VEL_MAX_UP 3 m/s, MPC_Z_VEL_MAX_DN 1.5 m/s, MPC_ACC_HOR 3 m/s/s,
//!   MPC_ACC_UP_MAX 4 m/s/s, MPC_JERK_AUTO 4 m/s/s/s, MPC_LAND_SPEED 0.7 m/s,
//!   MPC_LAND_ALT1 10 m (below it the descent slows towards MPC_LAND_SPEED),
//!   MPC_TKO_SPEED 1.5 m/s, NAV_ACC_RAD 10 m, GF_ACTION 2, GF_MAX_HOR_DIST 0,
//!   GF_MAX_VER_DIST 0 (0 = no limit).

use super::raw::Firmware;
use std::collections::BTreeMap;
use std::fmt;

/// The largest parameter file read, bytes (a full ArduCopter dump is
/// about 40 kB).
pub(crate) const MAX_PARAM_FILE_BYTES: usize = 4 << 20;

/// Parameter names and values as a file or a vehicle gives them, before
/// units are applied. Names are upper case, as the firmware spells them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamSet {
    values: BTreeMap<String, f64>,
    /// Where each value came from, for messages ("file.param line 12").
    origins: BTreeMap<String, String>,
}

impl ParamSet {
    /// An empty set (every parameter at its firmware default).
    pub fn new() -> Self {
        ParamSet::default()
    }

    /// Set `name` to `value`; `origin` says where it came from.
    pub fn insert(&mut self, name: &str, value: f64, origin: impl Into<String>) {
        let name = name.to_ascii_uppercase();
        self.origins.insert(name.clone(), origin.into());
        self.values.insert(name, value);
    }

    /// The value of `name`, if set.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.values.get(name).copied()
    }

    /// Where `name` came from, if set.
    pub fn origin(&self, name: &str) -> Option<&str> {
        self.origins.get(name).map(String::as_str)
    }

    /// Number of parameters held.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// No parameter held.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
}

/// A parameter file that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamFileError {
    /// A line that is neither a parameter, a comment nor blank.
    #[error("{file}: line {line}: {reason}")]
    Line {
        /// The file, as given.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// The file holds no parameter at all.
    #[error("{file}: no parameters (expected `NAME,VALUE`, `NAME VALUE` or QGC's tab-separated `VEHICLE COMPONENT NAME VALUE TYPE` lines)")]
    Empty {
        /// The file, as given.
        file: String,
    },
    /// The file is larger than any parameter file.
    #[error("{file}: {bytes} bytes, more than the {limit} a parameter file may have")]
    TooLarge {
        /// The file, as given.
        file: String,
        /// Its size.
        bytes: usize,
        /// The limit.
        limit: usize,
    },
}

/// Read a parameter file's text: Mission Planner / MAVProxy `.param`
/// (`NAME,VALUE` or `NAME VALUE`, `#` comments, extra columns after the
/// value ignored) or QGC `.params` (`VEHICLE<TAB>COMPONENT<TAB>NAME<TAB>
/// VALUE<TAB>TYPE`, `#` comments). `file` names the file in errors.
pub fn parse_param_file(text: &str, file: &str) -> Result<ParamSet, ParamFileError> {
    if text.len() > MAX_PARAM_FILE_BYTES {
        return Err(ParamFileError::TooLarge {
            file: file.to_string(),
            bytes: text.len(),
            limit: MAX_PARAM_FILE_BYTES,
        });
    }
    let mut set = ParamSet::new();
    for (n, raw) in text.lines().enumerate() {
        let line = n + 1;
        let bad = |reason: String| ParamFileError::Line {
            file: file.to_string(),
            line,
            reason,
        };
        let content = raw.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let fields: Vec<&str> = if content.contains('\t') {
            content.split('\t').map(str::trim).collect()
        } else {
            content
                .split(|c: char| c == ',' || c.is_whitespace())
                .filter(|f| !f.is_empty())
                .collect()
        };
        // QGC: two integer ids first, then name, value, type.
        let qgc = fields.len() >= 4
            && fields[0].parse::<u32>().is_ok()
            && fields[1].parse::<u32>().is_ok();
        let (name, value) = match (qgc, fields.as_slice()) {
            (true, [_, _, name, value, ..]) => (*name, *value),
            (false, [name, value, ..]) => (*name, *value),
            _ => {
                return Err(bad(format!(
                    "`{content}` is not `NAME,VALUE`, `NAME VALUE` or `VEHICLE COMPONENT NAME VALUE TYPE`"
                )))
            }
        };
        if name.is_empty()
            || name.len() > 16
            || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        {
            return Err(bad(format!(
                "`{name}` is not a parameter name (1 to 16 letters, digits and `_`)"
            )));
        }
        let v: f64 = value
            .parse()
            .map_err(|_| bad(format!("value `{value}` of {name} is not a number")))?;
        if !v.is_finite() {
            return Err(bad(format!("value of {name} is not finite")));
        }
        set.insert(name, v, format!("{file} line {line}"));
    }
    if set.is_empty() {
        return Err(ParamFileError::Empty {
            file: file.to_string(),
        });
    }
    Ok(set)
}

/// A parameter whose value the firmware would not fly with, or that makes
/// no sense for the estimate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("parameter {name} = {value} ({origin}): {reason}")]
pub struct ParamValueError {
    /// Parameter name.
    pub name: &'static str,
    /// Its value, in the firmware's units.
    pub value: f64,
    /// Where it came from.
    pub origin: String,
    /// Why it is refused.
    pub reason: String,
}

/// The vehicle's geofence parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FenceParams {
    /// The fence is enabled (ArduPilot FENCE_ENABLE; PX4 GF_ACTION > 0).
    pub enabled: bool,
    /// The altitude ceiling is enforced: ArduPilot FENCE_TYPE bit 0; PX4
    /// GF_MAX_VER_DIST > 0.
    pub alt_max_enabled: bool,
    /// The circle around home is enforced: FENCE_TYPE bit 1; PX4
    /// GF_MAX_HOR_DIST > 0.
    pub circle_enabled: bool,
    /// Polygon and circle fences uploaded as a fence list are enforced:
    /// FENCE_TYPE bit 2 (PX4 always enforces an uploaded fence).
    pub polygons_enabled: bool,
    /// Ceiling above home, metres.
    pub alt_max_m: f64,
    /// Circle radius around home, metres.
    pub radius_m: f64,
    /// Distance the vehicle keeps from the fence, metres (ArduPilot
    /// FENCE_MARGIN; PX4 has none: 0).
    pub margin_m: f64,
}

/// The autopilot's flight parameters in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightParams {
    /// Firmware the parameters belong to.
    pub firmware: Firmware,
    /// Horizontal speed between waypoints, m/s (WPNAV_SPEED; MPC_XY_CRUISE).
    pub speed_xy: f64,
    /// Climb rate between waypoints, m/s (WPNAV_SPEED_UP; MPC_Z_V_AUTO_UP).
    pub speed_up: f64,
    /// Descent rate between waypoints, m/s (WPNAV_SPEED_DN; MPC_Z_V_AUTO_DN).
    pub speed_down: f64,
    /// Horizontal acceleration, m/s/s (WPNAV_ACCEL; MPC_ACC_HOR).
    pub accel_xy: f64,
    /// Vertical acceleration, m/s/s (WPNAV_ACCEL_Z; MPC_ACC_UP_MAX).
    pub accel_z: f64,
    /// Jerk, m/s/s/s (WPNAV_JERK; MPC_JERK_AUTO).
    pub jerk: f64,
    /// Waypoint radius, metres (WPNAV_RADIUS; NAV_ACC_RAD).
    pub wp_radius: f64,
    /// Climb rate of the takeoff, m/s (WPNAV_SPEED_UP; MPC_TKO_SPEED).
    pub takeoff_speed: f64,
    /// Final descent rate of a landing, m/s (LAND_SPEED; MPC_LAND_SPEED).
    pub land_speed: f64,
    /// Descent rate of a landing above `land_alt_low`, m/s
    /// (LAND_SPEED_HIGH, or WPNAV_SPEED_DN when 0; MPC_Z_V_AUTO_DN).
    pub land_speed_high: f64,
    /// Height above ground below which the landing descends at
    /// `land_speed`, metres (LAND_ALT_LOW; MPC_LAND_ALT1).
    pub land_alt_low: f64,
    /// ArduPilot WP_YAW_BEHAVIOR (0 never change yaw, 1 face the next
    /// waypoint, 2 face it except on RTL, 3 along the ground course); PX4
    /// MPC_YAW_MODE.
    pub yaw_behavior: i32,
    /// The fence.
    pub fence: FenceParams,
    /// The vehicle can fly terrain-frame items (ArduPilot TERRAIN_ENABLE;
    /// PX4 never does).
    pub terrain_enabled: bool,
    /// The vehicle's terrain grid spacing, metres (ArduPilot
    /// TERRAIN_SPACING), when the parameters give it; `None` (a file
    /// without it, the firmware's defaults, PX4) leaves the mission
    /// file's `vehicle.terrain_spacing` in force.
    pub terrain_spacing: Option<u16>,
}

/// One parameter's name, its unit scale to SI and its default, for one
/// firmware.
struct Spec {
    name: &'static str,
    /// Multiply the raw value by this to get SI.
    scale: f64,
    default: f64,
}

const fn spec(name: &'static str, scale: f64, default: f64) -> Spec {
    Spec {
        name,
        scale,
        default,
    }
}

/// The names `FlightParams` reads, per firmware, in `FlightParams` order.
const ARDUPILOT: [Spec; 20] = [
    spec("WPNAV_SPEED", 0.01, 1000.0),
    spec("WPNAV_SPEED_UP", 0.01, 250.0),
    spec("WPNAV_SPEED_DN", 0.01, 150.0),
    spec("WPNAV_ACCEL", 0.01, 250.0),
    spec("WPNAV_ACCEL_Z", 0.01, 100.0),
    spec("WPNAV_JERK", 1.0, 1.0),
    spec("WPNAV_RADIUS", 0.01, 200.0),
    spec("LAND_SPEED", 0.01, 50.0),
    spec("LAND_SPEED_HIGH", 0.01, 0.0),
    spec("LAND_ALT_LOW", 0.01, 1000.0),
    spec("WP_YAW_BEHAVIOR", 1.0, 2.0),
    spec("FENCE_ENABLE", 1.0, 0.0),
    spec("FENCE_TYPE", 1.0, 7.0),
    spec("FENCE_ALT_MAX", 1.0, 100.0),
    spec("FENCE_RADIUS", 1.0, 300.0),
    spec("FENCE_MARGIN", 1.0, 2.0),
    spec("TERRAIN_ENABLE", 1.0, 1.0),
    spec("TERRAIN_SPACING", 1.0, 100.0),
    spec("PILOT_TKOFF_ALT", 0.01, 0.0),
    spec("AUTO_OPTIONS", 1.0, 0.0),
];

const PX4: [Spec; 15] = [
    spec("MPC_XY_CRUISE", 1.0, 5.0),
    spec("MPC_Z_V_AUTO_UP", 1.0, 3.0),
    spec("MPC_Z_V_AUTO_DN", 1.0, 1.5),
    spec("MPC_Z_VEL_MAX_UP", 1.0, 3.0),
    spec("MPC_Z_VEL_MAX_DN", 1.0, 1.5),
    spec("MPC_ACC_HOR", 1.0, 3.0),
    spec("MPC_ACC_UP_MAX", 1.0, 4.0),
    spec("MPC_JERK_AUTO", 1.0, 4.0),
    spec("NAV_ACC_RAD", 1.0, 10.0),
    spec("MPC_TKO_SPEED", 1.0, 1.5),
    spec("MPC_LAND_SPEED", 1.0, 0.7),
    spec("MPC_LAND_ALT1", 1.0, 10.0),
    spec("MPC_YAW_MODE", 1.0, 0.0),
    spec("GF_MAX_HOR_DIST", 1.0, 0.0),
    spec("GF_MAX_VER_DIST", 1.0, 0.0),
];

/// The parameters a vehicle is asked for before an upload, per firmware.
pub fn parameter_names(firmware: Firmware) -> Vec<&'static str> {
    let mut names: Vec<&'static str> = match firmware {
        Firmware::Px4 => PX4.iter().map(|s| s.name).collect(),
        _ => ARDUPILOT.iter().map(|s| s.name).collect(),
    };
    if firmware == Firmware::Px4 {
        names.push("GF_ACTION");
    }
    names
}

/// The firmware's default of one parameter `parameter_names` lists, in
/// the firmware's own units (what a vehicle with default settings
/// answers); None for a name the model does not read.
pub fn default_value(firmware: Firmware, name: &str) -> Option<f64> {
    let table: &[Spec] = match firmware {
        Firmware::Px4 => &PX4,
        _ => &ARDUPILOT,
    };
    if firmware == Firmware::Px4 && name == "GF_ACTION" {
        return Some(2.0);
    }
    table.iter().find(|s| s.name == name).map(|s| s.default)
}

impl FlightParams {
    /// The firmware's defaults: ArduCopter's for ArduPilot (and generic)
    /// missions, PX4's for PX4 ones.
    pub fn defaults(firmware: Firmware) -> FlightParams {
        FlightParams::from_params(firmware, &ParamSet::new())
            .expect("the firmware defaults are valid")
    }

    /// Apply `params` over the firmware's defaults, converting units.
    /// Values the firmware would not fly with are refused by name.
    pub fn from_params(
        firmware: Firmware,
        params: &ParamSet,
    ) -> Result<FlightParams, ParamValueError> {
        let table: &[Spec] = match firmware {
            Firmware::Px4 => &PX4,
            _ => &ARDUPILOT,
        };
        let raw = |name: &str| -> (f64, String) {
            match params.get(name) {
                Some(v) => (v, params.origin(name).unwrap_or("given").to_string()),
                None => (
                    table
                        .iter()
                        .find(|s| s.name == name)
                        .map_or(0.0, |s| s.default),
                    "default".to_string(),
                ),
            }
        };
        // Every rate and acceleration: positive and within what a
        // multirotor can do (the firmware's own parameter ranges, widened).
        let positive = |name: &'static str, max_si: f64| -> Result<f64, ParamValueError> {
            let spec = table
                .iter()
                .find(|s| s.name == name)
                .map_or(1.0, |s| s.scale);
            let (v, origin) = raw(name);
            let si = v * spec;
            if !(si > 0.0 && si <= max_si) {
                return Err(ParamValueError {
                    name,
                    value: v,
                    origin,
                    reason: format!(
                        "must be above 0 and at most {} in the firmware's units",
                        max_si / spec
                    ),
                });
            }
            Ok(si)
        };
        let at_least_zero = |name: &'static str| -> Result<f64, ParamValueError> {
            let scale = table
                .iter()
                .find(|s| s.name == name)
                .map_or(1.0, |s| s.scale);
            let (v, origin) = raw(name);
            if v < 0.0 {
                return Err(ParamValueError {
                    name,
                    value: v,
                    origin,
                    reason: "must not be negative".into(),
                });
            }
            Ok(v * scale)
        };
        match firmware {
            Firmware::Px4 => {
                let speed_up =
                    positive("MPC_Z_V_AUTO_UP", 20.0)?.min(positive("MPC_Z_VEL_MAX_UP", 20.0)?);
                let speed_down =
                    positive("MPC_Z_V_AUTO_DN", 20.0)?.min(positive("MPC_Z_VEL_MAX_DN", 20.0)?);
                let hor = at_least_zero("GF_MAX_HOR_DIST")?;
                let ver = at_least_zero("GF_MAX_VER_DIST")?;
                let action = params.get("GF_ACTION").unwrap_or(2.0);
                Ok(FlightParams {
                    firmware,
                    speed_xy: positive("MPC_XY_CRUISE", 50.0)?,
                    speed_up,
                    speed_down,
                    accel_xy: positive("MPC_ACC_HOR", 20.0)?,
                    accel_z: positive("MPC_ACC_UP_MAX", 20.0)?,
                    jerk: positive("MPC_JERK_AUTO", 100.0)?,
                    wp_radius: positive("NAV_ACC_RAD", 200.0)?,
                    takeoff_speed: positive("MPC_TKO_SPEED", 20.0)?,
                    land_speed: positive("MPC_LAND_SPEED", 20.0)?,
                    land_speed_high: speed_down,
                    land_alt_low: at_least_zero("MPC_LAND_ALT1")?,
                    yaw_behavior: raw("MPC_YAW_MODE").0 as i32,
                    fence: FenceParams {
                        enabled: action > 0.0,
                        alt_max_enabled: ver > 0.0,
                        circle_enabled: hor > 0.0,
                        polygons_enabled: true,
                        alt_max_m: ver,
                        radius_m: hor,
                        margin_m: 0.0,
                    },
                    terrain_enabled: false,
                    terrain_spacing: None,
                })
            }
            _ => {
                let speed_down = positive("WPNAV_SPEED_DN", 20.0)?;
                let high = at_least_zero("LAND_SPEED_HIGH")?;
                // LAND_SPEED's range starts at 30 cm/s.
                let land_speed = positive("LAND_SPEED", 20.0)?;
                let fence_type = raw("FENCE_TYPE").0 as i64;
                Ok(FlightParams {
                    firmware,
                    speed_xy: positive("WPNAV_SPEED", 50.0)?,
                    speed_up: positive("WPNAV_SPEED_UP", 20.0)?,
                    speed_down,
                    accel_xy: positive("WPNAV_ACCEL", 20.0)?,
                    accel_z: positive("WPNAV_ACCEL_Z", 20.0)?,
                    jerk: positive("WPNAV_JERK", 100.0)?,
                    wp_radius: positive("WPNAV_RADIUS", 100.0)?,
                    takeoff_speed: positive("WPNAV_SPEED_UP", 20.0)?,
                    land_speed,
                    land_speed_high: if high > 0.0 { high } else { speed_down },
                    land_alt_low: at_least_zero("LAND_ALT_LOW")?,
                    yaw_behavior: raw("WP_YAW_BEHAVIOR").0 as i32,
                    fence: FenceParams {
                        enabled: raw("FENCE_ENABLE").0 != 0.0,
                        alt_max_enabled: fence_type & 1 != 0,
                        circle_enabled: fence_type & 2 != 0,
                        polygons_enabled: fence_type & 4 != 0,
                        alt_max_m: at_least_zero("FENCE_ALT_MAX")?,
                        radius_m: at_least_zero("FENCE_RADIUS")?,
                        margin_m: at_least_zero("FENCE_MARGIN")?,
                    },
                    terrain_enabled: raw("TERRAIN_ENABLE").0 != 0.0,
                    terrain_spacing: terrain_spacing(params)?,
                })
            }
        }
    }

    /// The TERRAIN_SPACING the terrain-frame legs are flown at: the
    /// parameters' when they give it, else the mission file's.
    pub fn terrain_spacing_or(&self, mission: u16) -> u16 {
        self.terrain_spacing.unwrap_or(mission)
    }

    /// Whether `params` names any parameter this firmware's model reads
    /// (a file of the other firmware's names reads none).
    pub fn recognises_any(firmware: Firmware, params: &ParamSet) -> bool {
        parameter_names(firmware)
            .iter()
            .any(|n| params.get(n).is_some())
    }
}

/// TERRAIN_SPACING when `params` holds it: a whole number of metres the
/// firmware keeps a grid at, else refused by name.
fn terrain_spacing(params: &ParamSet) -> Result<Option<u16>, ParamValueError> {
    const NAME: &str = "TERRAIN_SPACING";
    let Some(v) = params.get(NAME) else {
        return Ok(None);
    };
    super::limits::terrain_spacing_of(v)
        .map(Some)
        .map_err(|reason| ParamValueError {
            name: NAME,
            value: v,
            origin: params.origin(NAME).unwrap_or("given").to_string(),
            reason,
        })
}

impl fmt::Display for FlightParams {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:.1} m/s horizontal, {:.1} m/s up, {:.1} m/s down, landing {:.1} m/s below {:.0} m",
            self.speed_xy, self.speed_up, self.speed_down, self.land_speed, self.land_alt_low
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mission_planner_and_qgc_files_read_the_same_values() {
        let mp = "# saved by Mission Planner\nWPNAV_SPEED,500\nWPNAV_SPEED_UP 300 # comment\n\nLAND_SPEED,30\n";
        let qgc = "# Onboard parameters\n#\n# MAV ID  COMPONENT ID  PARAM NAME  VALUE (TYPE)\n1\t1\tWPNAV_SPEED\t500.000000000000000000\t9\n1\t1\tWPNAV_SPEED_UP\t300\t9\n1\t1\tLAND_SPEED\t30\t4\n";
        let a = parse_param_file(mp, "a.param").unwrap();
        let b = parse_param_file(qgc, "b.params").unwrap();
        for set in [&a, &b] {
            let p = FlightParams::from_params(Firmware::ArduPilot, set).unwrap();
            assert_eq!((p.speed_xy, p.speed_up, p.land_speed), (5.0, 3.0, 0.3));
            // Unset: the ArduCopter default.
            assert_eq!(p.speed_down, 1.5);
            assert_eq!(p.land_speed_high, 1.5, "LAND_SPEED_HIGH 0 = WPNAV_SPEED_DN");
        }
        assert_eq!(a.origin("WPNAV_SPEED_UP"), Some("a.param line 3"));
    }

    #[test]
    fn bad_lines_are_named() {
        let e = parse_param_file("WPNAV_SPEED,500\nWPNAV_SPEED_UP,fast\n", "v.param").unwrap_err();
        assert_eq!(
            e.to_string(),
            "v.param: line 2: value `fast` of WPNAV_SPEED_UP is not a number"
        );
        let e = parse_param_file("JUSTONE\n", "v.param").unwrap_err();
        assert!(matches!(e, ParamFileError::Line { line: 1, .. }), "{e}");
        let e = parse_param_file("# nothing\n\n", "v.param").unwrap_err();
        assert!(matches!(e, ParamFileError::Empty { .. }), "{e}");
        let e = parse_param_file("WPNAV_SPEED,nan\n", "v.param").unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
    }

    #[test]
    fn defaults_are_the_firmwares() {
        let ap = FlightParams::defaults(Firmware::ArduPilot);
        assert_eq!((ap.speed_xy, ap.speed_up, ap.speed_down), (10.0, 2.5, 1.5));
        assert_eq!((ap.land_speed, ap.land_alt_low), (0.5, 10.0));
        assert!(ap.terrain_enabled && !ap.fence.enabled);
        let px4 = FlightParams::defaults(Firmware::Px4);
        assert_eq!(
            (px4.speed_xy, px4.speed_up, px4.speed_down),
            (5.0, 3.0, 1.5)
        );
        assert!(!px4.terrain_enabled);
    }

    #[test]
    fn values_the_firmware_would_not_fly_are_refused_by_name() {
        let mut set = ParamSet::new();
        set.insert("WPNAV_SPEED_UP", 0.0, "v.param line 4");
        let e = FlightParams::from_params(Firmware::ArduPilot, &set).unwrap_err();
        assert_eq!(e.name, "WPNAV_SPEED_UP");
        assert!(e.to_string().contains("v.param line 4"), "{e}");
        let mut set = ParamSet::new();
        set.insert("MPC_XY_CRUISE", -1.0, "x");
        assert!(FlightParams::from_params(Firmware::Px4, &set).is_err());
    }

    #[test]
    fn px4_uses_the_lower_of_auto_and_max_rates() {
        let mut set = ParamSet::new();
        set.insert("MPC_Z_V_AUTO_UP", 4.0, "x");
        set.insert("MPC_Z_VEL_MAX_UP", 2.0, "x");
        let p = FlightParams::from_params(Firmware::Px4, &set).unwrap();
        assert_eq!(p.speed_up, 2.0);
        assert!(FlightParams::recognises_any(Firmware::Px4, &set));
        assert!(!FlightParams::recognises_any(Firmware::ArduPilot, &set));
    }

    #[test]
    fn terrain_spacing_is_read_when_given_and_refused_by_name() {
        assert!(parameter_names(Firmware::ArduPilot).contains(&"TERRAIN_SPACING"));
        assert!(!parameter_names(Firmware::Px4).contains(&"TERRAIN_SPACING"));
        assert_eq!(
            default_value(Firmware::ArduPilot, "TERRAIN_SPACING"),
            Some(100.0)
        );
        let set = parse_param_file("TERRAIN_SPACING,30\n", "v.param").unwrap();
        assert!(FlightParams::recognises_any(Firmware::ArduPilot, &set));
        let p = FlightParams::from_params(Firmware::ArduPilot, &set).unwrap();
        assert_eq!(p.terrain_spacing, Some(30));
        assert_eq!(p.terrain_spacing_or(100), 30);
        // Not given: the mission file's stands.
        let d = FlightParams::defaults(Firmware::ArduPilot);
        assert_eq!((d.terrain_spacing, d.terrain_spacing_or(50)), (None, 50));
        for bad in ["0", "-100", "30.5", "40000"] {
            let set = parse_param_file(&format!("TERRAIN_SPACING {bad}\n"), "v.param").unwrap();
            let e = FlightParams::from_params(Firmware::ArduPilot, &set).unwrap_err();
            assert_eq!(e.name, "TERRAIN_SPACING", "{bad}");
            assert!(e.to_string().contains("v.param line 1"), "{e}");
        }
    }
}
