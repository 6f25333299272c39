//! The vehicle's limits and the mission export settings: the `[vehicle]`
//! section of the mission file.
//!
//! Defaults follow ArduCopter's parameters where one exists (WPNAV_SPEED
//! 10 m/s, WPNAV_SPEED_UP 2.5 m/s, WPNAV_SPEED_DN 1.5 m/s, FENCE_ALT_MAX
//! 100 m); the path-angle and turn limits have no ArduPilot counterpart and
//! default to what a multicopter flies comfortably (60 degree legs; turns
//! up to 135 degrees, so square survey corners pass and near-reversals,
//! the mark of a looping path, do not). Speeds are horizontal,
//! as ArduPilot's WPNAV_SPEED is: a leg that climbs `dz` over a horizontal
//! run `dh` at cruise speed `v` needs a climb rate of `v * dz / dh`.

use super::raw::Firmware;
use serde::{Deserialize, Serialize};

/// The most items a MAVLink mission count carries (65 535 means none):
/// the largest `mission_capacity` there can be.
pub(crate) const MAVLINK_MAX_COUNT: u16 = 65_534;

/// ArduPilot's TERRAIN_SPACING default, metres.
pub const DEFAULT_TERRAIN_SPACING_M: u16 = 100;
/// The largest TERRAIN_SPACING ArduPilot holds, metres (an int16
/// parameter; 0 and below leave the vehicle without a terrain grid).
pub const MAX_TERRAIN_SPACING_M: u16 = i16::MAX as u16;

/// Why a TERRAIN_SPACING is refused: the one message for a mission file,
/// a plan.json and a parameter file.
pub(crate) fn terrain_spacing_reason(got: &str) -> String {
    format!(
        "must be a whole number of metres in [1, {MAX_TERRAIN_SPACING_M}] (ArduPilot's TERRAIN_SPACING), got {got}"
    )
}

/// A TERRAIN_SPACING in metres from a number, refused (naming the range)
/// unless it is a whole number ArduPilot holds.
pub(crate) fn terrain_spacing_of(v: f64) -> Result<u16, String> {
    if v.fract() == 0.0 && (1.0..=f64::from(MAX_TERRAIN_SPACING_M)).contains(&v) {
        Ok(v as u16)
    } else {
        Err(terrain_spacing_reason(&crate::mission::validate::show(v)))
    }
}

/// `terrain_spacing` as written: any number, whole and in range.
fn terrain_spacing_from<'de, D: serde::Deserializer<'de>>(d: D) -> Result<u16, D::Error> {
    struct Spacing;
    impl serde::de::Visitor<'_> for Spacing {
        type Value = u16;
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(
                f,
                "a whole number of metres in [1, {MAX_TERRAIN_SPACING_M}]"
            )
        }
        fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<u16, E> {
            u16::try_from(v)
                .ok()
                .filter(|s| (1..=MAX_TERRAIN_SPACING_M).contains(s))
                .ok_or_else(|| E::custom(terrain_spacing_reason(&v.to_string())))
        }
        fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<u16, E> {
            u16::try_from(v)
                .ok()
                .filter(|s| (1..=MAX_TERRAIN_SPACING_M).contains(s))
                .ok_or_else(|| E::custom(terrain_spacing_reason(&v.to_string())))
        }
        fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<u16, E> {
            terrain_spacing_of(v).map_err(E::custom)
        }
    }
    d.deserialize_any(Spacing)
}

/// How the mission ends after reaching the goal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Ending {
    /// MAV_CMD_NAV_LAND at the goal (vertical descent below it).
    Land,
    /// MAV_CMD_NAV_RETURN_TO_LAUNCH (flown at the autopilot's RTL altitude).
    Rtl,
    /// MAV_CMD_NAV_LOITER_TIME at the goal for `loiter_time_s`.
    Loiter,
}

/// Which altitude the exported items carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum AltitudeReference {
    /// Above home (MAV_FRAME_GLOBAL_RELATIVE_ALT, 3).
    Relative,
    /// Above mean sea level (MAV_FRAME_GLOBAL, 0).
    Amsl,
    /// Above the terrain below the point (MAV_FRAME_GLOBAL_TERRAIN_ALT, 10).
    Terrain,
}

impl AltitudeReference {
    /// The MAV_FRAME number for position items.
    pub fn frame(self) -> u8 {
        match self {
            AltitudeReference::Relative => 3,
            AltitudeReference::Amsl => 0,
            AltitudeReference::Terrain => 10,
        }
    }

    /// Lower-case name as in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            AltitudeReference::Relative => "relative",
            AltitudeReference::Amsl => "amsl",
            AltitudeReference::Terrain => "terrain",
        }
    }
}

/// `[vehicle]`: limits the mission must respect and how it is exported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleConfig {
    /// Horizontal cruise speed, m/s (ArduCopter WPNAV_SPEED).
    pub cruise_speed: f64,
    /// Largest climb rate, m/s (WPNAV_SPEED_UP).
    pub max_climb_rate: f64,
    /// Largest descent rate, m/s (WPNAV_SPEED_DN).
    pub max_descent_rate: f64,
    /// Steepest climbing leg, degrees above horizontal.
    pub max_climb_angle_deg: f64,
    /// Steepest descending leg, degrees below horizontal.
    pub max_descent_angle_deg: f64,
    /// Largest change of heading at a waypoint, degrees.
    pub max_turn_angle_deg: f64,
    /// Highest altitude above home, metres (FENCE_ALT_MAX).
    pub max_alt_above_home: f64,
    /// Least distance between consecutive waypoints, metres; unset = the
    /// planner's d_min.
    pub d_min: Option<f64>,
    /// Largest distance of the spline from a straight leg, metres.
    pub chord_tolerance: f64,
    /// What happens at the goal.
    pub ending: Ending,
    /// Loiter time at the goal for `ending = "loiter"`, seconds.
    pub loiter_time_s: f64,
    /// Insert a DO_CHANGE_SPEED to `cruise_speed` after takeoff.
    pub change_speed: bool,
    /// Fly a leg that would climb or descend faster than the rate limits
    /// at cruise speed more slowly (a DO_CHANGE_SPEED before it, and back
    /// after it) instead of raising waypoints to make it shallower.
    pub slow_steep_legs: bool,
    /// Waypoint acceptance radius written to param2, metres.
    pub acceptance_radius: f64,
    /// Firmware the mission files are written for.
    pub firmware: Firmware,
    /// Altitude reference of the exported position items.
    pub alt_ref: AltitudeReference,
    /// How the vehicle's firmware places its terrain grid (ArduPilot 4.1
    /// and later, or older): where the blocks of `dhole export --format
    /// ardupilot-terrain`, `dhole terrain-server` and `dhole upload
    /// --serve-terrain` lie; their `--terrain-placement` overrides it.
    pub terrain_placement: Placement,
    /// The vehicle's terrain grid spacing, metres (ArduPilot
    /// TERRAIN_SPACING, a whole number in [1, 32767]; ArduPilot's default
    /// 100). Terrain-frame legs are judged and repaired as flown over a
    /// grid this fine, `dhole track` draws them so, and `dhole export
    /// --format ardupilot-terrain` writes blocks at it unless
    /// `--grid-spacing` says otherwise. A parameter file's or the
    /// vehicle's own TERRAIN_SPACING (`--params`, upload) takes its place
    /// where it is known.
    #[serde(deserialize_with = "terrain_spacing_from")]
    pub terrain_spacing: u16,
    /// Flight time the vehicle has, seconds (battery to landing); a
    /// mission whose estimate leaves less than the reserve
    /// (`mission::flight_time::ENDURANCE_RESERVE`) is refused. Unset = not
    /// judged.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub endurance_s: Option<f64>,
    /// Mission items the vehicle's storage holds, counted as the upload
    /// counts them (MISSION_COUNT: on ArduPilot home at seq 0 included);
    /// a mission needing more is refused at plan time (see
    /// [`crate::mission::capacity`]). Unset = a warning above the
    /// firmware's usual room.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mission_capacity: Option<u32>,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        VehicleConfig {
            cruise_speed: 10.0,
            max_climb_rate: 2.5,
            max_descent_rate: 1.5,
            max_climb_angle_deg: 60.0,
            max_descent_angle_deg: 60.0,
            max_turn_angle_deg: 135.0,
            max_alt_above_home: 100.0,
            d_min: None,
            chord_tolerance: 0.5,
            ending: Ending::Land,
            loiter_time_s: 10.0,
            change_speed: false,
            slow_steep_legs: true,
            acceptance_radius: 1.0,
            firmware: Firmware::ArduPilot,
            alt_ref: AltitudeReference::Relative,
            terrain_placement: Placement::Current,
            terrain_spacing: DEFAULT_TERRAIN_SPACING_M,
            endurance_s: None,
            mission_capacity: None,
        }
    }
}

/// How a vehicle's firmware places the grid on the earth: the flat-earth
/// offsets of ArduPilot's `Location` class, which changed in ArduPilot 4.1.
///
/// Both scale longitude by the cosine of a latitude; they differ in which
/// one. A block corner is a whole number of block steps east of the
/// integer degree, so the two conventions put the same corner up to tens
/// of metres apart, and a vehicle finds neither a served sub-grid nor a
/// `.DAT` block placed by the other.
#[derive(
    Debug,
    Clone,
    Copy,
    Default,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    serde::Serialize,
    serde::Deserialize,
    clap::ValueEnum,
)]
pub enum Placement {
    /// ArduPilot 4.1 and later: `Location::offset` and `get_distance_NE`
    /// scale longitude at the middle latitude of the two positions (a
    /// single-precision cosine; the offsets themselves in double precision,
    /// as ArduCopter 4.7 SITL computes them: the corners it asks for are
    /// matched to the 1e-7 degree in the tests).
    #[default]
    #[value(name = "4.1")]
    #[serde(rename = "4.1")]
    Current,
    /// ArduPilot before 4.1: `location_offset` and `location_diff` scale
    /// longitude at the first position's latitude, in single precision.
    #[value(name = "pre-4.1")]
    #[serde(rename = "pre-4.1")]
    Pre41,
}

impl Placement {
    /// The name used on the command line and in mission files.
    pub fn name(self) -> &'static str {
        match self {
            Placement::Current => "4.1",
            Placement::Pre41 => "pre-4.1",
        }
    }
}

impl std::fmt::Display for Placement {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A `[vehicle]` value that makes no sense.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `vehicle.{key}`: {reason}")]
pub struct LimitsError {
    /// Key below `vehicle`.
    pub key: &'static str,
    /// Why it is refused.
    pub reason: String,
}

impl VehicleConfig {
    /// Check every value; `planner_d_min` is what `d_min` falls back to.
    pub fn validate(&self) -> Result<(), LimitsError> {
        let bad = |key, reason: String| Err(LimitsError { key, reason });
        // Upper ends: beyond any multirotor, so a larger value is a typing
        // or units error (and would write `inf` into a mission file).
        let positive = [
            ("cruise_speed", self.cruise_speed, 100.0),
            ("max_climb_rate", self.max_climb_rate, 50.0),
            ("max_descent_rate", self.max_descent_rate, 50.0),
            ("max_alt_above_home", self.max_alt_above_home, 10_000.0),
            ("chord_tolerance", self.chord_tolerance, 1000.0),
        ];
        for (key, v, max) in positive {
            if !v.is_finite() || v <= 0.0 || v > max {
                return bad(
                    key,
                    format!(
                        "must be a number in (0, {max}], got {}",
                        crate::mission::validate::show(v)
                    ),
                );
            }
        }
        for (key, v) in [
            ("max_climb_angle_deg", self.max_climb_angle_deg),
            ("max_descent_angle_deg", self.max_descent_angle_deg),
        ] {
            if !v.is_finite() || v <= 0.0 || v > 90.0 {
                return bad(key, format!("must be in (0, 90] degrees, got {v}"));
            }
        }
        if !self.max_turn_angle_deg.is_finite()
            || self.max_turn_angle_deg <= 0.0
            || self.max_turn_angle_deg > 180.0
        {
            return bad(
                "max_turn_angle_deg",
                format!(
                    "must be in (0, 180] degrees, got {}",
                    self.max_turn_angle_deg
                ),
            );
        }
        if let Some(d) = self.d_min {
            if !d.is_finite() || !(0.0..=10_000.0).contains(&d) {
                return bad(
                    "d_min",
                    format!(
                        "must be a number in [0, 10000] m, got {}",
                        crate::mission::validate::show(d)
                    ),
                );
            }
        }
        if !self.loiter_time_s.is_finite()
            || self.loiter_time_s < 0.0
            || self.loiter_time_s > 86_400.0
        {
            return bad(
                "loiter_time_s",
                format!("must be in [0, 86400] s, got {}", self.loiter_time_s),
            );
        }
        // The NAV_WAYPOINT param2 range every mission item is held to.
        if !self.acceptance_radius.is_finite() || !(0.0..=1000.0).contains(&self.acceptance_radius)
        {
            return bad(
                "acceptance_radius",
                format!(
                    "must be a number in [0, 1000] m, got {}",
                    crate::mission::validate::show(self.acceptance_radius)
                ),
            );
        }
        if let Some(e) = self.endurance_s {
            if !e.is_finite() || e <= 0.0 || e > 86_400.0 {
                return bad(
                    "endurance_s",
                    format!(
                        "must be a number in (0, 86400] s, got {}",
                        crate::mission::validate::show(e)
                    ),
                );
            }
        }
        if self.firmware == Firmware::Px4 && self.terrain_placement != Placement::Current {
            return bad(
                "terrain_placement",
                "PX4 has no ArduPilot terrain grid to place; remove the key or set firmware = \"ardupilot\"".into(),
            );
        }
        if !(1..=MAX_TERRAIN_SPACING_M).contains(&self.terrain_spacing) {
            return bad(
                "terrain_spacing",
                terrain_spacing_reason(&self.terrain_spacing.to_string()),
            );
        }
        if self.firmware == Firmware::Px4 && self.terrain_spacing != DEFAULT_TERRAIN_SPACING_M {
            return bad(
                "terrain_spacing",
                "PX4 has no ArduPilot terrain grid (no TERRAIN_SPACING); remove the key or set firmware = \"ardupilot\"".into(),
            );
        }
        if let Some(c) = self.mission_capacity {
            if !(2..=u32::from(MAVLINK_MAX_COUNT)).contains(&c) {
                return bad(
                    "mission_capacity",
                    format!(
                        "must be a whole number of items in [2, {}], got {c}",
                        MAVLINK_MAX_COUNT
                    ),
                );
            }
        }
        if self.firmware == Firmware::Px4 && self.alt_ref == AltitudeReference::Terrain {
            return bad(
                "alt_ref",
                "PX4 refuses terrain-frame mission items (MAV_FRAME_GLOBAL_TERRAIN_ALT); use \"relative\" or \"amsl\"".into(),
            );
        }
        Ok(())
    }

    /// Waypoint spacing in effect: `d_min`, or the planner's when unset.
    pub fn spacing(&self, planner_d_min: f64) -> f64 {
        self.d_min.unwrap_or(planner_d_min)
    }

    /// Largest climb gradient dz/dh a leg may have at cruise speed: the
    /// tighter of the climb angle and the climb rate at cruise speed.
    pub fn max_climb_gradient(&self) -> f64 {
        self.max_climb_angle_deg
            .to_radians()
            .tan()
            .min(self.max_climb_rate / self.cruise_speed)
    }

    /// Largest descent gradient -dz/dh a leg may have at cruise speed.
    pub fn max_descent_gradient(&self) -> f64 {
        self.max_descent_angle_deg
            .to_radians()
            .tan()
            .min(self.max_descent_rate / self.cruise_speed)
    }

    /// Largest (climb, descent) gradients the geometry of a leg must keep:
    /// with `slow_steep_legs` the angles alone (the rates are kept by
    /// flying the leg slower), else those at cruise speed.
    pub fn leg_gradients(&self) -> (f64, f64) {
        if self.slow_steep_legs {
            (
                self.max_climb_angle_deg.to_radians().tan(),
                self.max_descent_angle_deg.to_radians().tan(),
            )
        } else {
            (self.max_climb_gradient(), self.max_descent_gradient())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_ardupilot_like() {
        let v = VehicleConfig::default();
        v.validate().unwrap();
        assert_eq!(
            (v.cruise_speed, v.max_climb_rate, v.max_descent_rate),
            (10.0, 2.5, 1.5)
        );
        assert_eq!(v.spacing(5.0), 5.0);
        // At 10 m/s the 2.5 m/s climb rate, not the 60 degree angle, binds.
        assert!((v.max_climb_gradient() - 0.25).abs() < 1e-12);
    }

    #[test]
    fn toml_section_parses_and_rejects_unknown_keys() {
        let v: VehicleConfig = toml::from_str(
            "cruise_speed = 3.0\nending = \"rtl\"\nfirmware = \"px4\"\nalt_ref = \"amsl\"\n",
        )
        .unwrap();
        assert_eq!(
            (v.cruise_speed, v.ending, v.firmware),
            (3.0, Ending::Rtl, Firmware::Px4)
        );
        assert_eq!(v.max_climb_rate, 2.5, "unset keys keep their defaults");
        let e = toml::from_str::<VehicleConfig>("cruise_sped = 3.0\n").unwrap_err();
        assert!(e.to_string().contains("cruise_sped"), "{e}");
    }

    #[test]
    fn validation_names_the_key() {
        let v = VehicleConfig {
            max_climb_angle_deg: 95.0,
            ..Default::default()
        };
        assert_eq!(v.validate().unwrap_err().key, "max_climb_angle_deg");
        let v = VehicleConfig {
            cruise_speed: f64::NAN,
            ..Default::default()
        };
        assert!(v
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("key `vehicle.cruise_speed`"));
        let v = VehicleConfig {
            firmware: Firmware::Px4,
            alt_ref: AltitudeReference::Terrain,
            ..Default::default()
        };
        assert!(v.validate().unwrap_err().reason.contains("PX4"));
    }

    #[test]
    fn terrain_spacing_is_ardupilots_range_and_none_on_px4() {
        assert_eq!(VehicleConfig::default().terrain_spacing, 100);
        let v: VehicleConfig = toml::from_str("terrain_spacing = 30\n").unwrap();
        assert_eq!(v.terrain_spacing, 30);
        v.validate().unwrap();
        let v: VehicleConfig = toml::from_str("terrain_spacing = 32767\n").unwrap();
        v.validate().unwrap();
        for bad in ["0", "-5", "30.5", "40000", "32768", "nan"] {
            let e = toml::from_str::<VehicleConfig>(&format!("terrain_spacing = {bad}\n"))
                .unwrap_err()
                .to_string();
            assert!(e.contains("[1, 32767]"), "{bad}: {e}");
        }
        // A plan.json written before the key reads as ArduPilot's default;
        // one written with it gives it back.
        let old: VehicleConfig = serde_json::from_str("{\"cruise_speed\": 4.0}").unwrap();
        assert_eq!(old.terrain_spacing, 100);
        let v = VehicleConfig {
            terrain_spacing: 30,
            ..Default::default()
        };
        let back: VehicleConfig =
            serde_json::from_str(&serde_json::to_string(&v).unwrap()).unwrap();
        assert_eq!(back, v);
        // Whole floats as JSON writes them are whole metres.
        let f: VehicleConfig = serde_json::from_str("{\"terrain_spacing\": 30.0}").unwrap();
        assert_eq!(f.terrain_spacing, 30);
        let px4 = VehicleConfig {
            firmware: Firmware::Px4,
            terrain_spacing: 30,
            ..Default::default()
        };
        let e = px4.validate().unwrap_err();
        assert_eq!(e.key, "terrain_spacing");
        assert!(e.reason.contains("PX4"), "{e}");
        VehicleConfig {
            firmware: Firmware::Px4,
            ..Default::default()
        }
        .validate()
        .unwrap();
    }
}
