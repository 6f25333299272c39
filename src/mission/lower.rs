//! Lowering the typed mission to raw MAVLink items for one firmware and
//! one altitude reference: the only place the model's items become MAV_CMD
//! and MAV_FRAME numbers.
//!
//! Firmware rules (MAVLink mission protocol, ArduPilot AP_Mission, PX4
//! mavlink_mission):
//! - ArduPilot: the first item must be NAV_TAKEOFF (Copter refuses AUTO
//!   from the ground otherwise); NaN appears only in param4 (yaw) of
//!   WAYPOINT / LAND / TAKEOFF; DO and RTL items carry frame 3 as Mission
//!   Planner writes them. Home is `RawMission::home`, the link layer adds
//!   the seq-0 placeholder.
//! - PX4: RTL and DO items in MAV_FRAME_MISSION (2); the terrain frame is
//!   refused by the autopilot (UNSUPPORTED_FRAME), so it is refused here with
//!   a clear error instead.
//! - Generic: like PX4 for frames, terrain allowed.

use super::formats::plan_json::WaypointRecord;
use super::limits::AltitudeReference;
use super::model::{Item, Mission, Position};
use super::raw::{Firmware, RawItem, RawMission};

/// Why a mission cannot be written for a firmware.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LowerError {
    /// PX4 has no terrain-relative mission frame.
    #[error("PX4 refuses terrain-frame mission items (MAV_FRAME_GLOBAL_TERRAIN_ALT); export with --alt-ref relative or amsl")]
    Px4TerrainFrame,
    /// ArduPilot Copter needs NAV_TAKEOFF as the first item.
    #[error("item 1 is {found}, but ArduPilot needs NAV_TAKEOFF as the first item to start AUTO from the ground")]
    ArduPilotNeedsTakeoff {
        /// What the first item is.
        found: String,
    },
    /// A value does not fit a MAVLink float / a usable range.
    #[error("item {index} ({what}): {reason}")]
    BadValue {
        /// 1-based item number.
        index: usize,
        /// Which item.
        what: String,
        /// Why.
        reason: String,
    },
}

/// Lower `mission` for `firmware` with position altitudes in `alt_ref`.
pub fn lower(
    mission: &Mission,
    firmware: Firmware,
    alt_ref: AltitudeReference,
) -> Result<RawMission, LowerError> {
    if firmware == Firmware::Px4 && alt_ref == AltitudeReference::Terrain {
        return Err(LowerError::Px4TerrainFrame);
    }
    if firmware == Firmware::ArduPilot {
        match mission.items.first() {
            Some(Item::Takeoff { .. }) => {}
            other => {
                return Err(LowerError::ArduPilotNeedsTakeoff {
                    found: other.map_or_else(|| "missing".to_string(), |i| i.name()),
                })
            }
        }
    }
    let no_position_frame = if firmware == Firmware::ArduPilot {
        3
    } else {
        2
    };
    let frame = alt_ref.frame();
    let anchor = &mission.anchor;
    let positioned = |at: &Position, command: u16, params: [f32; 4], index: usize, what: &str| {
        let g = anchor.to_geodetic(at.map);
        let alts = anchor.altitudes(at);
        let alt = match alt_ref {
            AltitudeReference::Relative => alts.relative,
            AltitudeReference::Amsl => alts.amsl,
            AltitudeReference::Terrain => alts.terrain,
        };
        if !alt.is_finite() || alt.abs() > 1e5 || !g.lat_deg.is_finite() || !g.lon_deg.is_finite() {
            return Err(LowerError::BadValue {
                index,
                what: what.to_string(),
                reason: format!(
                    "position {:?} does not give a usable altitude ({alt})",
                    at.map
                ),
            });
        }
        Ok(RawItem {
            command,
            frame,
            params,
            lat: g.lat_deg,
            lon: g.lon_deg,
            alt: alt as f32,
            autocontinue: true,
        })
    };
    let bare = |command: u16, params: [f32; 4]| RawItem {
        command,
        frame: no_position_frame,
        params,
        lat: 0.0,
        lon: 0.0,
        alt: 0.0,
        autocontinue: true,
    };
    let accept = mission.acceptance_radius as f32;
    let mut items = Vec::with_capacity(mission.items.len());
    for (i, item) in mission.items.iter().enumerate() {
        let index = i + 1;
        let name = item.name();
        let raw = match *item {
            Item::Takeoff { at, .. } => {
                positioned(&at, 22, [0.0, 0.0, 0.0, f32::NAN], index, &name)?
            }
            Item::Waypoint { at, .. } => {
                positioned(&at, 16, [0.0, accept, 0.0, f32::NAN], index, &name)?
            }
            Item::LoiterTime { at, seconds, .. } => {
                positioned(&at, 19, [seconds as f32, 0.0, 0.0, 0.0], index, &name)?
            }
            Item::Land { at } => positioned(&at, 21, [0.0, 0.0, 0.0, f32::NAN], index, &name)?,
            // Speed type 1 = ground speed; throttle -1 = no change.
            Item::ChangeSpeed { speed_mps } => bare(178, [1.0, speed_mps as f32, -1.0, 0.0]),
            Item::ReturnToLaunch => bare(20, [0.0; 4]),
            Item::Other {
                command,
                at: Some(at),
            } => positioned(&at, command, [0.0; 4], index, &name)?,
            Item::Other { command, at: None } => bare(command, [0.0; 4]),
        };
        items.push(raw);
    }
    Ok(RawMission {
        firmware,
        home: Some(anchor.home()),
        items,
    })
}

/// The plan.json records of a lowered mission: one per item, with the map
/// point, every altitude and the repair lift, so each exported coordinate
/// can be traced back.
pub fn records(mission: &Mission, raw: &RawMission) -> Vec<WaypointRecord> {
    mission
        .items
        .iter()
        .zip(&raw.items)
        .enumerate()
        .map(|(i, (item, r))| {
            let opt = |p: f32| if p.is_nan() { None } else { Some(p) };
            let at = item.position();
            let alts = at.map(|p| mission.anchor.altitudes(&p));
            WaypointRecord {
                index: i + 1,
                command: r.command,
                frame: r.frame,
                params: [
                    opt(r.params[0]),
                    opt(r.params[1]),
                    opt(r.params[2]),
                    opt(r.params[3]),
                ],
                local: at.map(|p| p.map.to_array()),
                lat: at.map(|_| r.lat),
                lon: at.map(|_| r.lon),
                alt_rel: alts.map(|a| a.relative),
                alt_amsl: alts.map(|a| a.amsl),
                alt_terrain: alts.map(|a| a.terrain),
                lift_m: item.lift_m(),
                autocontinue: r.autocontinue,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::model::{Anchor, MapPoint};
    use crate::mission::raw::RawHome;

    fn mission() -> Mission {
        let anchor = Anchor::new(
            RawHome {
                lat: -35.363262,
                lon: 149.165237,
                alt_amsl: 584.0,
            },
            MapPoint {
                x: 10.0,
                y: 10.0,
                z: 0.0,
            },
        )
        .unwrap();
        let p = |x, y, z, g| Position::new(MapPoint { x, y, z }, g);
        Mission {
            anchor,
            items: vec![
                Item::Takeoff {
                    at: p(10.0, 10.0, 10.0, 0.0),
                    lift_m: 0.0,
                },
                Item::ChangeSpeed { speed_mps: 3.0 },
                Item::Waypoint {
                    at: p(40.0, 40.0, 20.0, 5.0),
                    lift_m: 1.5,
                },
                Item::Waypoint {
                    at: p(90.0, 90.0, 30.0, 0.5),
                    lift_m: 0.0,
                },
                Item::Land {
                    at: p(90.0, 90.0, 0.5, 0.5),
                },
                Item::ReturnToLaunch,
            ],
            acceptance_radius: 1.0,
        }
    }

    #[test]
    fn ardupilot_takeoff_first_and_frames() {
        let raw = lower(&mission(), Firmware::ArduPilot, AltitudeReference::Relative).unwrap();
        assert_eq!(raw.home.unwrap().alt_amsl, 584.0);
        let cmds: Vec<u16> = raw.items.iter().map(|i| i.command).collect();
        assert_eq!(cmds, [22, 178, 16, 16, 21, 20]);
        assert!(
            raw.items.iter().all(|i| i.frame == 3),
            "ArduPilot: DO/RTL in frame 3 too"
        );
        assert!((raw.items[0].alt - 10.0).abs() < 1e-3);
        // NaN only in param4 of WAYPOINT / LAND / TAKEOFF.
        for it in &raw.items {
            for (k, p) in it.params.iter().enumerate() {
                if p.is_nan() {
                    assert!(k == 3 && matches!(it.command, 16 | 21 | 22), "{it:?}");
                }
            }
        }
        let mut m = mission();
        m.items.remove(0);
        let e = lower(&m, Firmware::ArduPilot, AltitudeReference::Relative).unwrap_err();
        assert!(matches!(e, LowerError::ArduPilotNeedsTakeoff { .. }), "{e}");
    }

    #[test]
    fn px4_do_items_in_mission_frame_and_no_terrain() {
        let raw = lower(&mission(), Firmware::Px4, AltitudeReference::Amsl).unwrap();
        assert_eq!(raw.items[1].frame, 2);
        assert_eq!(raw.items[5].frame, 2);
        assert_eq!(raw.items[2].frame, 0);
        assert!(
            (raw.items[3].alt - 614.0).abs() < 0.01,
            "AMSL = home 584 + 30 m"
        );
        let e = lower(&mission(), Firmware::Px4, AltitudeReference::Terrain).unwrap_err();
        assert_eq!(e, LowerError::Px4TerrainFrame);
        assert!(e.to_string().contains("--alt-ref relative or amsl"));
    }

    #[test]
    fn terrain_reference_and_records() {
        let m = mission();
        let raw = lower(&m, Firmware::ArduPilot, AltitudeReference::Terrain).unwrap();
        assert_eq!(raw.items[2].frame, 10);
        assert!((raw.items[2].alt - 15.0).abs() < 1e-6);
        let recs = records(&m, &raw);
        assert_eq!(recs.len(), 6);
        assert_eq!(recs[2].index, 3);
        assert_eq!(recs[2].lift_m, 1.5);
        assert_eq!(recs[2].local, Some([40.0, 40.0, 20.0]));
        assert!(recs[1].local.is_none() && recs[1].lat.is_none());
        // Records read back as the same raw items.
        for (rec, it) in recs.iter().zip(&raw.items) {
            let back = rec.to_raw().unwrap();
            assert_eq!((back.command, back.frame), (it.command, it.frame));
            assert!((back.lat - it.lat).abs() < 1e-12 && (back.alt - it.alt).abs() < 1e-4);
        }
    }
}
