//! The geofence and rally points of a mission, over the planner's map.
//!
//! Why: a route is not all a vehicle needs before take-off. The autopilot's
//! own fence stops a flight that leaves the planned area or enters a no-fly
//! zone, and rally points give it somewhere safe other than home to return
//! to. The planner and `dhole check` hold the path to the same fence, with
//! a margin, over the whole curve.
//!
//! The mission file's `[fence]` table turns fencing on:
//! - the inclusion fence is the map rectangle, or `inclusion_polygon` /
//!   `inclusion_circle`;
//! - each `[[fence.no_fly]]` zone (a `circle` or a `polygon`) becomes an
//!   exclusion zone. An autopilot's exclusion fence is a full vertical
//!   column, so obstacles that the path may overfly are not fenced;
//! - `margin` (metres) is the least horizontal distance the path keeps
//!   from every fence line;
//! - `altitude_ceiling` (default true) adds the vehicle's
//!   `max_alt_above_home` as the altitude fence (FENCE_ALT_MAX on ArduPilot).
//!
//! `[[rally]]` points (`at = [x, y, z]`, map metres like `start`) are checked
//! like waypoints: inside the fence, outside every zone, and `h_safe` above
//! the terrain.
//!
//! With several inclusion zones the vehicle must be inside all of them, as
//! ArduPilot's polygon fence has it.
//!
//! The rooms of the fence: [`raw`] is the fence as files and links carry
//! it (WGS84), [`items`] its MAVLink mission items, [`export`] its GeoJSON
//! and KML features, [`check`] `dhole check`'s rules, [`upload`] the rules
//! it passes before it goes to a vehicle, `penalty` the fitness term. The
//! exact plane tests it stands on are `util::plane`.

pub mod check;
pub mod export;
pub mod items;
pub(crate) mod penalty;
pub mod raw;
pub mod upload;

use crate::util::plane::{self, P2};
use serde::{Deserialize, Serialize};

/// ArduPilot's FENCE_MARGIN default, metres: the default `fence.margin`.
pub const DEFAULT_MARGIN_M: f64 = 2.0;

/// `[fence]` of the mission file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FenceConfig {
    /// Least horizontal distance from every fence line, metres.
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Inclusion polygon `[[x, y], ...]`, map metres (default: the map).
    #[serde(default)]
    pub inclusion_polygon: Option<Vec<[f64; 2]>>,
    /// Inclusion circle (default: the map).
    #[serde(default)]
    pub(crate) inclusion_circle: Option<CircleConfig>,
    /// Fence the altitude at `vehicle.max_alt_above_home`.
    #[serde(default = "default_true")]
    pub(crate) altitude_ceiling: bool,
    /// No-fly zones.
    #[serde(default)]
    pub no_fly: Vec<ZoneConfig>,
}

fn default_margin() -> f64 {
    DEFAULT_MARGIN_M
}

fn default_true() -> bool {
    true
}

/// A circle in map metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleConfig {
    /// Centre `[x, y]`, metres.
    #[serde(rename = "center")]
    pub centre: [f64; 2],
    /// Radius, metres.
    pub radius: f64,
}

/// One `[[fence.no_fly]]` zone: exactly one of `circle` and `polygon`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZoneConfig {
    /// Name shown in messages (default `no_fly[i]`).
    #[serde(default)]
    pub name: Option<String>,
    /// A circular zone.
    #[serde(default)]
    pub circle: Option<CircleConfig>,
    /// A polygonal zone `[[x, y], ...]`, map metres.
    #[serde(default)]
    pub polygon: Option<Vec<[f64; 2]>>,
}

/// One `[[rally]]` point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RallyConfig {
    /// Name shown in messages (default `rally[i]`).
    #[serde(default)]
    pub name: Option<String>,
    /// Position `[x, y, z]`, map metres (z above the map datum, as `start`).
    pub at: [f64; 3],
}

/// The shape of a zone, map metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Shape {
    /// A simple polygon, vertices `[x, y]` in order (either winding).
    Polygon(Vec<P2>),
    /// A circle.
    Circle {
        /// Centre `[x, y]`, metres.
        #[serde(rename = "center")]
        centre: P2,
        /// Radius, metres.
        radius: f64,
    },
}

impl Shape {
    /// Whether `p` is inside (strictly, for polygons up to rounding).
    pub fn contains(&self, p: P2) -> bool {
        match self {
            Shape::Polygon(v) => plane::point_in_polygon(p, v),
            Shape::Circle { centre, radius } => plane::dist(p, *centre) < *radius,
        }
    }

    /// Signed distance to the boundary, metres: positive outside,
    /// negative inside.
    pub(crate) fn signed_distance(&self, p: P2) -> f64 {
        match self {
            Shape::Polygon(v) => {
                let d = plane::dist_to_boundary(p, v);
                if plane::point_in_polygon(p, v) {
                    -d
                } else {
                    d
                }
            }
            Shape::Circle { centre, radius } => plane::dist(p, *centre) - radius,
        }
    }

    /// Least distance of the segment `a`-`b` from the outside of the
    /// shape, metres, when the whole segment is inside; otherwise zero or
    /// less (minus how far the farther end is outside).
    pub(crate) fn inside_clearance(&self, a: P2, b: P2) -> f64 {
        match self {
            // The point of a segment farthest from a centre is an end.
            Shape::Circle { centre, radius } => {
                radius - plane::dist(a, *centre).max(plane::dist(b, *centre))
            }
            Shape::Polygon(v) => {
                let out = self.signed_distance(a).max(self.signed_distance(b));
                if out >= 0.0 {
                    -out
                } else if plane::segment_crosses_boundary(a, b, v) {
                    0.0
                } else {
                    plane::segment_dist_to_boundary(a, b, v)
                }
            }
        }
    }

    /// Least distance of the segment `a`-`b` from the shape, metres, when
    /// the segment misses it; otherwise zero or less (minus how far the
    /// deeper end is inside).
    pub(crate) fn outside_clearance(&self, a: P2, b: P2) -> f64 {
        match self {
            Shape::Circle { centre, radius } => plane::dist_point_segment(*centre, a, b) - radius,
            Shape::Polygon(v) => {
                let deepest = self.signed_distance(a).min(self.signed_distance(b));
                if deepest <= 0.0 {
                    deepest
                } else if plane::segment_crosses_boundary(a, b, v) {
                    0.0
                } else {
                    plane::segment_dist_to_boundary(a, b, v)
                }
            }
        }
    }

    /// A short description for messages: "circle at (x, y) radius r m" or
    /// "polygon of n vertices".
    pub fn describe(&self) -> String {
        match self {
            Shape::Polygon(v) => format!("polygon of {} vertices", v.len()),
            Shape::Circle { centre, radius } => format!(
                "circle at ({:.1}, {:.1}) radius {:.1} m",
                centre[0], centre[1], radius
            ),
        }
    }
}

/// A named fence zone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Zone {
    /// Name for messages.
    pub name: String,
    /// Shape, map metres.
    pub shape: Shape,
}

/// The fence of a mission, map metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fence {
    /// The vehicle must stay inside every one of these.
    pub inclusion: Vec<Zone>,
    /// The vehicle must stay outside every one of these.
    pub exclusion: Vec<Zone>,
    /// Least horizontal distance kept from every fence line, metres.
    pub margin_m: f64,
    /// Altitude fence above home, metres (FENCE_ALT_MAX), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alt_max_m: Option<f64>,
}

/// Which side of a zone a point or leg must keep to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Inside an inclusion zone.
    Inside,
    /// Outside an exclusion zone.
    Outside,
}

/// The zone closest to being broken by a point or leg, and by how much.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nearest<'a> {
    /// The zone.
    pub zone: &'a Zone,
    /// Inclusion or exclusion.
    pub side: Side,
    /// Horizontal clearance from the zone's line on the right side, metres
    /// (zero or negative when broken).
    pub clearance: f64,
}

impl Fence {
    /// Every zone with the side the vehicle must keep to.
    pub fn zones(&self) -> impl Iterator<Item = (&Zone, Side)> {
        self.inclusion
            .iter()
            .map(|z| (z, Side::Inside))
            .chain(self.exclusion.iter().map(|z| (z, Side::Outside)))
    }

    /// The least clearance of the segment `a`-`b` over all zones, and the
    /// zone that sets it (`None` for a fence without zones).
    pub fn segment_clearance(&self, a: P2, b: P2) -> Option<Nearest<'_>> {
        self.zones()
            .map(|(zone, side)| Nearest {
                zone,
                side,
                clearance: match side {
                    Side::Inside => zone.shape.inside_clearance(a, b),
                    Side::Outside => zone.shape.outside_clearance(a, b),
                },
            })
            .min_by(|x, y| x.clearance.total_cmp(&y.clearance))
    }

    /// [`Fence::segment_clearance`] of a single point.
    pub(crate) fn point_clearance(&self, p: P2) -> Option<Nearest<'_>> {
        self.segment_clearance(p, p)
    }

    /// The zone of the fence named `name`, if any.
    pub fn zone(&self, name: &str) -> Option<&Zone> {
        self.zones().map(|(z, _)| z).find(|z| z.name == name)
    }
}

/// A rally point, map metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RallyPoint {
    /// Name for messages.
    pub name: String,
    /// Position `[x, y, z]`, metres above the map datum.
    pub at: [f64; 3],
}

/// A fence or rally setting of the mission file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("key `{key}`: {reason}")]
pub struct FenceError {
    /// Dotted key path (`fence.no_fly[2].polygon`).
    pub key: String,
    /// What is wrong, and where.
    pub reason: String,
}

fn bad(key: impl Into<String>, reason: impl Into<String>) -> FenceError {
    FenceError {
        key: key.into(),
        reason: reason.into(),
    }
}

fn finite(key: &str, vs: impl IntoIterator<Item = f64>) -> Result<(), FenceError> {
    for v in vs {
        if !v.is_finite() {
            return Err(bad(key, format!("must be finite numbers, got {v}")));
        }
    }
    Ok(())
}

fn polygon(key: &str, v: &[[f64; 2]]) -> Result<Shape, FenceError> {
    finite(key, v.iter().flatten().copied())?;
    plane::check_simple(v).map_err(|e| bad(key, e.to_string()))?;
    Ok(Shape::Polygon(v.to_vec()))
}

fn circle(key: &str, c: &CircleConfig) -> Result<Shape, FenceError> {
    finite(key, [c.centre[0], c.centre[1], c.radius])?;
    if c.radius <= 0.0 {
        return Err(bad(
            format!("{key}.radius"),
            format!("must be > 0, got {}", c.radius),
        ));
    }
    Ok(Shape::Circle {
        centre: c.centre,
        radius: c.radius,
    })
}

impl FenceConfig {
    /// The fence over a map of `map_size` metres, with `max_alt_above_home`
    /// as the altitude ceiling when asked for. Checks every shape (finite,
    /// simple polygons, positive radii) and the margin.
    pub fn fence(&self, map_size: [f64; 2], max_alt_above_home: f64) -> Result<Fence, FenceError> {
        finite("fence.margin", [self.margin])?;
        if self.margin < 0.0 {
            return Err(bad(
                "fence.margin",
                format!("must be >= 0, got {}", self.margin),
            ));
        }
        let inclusion = match (&self.inclusion_polygon, &self.inclusion_circle) {
            (Some(_), Some(_)) => {
                return Err(bad(
                    "fence.inclusion_circle",
                    "give inclusion_polygon or inclusion_circle, not both",
                ))
            }
            (Some(p), None) => polygon("fence.inclusion_polygon", p)?,
            (None, Some(c)) => circle("fence.inclusion_circle", c)?,
            (None, None) => {
                let [sx, sy] = map_size;
                Shape::Polygon(vec![[0.0, 0.0], [sx, 0.0], [sx, sy], [0.0, sy]])
            }
        };
        let mut exclusion = Vec::new();
        for (i, z) in self.no_fly.iter().enumerate() {
            let key = format!("fence.no_fly[{i}]");
            let shape = match (&z.circle, &z.polygon) {
                (Some(c), None) => circle(&format!("{key}.circle"), c)?,
                (None, Some(p)) => polygon(&format!("{key}.polygon"), p)?,
                _ => return Err(bad(key, "give exactly one of `circle` and `polygon`")),
            };
            let name = z.name.clone().unwrap_or_else(|| format!("no_fly[{i}]"));
            if exclusion.iter().any(|e: &Zone| e.name == name) {
                return Err(bad(
                    format!("{key}.name"),
                    format!("`{name}` names two zones"),
                ));
            }
            exclusion.push(Zone { name, shape });
        }
        Ok(Fence {
            inclusion: vec![Zone {
                name: "inclusion".into(),
                shape: inclusion,
            }],
            exclusion,
            margin_m: self.margin,
            alt_max_m: self.altitude_ceiling.then_some(max_alt_above_home),
        })
    }
}

/// Refuse a point (start, goal, rally point) that is outside the fence or
/// closer to a fence line than the margin. `key` names it in the error.
pub(crate) fn check_point(fence: &Fence, key: &str, p: [f64; 3]) -> Result<(), FenceError> {
    if let Some(n) = fence.point_clearance([p[0], p[1]]) {
        if n.clearance < fence.margin_m {
            let place = match (n.side, n.clearance > 0.0) {
                (Side::Inside, false) => "outside the inclusion fence".to_string(),
                (Side::Outside, false) => format!("inside no-fly zone `{}`", n.zone.name),
                (_, true) => format!(
                    "{:.2} m from the line of {} `{}`, less than fence.margin {} m",
                    n.clearance,
                    if n.side == Side::Inside {
                        "the inclusion fence"
                    } else {
                        "no-fly zone"
                    },
                    n.zone.name,
                    fence.margin_m
                ),
            };
            return Err(bad(
                key,
                format!(
                    "({}, {}) is {place} ({})",
                    p[0],
                    p[1],
                    n.zone.shape.describe()
                ),
            ));
        }
    }
    Ok(())
}

/// The rally points of the mission file, named, each checked against the
/// fence (before any terrain exists; see [`check_rally_clearance`]).
pub fn rally_points(
    cfg: &[RallyConfig],
    fence: Option<&Fence>,
) -> Result<Vec<RallyPoint>, FenceError> {
    cfg.iter()
        .enumerate()
        .map(|(i, r)| {
            let key = format!("rally[{i}].at");
            finite(&key, r.at)?;
            if let Some(f) = fence {
                check_point(f, &key, r.at)?;
            }
            Ok(RallyPoint {
                name: r.name.clone().unwrap_or_else(|| format!("rally[{i}]")),
                at: r.at,
            })
        })
        .collect()
}

/// Refuse a rally point less than `h_safe` above the terrain (`ground`
/// gives the terrain height, metres above the map datum).
pub fn check_rally_clearance(
    rally: &[RallyPoint],
    ground: &dyn Fn(f64, f64) -> f64,
    h_safe: f64,
) -> Result<(), FenceError> {
    for (i, r) in rally.iter().enumerate() {
        let [x, y, z] = r.at;
        let g = ground(x, y);
        if z - g < h_safe - 1e-9 {
            return Err(bad(
                format!("rally[{i}].at"),
                format!(
                    "rally point `{}` at ({x}, {y}, {z}) is {:.2} m above the terrain ({g:.2} m); it needs h_safe {h_safe} m",
                    r.name,
                    z - g
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(text: &str) -> FenceConfig {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn default_inclusion_is_the_map() {
        let f = cfg("").fence([100.0, 80.0], 120.0).unwrap();
        assert_eq!(f.inclusion.len(), 1);
        assert_eq!(
            f.inclusion[0].shape,
            Shape::Polygon(vec![[0.0, 0.0], [100.0, 0.0], [100.0, 80.0], [0.0, 80.0]])
        );
        assert_eq!(f.margin_m, 2.0);
        assert_eq!(f.alt_max_m, Some(120.0));
    }

    #[test]
    fn legs_are_judged_over_their_whole_length() {
        let f =
            cfg("[[no_fly]]\nname = \"school\"\ncircle = { center = [50.0, 50.0], radius = 10.0 }")
                .fence([100.0, 100.0], 100.0)
                .unwrap();
        // Both ends far outside the circle, the leg through its centre.
        let n = f.segment_clearance([10.0, 10.0], [90.0, 90.0]).unwrap();
        assert_eq!(n.zone.name, "school");
        assert!((n.clearance + 10.0).abs() < 1e-9, "{}", n.clearance);
        // A leg passing 15 m from the centre clears it by 5 m.
        let n = f
            .segment_clearance([0.0 + 5.0, 65.0], [95.0, 65.0])
            .unwrap();
        assert!((n.clearance - 5.0).abs() < 1e-9);
        // Near the map edge the inclusion fence sets the clearance.
        let n = f.segment_clearance([1.0, 20.0], [30.0, 20.0]).unwrap();
        assert_eq!((n.zone.name.as_str(), n.side), ("inclusion", Side::Inside));
        assert!((n.clearance - 1.0).abs() < 1e-9);
        // A polygon zone crossed with both ends outside it.
        let f =
            cfg("[[no_fly]]\npolygon = [[40.0, 40.0], [60.0, 40.0], [60.0, 60.0], [40.0, 60.0]]")
                .fence([100.0, 100.0], 100.0)
                .unwrap();
        let n = f.segment_clearance([30.0, 50.0], [70.0, 50.0]).unwrap();
        assert_eq!(n.zone.name, "no_fly[0]");
        assert!(n.clearance <= 0.0);
    }

    #[test]
    fn bad_shapes_are_refused_by_key() {
        let e = cfg("[[no_fly]]\npolygon = [[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]]")
            .fence([100.0, 100.0], 100.0)
            .unwrap_err();
        assert_eq!(e.key, "fence.no_fly[0].polygon");
        assert!(e.reason.contains("self-intersecting"), "{e}");
        let e = cfg("[[no_fly]]\ncircle = { center = [1.0, 2.0], radius = 0.0 }")
            .fence([100.0, 100.0], 100.0)
            .unwrap_err();
        assert_eq!(e.key, "fence.no_fly[0].circle.radius");
        let e = cfg("[[no_fly]]\nname = \"x\"")
            .fence([100.0, 100.0], 100.0)
            .unwrap_err();
        assert_eq!(e.key, "fence.no_fly[0]");
    }

    #[test]
    fn points_outside_the_fence_are_named() {
        let f =
            cfg("[[no_fly]]\nname = \"pond\"\ncircle = { center = [50.0, 50.0], radius = 10.0 }")
                .fence([100.0, 100.0], 100.0)
                .unwrap();
        let e = check_point(&f, "start", [50.0, 55.0, 10.0]).unwrap_err();
        assert_eq!(e.key, "start");
        assert!(e.reason.contains("inside no-fly zone `pond`"), "{e}");
        let e = check_point(&f, "goal", [101.0, 50.0, 10.0]).unwrap_err();
        assert!(e.reason.contains("outside the inclusion fence"), "{e}");
        let e = check_point(&f, "goal", [99.0, 50.0, 10.0]).unwrap_err();
        assert!(e.reason.contains("less than fence.margin"), "{e}");
        assert_eq!(check_point(&f, "goal", [90.0, 90.0, 10.0]), Ok(()));
    }

    #[test]
    fn rally_points_need_clearance() {
        let r = rally_points(
            &[RallyConfig {
                name: Some("field".into()),
                at: [20.0, 20.0, 15.0],
            }],
            None,
        )
        .unwrap();
        let ground = |_: f64, _: f64| 8.0;
        let e = check_rally_clearance(&r, &ground, 10.0).unwrap_err();
        assert_eq!(e.key, "rally[0].at");
        assert!(
            e.reason.contains("`field`") && e.reason.contains("7.00 m"),
            "{e}"
        );
        assert_eq!(check_rally_clearance(&r, &ground, 5.0), Ok(()));
    }
}
