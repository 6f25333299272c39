//! The fence and rally points as files and links carry them: WGS84
//! degrees, metres, and an inclusion flag per shape, as QGroundControl's
//! `geoFence` / `rallyPoints` and the MAVLink fence and rally protocols
//! hold them. The map-side model is `mission::fence`; the two meet here
//! through the mission's [`Anchor`].

use crate::frames::Geodetic;
use crate::mission::fence::{Fence, RallyPoint, Shape, Zone};
use crate::mission::model::{Anchor, MapPoint};
use serde::{Deserialize, Serialize};

/// A fence polygon, WGS84.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RawPolygon {
    /// Keep inside (true) or outside (false).
    pub inclusion: bool,
    /// Vertices `[lat, lon]`, degrees, in order, not closed.
    pub vertices: Vec<[f64; 2]>,
}

/// A fence circle, WGS84.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RawCircle {
    /// Keep inside (true) or outside (false).
    pub inclusion: bool,
    /// Centre `[lat, lon]`, degrees.
    #[serde(rename = "center")]
    pub centre: [f64; 2],
    /// Radius, metres.
    pub radius_m: f64,
}

/// A rally point, WGS84 with the altitude relative to home.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RawRally {
    /// Latitude, degrees.
    pub lat: f64,
    /// Longitude, degrees.
    pub lon: f64,
    /// Altitude above home, metres (MAV_FRAME_GLOBAL_RELATIVE_ALT).
    pub alt_rel: f64,
}

/// A whole fence, WGS84: what a .plan's `geoFence` holds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RawFence {
    /// Polygons, in file order.
    pub polygons: Vec<RawPolygon>,
    /// Circles, in file order.
    pub circles: Vec<RawCircle>,
    /// Breach return point `[lat, lon, alt]` (QGroundControl's; altitude
    /// relative to home), if any.
    pub breach_return: Option<[f64; 3]>,
}

/// A fence shape that no autopilot should be given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{what}: {reason}")]
pub struct RawFenceError {
    /// Which shape, in the file's terms (`geoFence.polygons[1]`).
    pub what: String,
    /// Why.
    pub reason: String,
}

impl RawFence {
    /// Refuse polygons that are not simple (fewer than three vertices,
    /// repeated vertices, crossing edges) and circles without a positive
    /// radius. The test runs on [lat, lon] as plane coordinates: over a
    /// fence's extent that is an affine image of the ground, which keeps
    /// crossings crossings.
    pub fn validate(&self) -> Result<(), RawFenceError> {
        for (i, p) in self.polygons.iter().enumerate() {
            crate::util::plane::check_simple(&p.vertices).map_err(|e| RawFenceError {
                what: format!(
                    "geoFence.polygons[{i}] ({} polygon)",
                    if p.inclusion {
                        "inclusion"
                    } else {
                        "exclusion"
                    }
                ),
                reason: e.to_string(),
            })?;
        }
        for (i, c) in self.circles.iter().enumerate() {
            if !(c.radius_m > 0.0 && c.radius_m.is_finite()) {
                return Err(RawFenceError {
                    what: format!("geoFence.circles[{i}]"),
                    reason: format!("radius {} m is not a positive length", c.radius_m),
                });
            }
        }
        Ok(())
    }

    /// No shapes and no breach return point.
    pub fn is_empty(&self) -> bool {
        self.polygons.is_empty() && self.circles.is_empty() && self.breach_return.is_none()
    }

    /// The fence of `fence` in WGS84 through `anchor`.
    pub fn from_fence(fence: &Fence, anchor: &Anchor) -> RawFence {
        let ll = |p: [f64; 2]| {
            let g = anchor.to_geodetic(MapPoint {
                x: p[0],
                y: p[1],
                z: anchor.home_map().z,
            });
            [g.lat_deg, g.lon_deg]
        };
        let mut out = RawFence::default();
        for (zone, side) in fence.zones() {
            let inclusion = side == crate::mission::fence::Side::Inside;
            match &zone.shape {
                Shape::Polygon(v) => out.polygons.push(RawPolygon {
                    inclusion,
                    vertices: v.iter().map(|p| ll(*p)).collect(),
                }),
                Shape::Circle { centre, radius } => out.circles.push(RawCircle {
                    inclusion,
                    centre: ll(*centre),
                    radius_m: *radius,
                }),
            }
        }
        out
    }

    /// The fence over the map through `anchor`, with `margin_m` and the
    /// altitude ceiling given. Zones are named by kind and file position
    /// (`polygon[0]`, `circle[1]`): files carry no names.
    pub fn to_fence(&self, anchor: &Anchor, margin_m: f64, alt_max_m: Option<f64>) -> Fence {
        let xy = |p: [f64; 2]| {
            let m = anchor.to_map(Geodetic {
                lat_deg: p[0],
                lon_deg: p[1],
                height_m: anchor.home().alt_amsl,
            });
            [m.x, m.y]
        };
        let mut fence = Fence {
            inclusion: Vec::new(),
            exclusion: Vec::new(),
            margin_m,
            alt_max_m,
        };
        let mut put = |inclusion: bool, zone: Zone| {
            if inclusion {
                fence.inclusion.push(zone)
            } else {
                fence.exclusion.push(zone)
            }
        };
        for (i, p) in self.polygons.iter().enumerate() {
            put(
                p.inclusion,
                Zone {
                    name: format!("polygon[{i}]"),
                    shape: Shape::Polygon(p.vertices.iter().map(|v| xy(*v)).collect()),
                },
            );
        }
        for (i, c) in self.circles.iter().enumerate() {
            put(
                c.inclusion,
                Zone {
                    name: format!("circle[{i}]"),
                    shape: Shape::Circle {
                        centre: xy(c.centre),
                        radius: c.radius_m,
                    },
                },
            );
        }
        fence
    }
}

impl RawRally {
    /// A rally point of the map in WGS84 through `anchor`.
    pub fn from_point(r: &RallyPoint, anchor: &Anchor) -> RawRally {
        let g = anchor.to_geodetic(MapPoint::from_array(r.at));
        RawRally {
            lat: g.lat_deg,
            lon: g.lon_deg,
            alt_rel: g.height_m - anchor.home().alt_amsl,
        }
    }

    /// The rally point over the map through `anchor`, named `name`.
    pub fn to_point(&self, anchor: &Anchor, name: String) -> RallyPoint {
        let m = anchor.to_map(Geodetic {
            lat_deg: self.lat,
            lon_deg: self.lon,
            height_m: anchor.home().alt_amsl + self.alt_rel,
        });
        RallyPoint {
            name,
            at: m.to_array(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::fence::FenceConfig;
    use crate::mission::raw::RawHome;

    #[test]
    fn map_and_wgs84_round_trip() {
        let anchor = Anchor::new(
            RawHome {
                lat: -35.363262,
                lon: 149.165237,
                alt_amsl: 584.0,
            },
            MapPoint {
                x: 10.0,
                y: 10.0,
                z: 0.5,
            },
        )
        .unwrap();
        let cfg: FenceConfig =
            toml::from_str("[[no_fly]]\ncircle = { center = [50.0, 40.0], radius = 12.0 }")
                .unwrap();
        let fence = cfg.fence([100.0, 100.0], 100.0).unwrap();
        let raw = RawFence::from_fence(&fence, &anchor);
        assert_eq!(raw.polygons.len(), 1);
        assert!(raw.polygons[0].inclusion);
        assert!(!raw.circles[0].inclusion);
        let back = raw.to_fence(&anchor, 2.0, Some(100.0));
        let Shape::Circle { centre, radius } = back.exclusion[0].shape else {
            panic!("circle expected")
        };
        assert!((centre[0] - 50.0).abs() < 1e-6 && (centre[1] - 40.0).abs() < 1e-6);
        assert_eq!(radius, 12.0);
        let r = RallyPoint {
            name: "a".into(),
            at: [30.0, 70.0, 25.0],
        };
        let raw = RawRally::from_point(&r, &anchor);
        assert!((raw.alt_rel - 24.5).abs() < 1e-3, "{}", raw.alt_rel);
        let back = raw.to_point(&anchor, "a".into());
        for k in 0..3 {
            assert!((back.at[k] - r.at[k]).abs() < 1e-6);
        }
    }
}
