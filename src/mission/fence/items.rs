//! The fence and rally points as mission items, for the MAVLink mission
//! protocol's fence (mission_type 1) and rally (mission_type 2) lists, as
//! QGroundControl sends them.
//!
//! Fence items (MAV_FRAME_GLOBAL, as QGroundControl's GeoFenceManager
//! builds them): a polygon is one MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
//! (5001) or _EXCLUSION (5002) item per vertex, each with param1 = the
//! polygon's vertex count; a circle is one MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION
//! (5003) or _EXCLUSION (5004) with param1 = the radius in metres; a breach
//! return point is MAV_CMD_NAV_FENCE_RETURN_POINT (5000) with its altitude
//! relative to home. Rally points are MAV_CMD_NAV_RALLY_POINT (5100) in
//! MAV_FRAME_GLOBAL_RELATIVE_ALT. Neither list has a home slot, on any
//! firmware.
//!
//! Firmware limits, refused here before anything is sent, and storage
//! quirks, met here so that what is sent is what the vehicle keeps:
//! - ArduPilot (MissionItemProtocol_Fence): a polygon's vertex count must
//!   fit param1 <= 255; rally altitudes are stored as int16 metres
//!   (AP_Rally's RallyLocation), so they must lie in -32768..=32767 m and
//!   are sent rounded to the metre; circle radii are stored as whole
//!   metres (AC_PolyFence_loader), so an exclusion radius is sent rounded
//!   up and an inclusion radius rounded down (the fence only grows
//!   stricter);
//! - PX4 (dataman): at most 64 fence items (DM_KEY_FENCE_POINTS_MAX) and
//!   32 rally points (DM_KEY_SAFE_POINTS_MAX).

use crate::mission::fence::raw::{RawCircle, RawFence, RawPolygon, RawRally};
use crate::mission::raw::{Firmware, RawItem};

/// MAV_CMD_NAV_FENCE_RETURN_POINT.
pub(crate) const CMD_RETURN_POINT: u16 = 5000;
/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION.
pub(crate) const CMD_POLYGON_INCLUSION: u16 = 5001;
/// MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION.
pub(crate) const CMD_POLYGON_EXCLUSION: u16 = 5002;
/// MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION.
pub(crate) const CMD_CIRCLE_INCLUSION: u16 = 5003;
/// MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION.
pub(crate) const CMD_CIRCLE_EXCLUSION: u16 = 5004;
/// MAV_CMD_NAV_RALLY_POINT.
pub(crate) const CMD_RALLY_POINT: u16 = 5100;
/// Most vertices ArduPilot takes in one polygon (param1 <= 255).
pub(crate) const ARDUPILOT_MAX_VERTICES: usize = 255;
/// Most fence items PX4 stores.
pub(crate) const PX4_MAX_FENCE_ITEMS: usize = 64;
/// Most rally points PX4 stores.
pub(crate) const PX4_MAX_RALLY_POINTS: usize = 32;

const FRAME_GLOBAL: u8 = 0;
const FRAME_RELATIVE: u8 = 3;

/// Why a fence or rally list cannot go to a vehicle.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FenceItemError {
    /// A polygon has more vertices than the firmware takes.
    #[error("geoFence.polygons[{index}]: {vertices} vertices; ArduPilot takes at most {ARDUPILOT_MAX_VERTICES} per polygon")]
    TooManyVertices {
        /// Polygon index in the file.
        index: usize,
        /// Its vertices.
        vertices: usize,
    },
    /// A rally altitude does not fit ArduPilot's int16 metres.
    #[error("rallyPoints.points[{index}]: altitude {alt} m above home does not fit ArduPilot's int16 metres")]
    RallyAltitude {
        /// Rally point index.
        index: usize,
        /// Its altitude, metres.
        alt: f64,
    },
    /// More items than the firmware stores.
    #[error("{what}: {count} items; PX4 stores at most {limit}")]
    TooManyItems {
        /// `geoFence` or `rallyPoints`.
        what: &'static str,
        /// Items needed.
        count: usize,
        /// PX4's limit.
        limit: usize,
    },
    /// A downloaded fence list is not a sequence of whole shapes.
    #[error("fence item {index}: {reason}")]
    Malformed {
        /// Item index.
        index: usize,
        /// Why.
        reason: String,
    },
}

fn item(command: u16, frame: u8, param1: f32, lat: f64, lon: f64, alt: f32) -> RawItem {
    RawItem {
        command,
        frame,
        params: [param1, 0.0, 0.0, 0.0],
        lat,
        lon,
        alt,
        autocontinue: true,
    }
}

/// The fence list for `firmware`.
pub fn fence_items(fence: &RawFence, firmware: Firmware) -> Result<Vec<RawItem>, FenceItemError> {
    let mut out = Vec::new();
    if let Some([lat, lon, alt]) = fence.breach_return {
        out.push(item(
            CMD_RETURN_POINT,
            FRAME_RELATIVE,
            0.0,
            lat,
            lon,
            alt as f32,
        ));
    }
    for (index, p) in fence.polygons.iter().enumerate() {
        let n = p.vertices.len();
        if firmware == Firmware::ArduPilot && n > ARDUPILOT_MAX_VERTICES {
            return Err(FenceItemError::TooManyVertices { index, vertices: n });
        }
        let cmd = if p.inclusion {
            CMD_POLYGON_INCLUSION
        } else {
            CMD_POLYGON_EXCLUSION
        };
        for v in &p.vertices {
            out.push(item(cmd, FRAME_GLOBAL, n as f32, v[0], v[1], 0.0));
        }
    }
    for c in &fence.circles {
        let (cmd, whole) = if c.inclusion {
            (CMD_CIRCLE_INCLUSION, c.radius_m.floor().max(1.0))
        } else {
            (CMD_CIRCLE_EXCLUSION, c.radius_m.ceil())
        };
        let radius = if firmware == Firmware::ArduPilot {
            whole
        } else {
            c.radius_m
        };
        out.push(item(
            cmd,
            FRAME_GLOBAL,
            radius as f32,
            c.centre[0],
            c.centre[1],
            0.0,
        ));
    }
    if firmware == Firmware::Px4 && out.len() > PX4_MAX_FENCE_ITEMS {
        return Err(FenceItemError::TooManyItems {
            what: "geoFence",
            count: out.len(),
            limit: PX4_MAX_FENCE_ITEMS,
        });
    }
    Ok(out)
}

/// The rally list for `firmware`.
pub fn rally_items(rally: &[RawRally], firmware: Firmware) -> Result<Vec<RawItem>, FenceItemError> {
    if firmware == Firmware::Px4 && rally.len() > PX4_MAX_RALLY_POINTS {
        return Err(FenceItemError::TooManyItems {
            what: "rallyPoints",
            count: rally.len(),
            limit: PX4_MAX_RALLY_POINTS,
        });
    }
    rally
        .iter()
        .enumerate()
        .map(|(index, r)| {
            let fits = (f64::from(i16::MIN)..=f64::from(i16::MAX)).contains(&r.alt_rel.round());
            if firmware == Firmware::ArduPilot && !fits {
                return Err(FenceItemError::RallyAltitude {
                    index,
                    alt: r.alt_rel,
                });
            }
            let alt = if firmware == Firmware::ArduPilot {
                r.alt_rel.round()
            } else {
                r.alt_rel
            };
            Ok(item(
                CMD_RALLY_POINT,
                FRAME_RELATIVE,
                0.0,
                r.lat,
                r.lon,
                alt as f32,
            ))
        })
        .collect()
}

/// Refuse a fence or rally list that `firmware` cannot take: what an
/// upload to it would refuse, judged before any file is written or any
/// link opened. A mission for no firmware in particular (`Generic`) may
/// go to either, so it is held to both ArduPilot's and PX4's limits.
pub fn check_firmware_limits(
    fence: &RawFence,
    rally: &[RawRally],
    firmware: Firmware,
) -> Result<(), FenceItemError> {
    let targets: &[Firmware] = match firmware {
        Firmware::Generic => &[Firmware::ArduPilot, Firmware::Px4],
        Firmware::ArduPilot => &[Firmware::ArduPilot],
        Firmware::Px4 => &[Firmware::Px4],
    };
    for &fw in targets {
        fence_items(fence, fw)?;
        rally_items(rally, fw)?;
    }
    Ok(())
}

/// The fence a downloaded fence list holds.
pub fn fence_from_items(items: &[RawItem]) -> Result<RawFence, FenceItemError> {
    let mut fence = RawFence::default();
    let mut i = 0;
    while i < items.len() {
        let it = &items[i];
        match it.command {
            CMD_RETURN_POINT => {
                fence.breach_return = Some([it.lat, it.lon, f64::from(it.alt)]);
                i += 1;
            }
            CMD_POLYGON_INCLUSION | CMD_POLYGON_EXCLUSION => {
                let n = it.params[0];
                if !(n >= 3.0 && n.fract() == 0.0) {
                    return Err(FenceItemError::Malformed {
                        index: i,
                        reason: format!("vertex count {n} is not a whole number of at least 3"),
                    });
                }
                let n = n as usize;
                let run = items
                    .get(i..i + n)
                    .ok_or_else(|| FenceItemError::Malformed {
                        index: i,
                        reason: format!("polygon of {n} vertices runs past the end of the list"),
                    })?;
                if run
                    .iter()
                    .any(|v| v.command != it.command || v.params[0] != it.params[0])
                {
                    return Err(FenceItemError::Malformed {
                        index: i,
                        reason: format!("the {n} vertices of the polygon are not all alike"),
                    });
                }
                fence.polygons.push(RawPolygon {
                    inclusion: it.command == CMD_POLYGON_INCLUSION,
                    vertices: run.iter().map(|v| [v.lat, v.lon]).collect(),
                });
                i += n;
            }
            CMD_CIRCLE_INCLUSION | CMD_CIRCLE_EXCLUSION => {
                fence.circles.push(RawCircle {
                    inclusion: it.command == CMD_CIRCLE_INCLUSION,
                    centre: [it.lat, it.lon],
                    radius_m: f64::from(it.params[0]),
                });
                i += 1;
            }
            other => {
                return Err(FenceItemError::Malformed {
                    index: i,
                    reason: format!("MAV_CMD {other} is not a fence item"),
                })
            }
        }
    }
    Ok(fence)
}

/// The rally points a downloaded rally list holds (items of other
/// commands are skipped).
pub fn rally_from_items(items: &[RawItem]) -> Vec<RawRally> {
    items
        .iter()
        .filter(|i| i.command == CMD_RALLY_POINT)
        .map(|i| RawRally {
            lat: i.lat,
            lon: i.lon,
            alt_rel: f64::from(i.alt),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fence(vertices: usize) -> RawFence {
        RawFence {
            polygons: vec![RawPolygon {
                inclusion: true,
                vertices: (0..vertices)
                    .map(|k| {
                        let a = k as f64 / vertices as f64 * std::f64::consts::TAU;
                        [-35.36 + 0.001 * a.sin(), 149.16 + 0.001 * a.cos()]
                    })
                    .collect(),
            }],
            circles: vec![RawCircle {
                inclusion: false,
                centre: [-35.3605, 149.1605],
                radius_m: 20.0,
            }],
            breach_return: Some([-35.36, 149.16, 30.0]),
        }
    }

    #[test]
    fn fence_items_round_trip_in_qgc_frames() {
        let f = fence(5);
        let items = fence_items(&f, Firmware::ArduPilot).unwrap();
        assert_eq!(items.len(), 1 + 5 + 1);
        assert_eq!((items[0].command, items[0].frame), (CMD_RETURN_POINT, 3));
        assert!(items[1..6]
            .iter()
            .all(|i| i.command == 5001 && i.frame == 0 && i.params[0] == 5.0));
        assert_eq!((items[6].command, items[6].params[0]), (5004, 20.0));
        assert_eq!(fence_from_items(&items).unwrap(), f);
        let rally = [RawRally {
            lat: -35.361,
            lon: 149.161,
            alt_rel: 40.0,
        }];
        let r = rally_items(&rally, Firmware::Px4).unwrap();
        assert_eq!((r[0].command, r[0].frame, r[0].alt), (5100, 3, 40.0));
        assert_eq!(rally_from_items(&r), rally);
        // ArduPilot keeps whole metres: altitudes rounded, radii made stricter.
        let odd = RawFence {
            circles: vec![
                RawCircle {
                    inclusion: false,
                    centre: [0.0, 0.0],
                    radius_m: 12.2,
                },
                RawCircle {
                    inclusion: true,
                    centre: [0.0, 0.0],
                    radius_m: 99.7,
                },
            ],
            ..Default::default()
        };
        let items = fence_items(&odd, Firmware::ArduPilot).unwrap();
        assert_eq!((items[0].params[0], items[1].params[0]), (13.0, 99.0));
        let r = rally_items(
            &[RawRally {
                alt_rel: 69.6,
                ..rally[0]
            }],
            Firmware::ArduPilot,
        )
        .unwrap();
        assert_eq!(r[0].alt, 70.0);
    }

    #[test]
    fn firmware_limits_are_refused_by_name() {
        let e = fence_items(&fence(256), Firmware::ArduPilot).unwrap_err();
        assert_eq!(
            e.to_string(),
            "geoFence.polygons[0]: 256 vertices; ArduPilot takes at most 255 per polygon"
        );
        assert!(fence_items(&fence(255), Firmware::ArduPilot).is_ok());
        let e = fence_items(&fence(70), Firmware::Px4).unwrap_err();
        assert!(
            matches!(e, FenceItemError::TooManyItems { count: 72, .. }),
            "{e}"
        );
        let high = [RawRally {
            lat: 0.0,
            lon: 0.0,
            alt_rel: 40_000.0,
        }];
        assert!(matches!(
            rally_items(&high, Firmware::ArduPilot),
            Err(FenceItemError::RallyAltitude { index: 0, .. })
        ));
        let bad = vec![item(5001, 0, 4.0, 0.0, 0.0, 0.0); 3];
        assert!(matches!(
            fence_from_items(&bad),
            Err(FenceItemError::Malformed { index: 0, .. })
        ));
    }
}
