//! The checks a fence and its rally points pass before they go to a
//! vehicle with the mission: every polygon simple, home and the take-off
//! inside every inclusion zone and outside every exclusion zone, every
//! rally point inside the fence and above the terrain. Nothing is sent
//! when any fails.
//!
//! The checks work on the files' own WGS84 positions: zones are placed on
//! the tangent plane at home (the shapes a vehicle flies are small enough
//! that the plane is exact to millimetres over them).

use crate::frames::Geodetic;
use crate::mission::fence::raw::{RawFence, RawFenceError, RawRally};
use crate::mission::fence::{Fence, Side};
use crate::mission::model::{Anchor, MapPoint};
use crate::mission::raw::RawMission;

/// Why a mission's fence or rally points must not be uploaded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FenceUploadError {
    /// A shape is unusable (self-intersecting polygon, bad radius).
    #[error(transparent)]
    Shape(#[from] RawFenceError),
    /// There is a fence but no home to place it and the mission by.
    #[error("mission.plannedHomePosition: missing; a fence cannot be checked against the mission without it")]
    NoHome,
    /// Home or the first position item is outside the fence.
    #[error("{what} at ({lat:.7}, {lon:.7}) is {place}")]
    StartOutside {
        /// `home` or `item N`.
        what: String,
        /// Latitude, degrees.
        lat: f64,
        /// Longitude, degrees.
        lon: f64,
        /// "outside the inclusion fence (polygon[0])" or "inside exclusion zone circle[1]".
        place: String,
    },
    /// A rally point is outside the fence.
    #[error("rallyPoints.points[{index}] at ({lat:.7}, {lon:.7}) is {place}")]
    RallyOutside {
        /// Rally point index.
        index: usize,
        /// Latitude, degrees.
        lat: f64,
        /// Longitude, degrees.
        lon: f64,
        /// Where it is.
        place: String,
    },
    /// A rally point is at or below the terrain.
    #[error("rallyPoints.points[{index}] at ({lat:.7}, {lon:.7}) is at {alt_amsl:.1} m AMSL, not above the terrain there ({ground_amsl:.1} m AMSL)")]
    RallyUnderTerrain {
        /// Rally point index.
        index: usize,
        /// Latitude, degrees.
        lat: f64,
        /// Longitude, degrees.
        lon: f64,
        /// Its altitude, metres AMSL.
        alt_amsl: f64,
        /// The terrain there, metres AMSL.
        ground_amsl: f64,
    },
    /// The ground data has no height under a rally point (outside the DEM,
    /// or a void): its clearance cannot be known.
    #[error("rallyPoints.points[{index}] at ({lat:.7}, {lon:.7}): the terrain data has no height there, so its clearance cannot be checked")]
    RallyNoTerrain {
        /// Rally point index.
        index: usize,
        /// Latitude, degrees.
        lat: f64,
        /// Longitude, degrees.
        lon: f64,
    },
}

fn place(fence: &Fence, p: [f64; 2]) -> Option<String> {
    // Broken only: the margin is the planner's business, not the vehicle's.
    let n = fence.point_clearance(p)?;
    (n.clearance <= 0.0).then(|| match n.side {
        Side::Inside => format!("outside the inclusion fence ({})", n.zone.name),
        Side::Outside => format!("inside exclusion zone {}", n.zone.name),
    })
}

/// Check `fence` and `rally` for upload with `mission`. `ground_amsl`
/// gives the terrain height AMSL at (lat, lon) degrees where known; when
/// it is given, a rally point where it knows no height is refused.
pub fn check_for_upload(
    mission: &RawMission,
    fence: &RawFence,
    rally: &[RawRally],
    ground_amsl: Option<&dyn Fn(f64, f64) -> Option<f64>>,
) -> Result<(), FenceUploadError> {
    fence.validate()?;
    if !fence.polygons.is_empty() || !fence.circles.is_empty() {
        check_inside(mission, fence, rally)?;
    }
    let (Some(ground), Some(home)) = (ground_amsl, mission.home) else {
        return Ok(());
    };
    for (index, r) in rally.iter().enumerate() {
        let alt_amsl = home.alt_amsl + r.alt_rel;
        let Some(g) = ground(r.lat, r.lon) else {
            return Err(FenceUploadError::RallyNoTerrain {
                index,
                lat: r.lat,
                lon: r.lon,
            });
        };
        if alt_amsl <= g {
            return Err(FenceUploadError::RallyUnderTerrain {
                index,
                lat: r.lat,
                lon: r.lon,
                alt_amsl,
                ground_amsl: g,
            });
        }
    }
    Ok(())
}

/// Home, the first positioned item and every rally point inside the
/// fence's zones, placed on the tangent plane at home.
fn check_inside(
    mission: &RawMission,
    fence: &RawFence,
    rally: &[RawRally],
) -> Result<(), FenceUploadError> {
    let home = mission.home.ok_or(FenceUploadError::NoHome)?;
    let anchor = Anchor::new(home, MapPoint::ORIGIN).map_err(|_| FenceUploadError::NoHome)?;
    let map = fence.to_fence(&anchor, 0.0, None);
    let xy = |lat: f64, lon: f64| {
        let m = anchor.to_map(Geodetic {
            lat_deg: lat,
            lon_deg: lon,
            height_m: home.alt_amsl,
        });
        [m.x, m.y]
    };
    let mut starts = vec![("home".to_string(), home.lat, home.lon)];
    if let Some((i, it)) = mission
        .items
        .iter()
        .enumerate()
        .find(|(_, it)| it.frame != 2 && (it.lat != 0.0 || it.lon != 0.0))
    {
        starts.push((format!("item {}", i + 1), it.lat, it.lon));
    }
    for (what, lat, lon) in starts {
        if let Some(place) = place(&map, xy(lat, lon)) {
            return Err(FenceUploadError::StartOutside {
                what,
                lat,
                lon,
                place,
            });
        }
    }
    for (index, r) in rally.iter().enumerate() {
        if let Some(place) = place(&map, xy(r.lat, r.lon)) {
            return Err(FenceUploadError::RallyOutside {
                index,
                lat: r.lat,
                lon: r.lon,
                place,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::fence::raw::{RawCircle, RawPolygon};
    use crate::mission::raw::{Firmware, RawHome, RawItem};

    fn mission() -> RawMission {
        RawMission {
            firmware: Firmware::ArduPilot,
            home: Some(RawHome {
                lat: -35.0,
                lon: 149.0,
                alt_amsl: 500.0,
            }),
            items: vec![RawItem {
                command: 22,
                frame: 3,
                params: [0.0; 4],
                lat: -35.0,
                lon: 149.0,
                alt: 20.0,
                autocontinue: true,
            }],
        }
    }

    fn square(inclusion: bool, c: [f64; 2], d: f64) -> RawPolygon {
        RawPolygon {
            inclusion,
            vertices: vec![
                [c[0] - d, c[1] - d],
                [c[0] - d, c[1] + d],
                [c[0] + d, c[1] + d],
                [c[0] + d, c[1] - d],
            ],
        }
    }

    #[test]
    fn start_outside_and_rally_problems_are_named() {
        let m = mission();
        let inside = RawFence {
            polygons: vec![square(true, [-35.0, 149.0], 0.01)],
            ..Default::default()
        };
        assert_eq!(check_for_upload(&m, &inside, &[], None), Ok(()));
        let away = RawFence {
            polygons: vec![square(true, [-35.1, 149.0], 0.01)],
            ..Default::default()
        };
        let e = check_for_upload(&m, &away, &[], None)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "home at (-35.0000000, 149.0000000) is outside the inclusion fence (polygon[0])"
            ),
            "{e}"
        );
        let zone = RawFence {
            circles: vec![RawCircle {
                inclusion: false,
                centre: [-35.0, 149.0],
                radius_m: 50.0,
            }],
            ..Default::default()
        };
        let e = check_for_upload(&m, &zone, &[], None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("inside exclusion zone circle[0]"), "{e}");
        let rally = [RawRally {
            lat: -35.05,
            lon: 149.0,
            alt_rel: 30.0,
        }];
        let e = check_for_upload(&m, &inside, &rally, None)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("rallyPoints.points[0]") && e.contains("outside the inclusion fence"),
            "{e}"
        );
        let near = [RawRally {
            lat: -35.001,
            lon: 149.0,
            alt_rel: 30.0,
        }];
        let hill = |_: f64, _: f64| Some(540.0);
        let e = check_for_upload(&m, &inside, &near, Some(&hill))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("530.0 m AMSL, not above the terrain there (540.0 m AMSL)"),
            "{e}"
        );
        let bow = RawFence {
            polygons: vec![RawPolygon {
                inclusion: true,
                vertices: vec![
                    [-35.01, 148.99],
                    [-34.99, 149.01],
                    [-35.01, 149.01],
                    [-34.99, 148.99],
                ],
            }],
            ..Default::default()
        };
        let e = check_for_upload(&m, &bow, &[], None)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("geoFence.polygons[0]") && e.contains("self-intersecting"),
            "{e}"
        );
    }
}
