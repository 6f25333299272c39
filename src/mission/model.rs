//! The typed mission: what the vehicle is asked to do, with every position
//! held as a point of the planner's map and resolved to WGS84 through one
//! [`Anchor`].
//!
//! Map points, local ENU offsets, geodetic positions and altitude
//! references are different types here, so a relative altitude cannot be
//! mistaken for an AMSL one; raw MAV_CMD / MAV_FRAME numbers appear only in
//! the lowering (`mission::lower`) and when importing a [`RawMission`].
//!
//! The map: x east, y north, z up, metres above the map datum. Home (where
//! the vehicle stands) is the ground point below the start; the anchor ties
//! that map point to its WGS84 position, so the map is the ENU tangent plane
//! at home, shifted by the start's map coordinates.

use super::raw::{RawHome, RawMission};
use crate::frames::{Enu, FrameError, Geodetic, LocalFrame};

/// A point of the planner's map, metres (x east, y north, z up above the
/// map datum).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapPoint {
    /// East, metres.
    pub x: f64,
    /// North, metres.
    pub y: f64,
    /// Up above the map datum, metres.
    pub z: f64,
}

impl MapPoint {
    /// The map's origin: x, y and z all zero. An [`Anchor`] that puts home
    /// here makes the map the ENU tangent plane at home itself.
    pub const ORIGIN: MapPoint = MapPoint {
        x: 0.0,
        y: 0.0,
        z: 0.0,
    };

    /// A map point from an `[x, y, z]` array (plan.json's form).
    pub fn from_array(p: [f64; 3]) -> MapPoint {
        MapPoint {
            x: p[0],
            y: p[1],
            z: p[2],
        }
    }

    /// As `[x, y, z]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }

    /// Horizontal distance to `other`, metres.
    pub(crate) fn horizontal_distance(self, other: MapPoint) -> f64 {
        (other.x - self.x).hypot(other.y - self.y)
    }

    /// Straight-line distance to `other`, metres.
    pub fn distance(self, other: MapPoint) -> f64 {
        let dz = other.z - self.z;
        (self.horizontal_distance(other).powi(2) + dz * dz).sqrt()
    }

    /// The point a fraction `t` of the way to `other`.
    pub fn lerp(self, other: MapPoint, t: f64) -> MapPoint {
        MapPoint {
            x: self.x + (other.x - self.x) * t,
            y: self.y + (other.y - self.y) * t,
            z: self.z + (other.z - self.z) * t,
        }
    }
}

/// A mission position: a map point and the terrain height below it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position {
    /// The point, map coordinates.
    pub map: MapPoint,
    /// Terrain height at (x, y), metres above the map datum.
    pub ground: f64,
}

impl Position {
    /// A position over `ground` (terrain height, metres) at `map`.
    pub fn new(map: MapPoint, ground: f64) -> Position {
        Position { map, ground }
    }

    /// Height above the terrain below, metres.
    pub(crate) fn above_terrain(&self) -> f64 {
        self.map.z - self.ground
    }
}

/// Ties the map to the earth: home's WGS84 position is the map point
/// `home_map` (the ground point below the start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Anchor {
    home: RawHome,
    home_map: MapPoint,
    frame: LocalFrame,
}

/// All three altitudes of a point, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Altitudes {
    /// Above home.
    pub relative: f64,
    /// Above mean sea level.
    pub amsl: f64,
    /// Above the terrain below the point.
    pub terrain: f64,
}

impl Anchor {
    /// An anchor placing `home` (WGS84, AMSL) at map point `home_map`.
    pub fn new(home: RawHome, home_map: MapPoint) -> Result<Anchor, FrameError> {
        let frame = LocalFrame::new(Geodetic {
            lat_deg: home.lat,
            lon_deg: home.lon,
            height_m: home.alt_amsl,
        })?;
        Ok(Anchor {
            home,
            home_map,
            frame,
        })
    }

    /// Home, WGS84 with AMSL altitude.
    pub fn home(&self) -> RawHome {
        self.home
    }

    /// Home as a map point.
    pub(crate) fn home_map(&self) -> MapPoint {
        self.home_map
    }

    /// Local ENU offset of a map point from home.
    pub(crate) fn to_enu(self, p: MapPoint) -> Enu {
        Enu {
            east: p.x - self.home_map.x,
            north: p.y - self.home_map.y,
            up: p.z - self.home_map.z,
        }
    }

    /// WGS84 position of a map point (height = AMSL altitude).
    pub fn to_geodetic(&self, p: MapPoint) -> Geodetic {
        self.frame.to_geodetic(self.to_enu(p))
    }

    /// Map point of a WGS84 position (height = AMSL altitude).
    pub fn to_map(&self, g: Geodetic) -> MapPoint {
        let e = self.frame.to_enu(g);
        MapPoint {
            x: e.east + self.home_map.x,
            y: e.north + self.home_map.y,
            z: e.up + self.home_map.z,
        }
    }

    /// The three altitudes of a position.
    pub fn altitudes(&self, p: &Position) -> Altitudes {
        let amsl = self.to_geodetic(p.map).height_m;
        Altitudes {
            relative: amsl - self.home.alt_amsl,
            amsl,
            terrain: p.above_terrain(),
        }
    }
}

/// One thing the vehicle does, in flight order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Item {
    /// Climb vertically from the ground to `at` (MAV_CMD_NAV_TAKEOFF).
    Takeoff {
        /// Where the climb ends.
        at: Position,
        /// How far margin repair raised it above the start, metres.
        lift_m: f64,
    },
    /// Fly a straight leg to `at` (MAV_CMD_NAV_WAYPOINT).
    Waypoint {
        /// The waypoint.
        at: Position,
        /// How far margin repair raised it, metres.
        lift_m: f64,
    },
    /// Set the horizontal speed (MAV_CMD_DO_CHANGE_SPEED).
    ChangeSpeed {
        /// Ground speed, m/s.
        speed_mps: f64,
    },
    /// Fly to `at` and hover there (MAV_CMD_NAV_LOITER_TIME).
    LoiterTime {
        /// Where to hover.
        at: Position,
        /// How long, seconds.
        seconds: f64,
        /// How far margin repair raised it, metres.
        lift_m: f64,
    },
    /// Descend vertically to the ground below `at` (MAV_CMD_NAV_LAND).
    Land {
        /// The touchdown point (on the ground).
        at: Position,
    },
    /// Return to home (MAV_CMD_NAV_RETURN_TO_LAUNCH).
    ReturnToLaunch,
    /// A command this model does not interpret, kept from an imported file.
    Other {
        /// MAV_CMD number.
        command: u16,
        /// Its position, if it has one.
        at: Option<Position>,
    },
}

impl Item {
    /// The item's position, if it has one.
    pub fn position(&self) -> Option<Position> {
        match *self {
            Item::Takeoff { at, .. } | Item::Waypoint { at, .. } | Item::Land { at } => Some(at),
            Item::LoiterTime { at, .. } => Some(at),
            Item::Other { at, .. } => at,
            Item::ChangeSpeed { .. } | Item::ReturnToLaunch => None,
        }
    }

    /// Lift recorded by margin repair, metres (0 for items it never moves).
    pub fn lift_m(&self) -> f64 {
        match *self {
            Item::Takeoff { lift_m, .. }
            | Item::Waypoint { lift_m, .. }
            | Item::LoiterTime { lift_m, .. } => lift_m,
            _ => 0.0,
        }
    }

    /// Short name for reports.
    pub fn name(&self) -> String {
        match self {
            Item::Takeoff { .. } => "TAKEOFF".into(),
            Item::Waypoint { .. } => "WAYPOINT".into(),
            Item::ChangeSpeed { .. } => "DO_CHANGE_SPEED".into(),
            Item::LoiterTime { .. } => "LOITER_TIME".into(),
            Item::Land { .. } => "LAND".into(),
            Item::ReturnToLaunch => "RTL".into(),
            Item::Other { command, .. } => format!("MAV_CMD {command}"),
        }
    }
}

/// A mission over the map.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// Where the map is on the earth.
    pub anchor: Anchor,
    /// Items in flight order (home is not an item).
    pub items: Vec<Item>,
    /// Waypoint acceptance radius, metres.
    pub acceptance_radius: f64,
}

/// Why a raw mission cannot be read into the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ImportError {
    /// A positioned item sits at latitude/longitude 0, 0.
    #[error("item {index} ({command}): no position (latitude and longitude are 0)")]
    NoPosition {
        /// 1-based item number (home is 0).
        index: usize,
        /// MAV_CMD number.
        command: u16,
    },
}

/// MAV_CMDs whose param5-7 are a position the vehicle flies to.
pub(crate) fn command_has_position(command: u16) -> bool {
    matches!(command, 16..=19 | 21 | 22 | 31 | 82 | 84 | 85)
}

impl Mission {
    /// Read a raw mission into the model: positions go through `anchor`,
    /// altitudes are resolved by frame (relative to `raw.home` when it has
    /// one, else to the anchor's home), and `ground` gives the terrain height
    /// at a map (x, y). TAKEOFF and LAND without a position happen where the
    /// vehicle is.
    pub fn from_raw(
        raw: &RawMission,
        anchor: Anchor,
        ground: &dyn Fn(f64, f64) -> f64,
    ) -> Result<Mission, ImportError> {
        let base_amsl = raw.home.map_or(anchor.home().alt_amsl, |h| h.alt_amsl);
        let mut here = Position::new(
            anchor.home_map(),
            ground(anchor.home_map().x, anchor.home_map().y),
        );
        let mut items = Vec::with_capacity(raw.items.len());
        let mut acceptance = None;
        for (i, it) in raw.items.iter().enumerate() {
            let positioned = command_has_position(it.command) && it.frame != 2;
            let no_latlon = it.lat == 0.0 && it.lon == 0.0;
            // ArduPilot takes off and lands where the vehicle is when the
            // item has no lat/lon.
            let (lat, lon) = if no_latlon && matches!(it.command, 21 | 22) {
                let g = anchor.to_geodetic(here.map);
                (g.lat_deg, g.lon_deg)
            } else {
                (it.lat, it.lon)
            };
            let at = if !positioned {
                None
            } else if no_latlon && !matches!(it.command, 21 | 22) {
                return Err(ImportError::NoPosition {
                    index: i + 1,
                    command: it.command,
                });
            } else {
                // Horizontal position first (at home height), then the
                // altitude in the item's own reference.
                let flat = anchor.to_map(Geodetic {
                    lat_deg: lat,
                    lon_deg: lon,
                    height_m: base_amsl,
                });
                let g = ground(flat.x, flat.y);
                let alt = f64::from(it.alt);
                let map = match it.frame {
                    10 => MapPoint { z: g + alt, ..flat },
                    0 => anchor.to_map(Geodetic {
                        lat_deg: lat,
                        lon_deg: lon,
                        height_m: alt,
                    }),
                    _ => anchor.to_map(Geodetic {
                        lat_deg: lat,
                        lon_deg: lon,
                        height_m: base_amsl + alt,
                    }),
                };
                Some(Position::new(map, g))
            };
            let item = match (it.command, at) {
                (22, Some(mut at)) => {
                    // A takeoff climbs above where the vehicle stands; its
                    // lat/lon are not flown to by ArduPilot.
                    at.map.x = here.map.x;
                    at.map.y = here.map.y;
                    at.ground = here.ground;
                    Item::Takeoff { at, lift_m: 0.0 }
                }
                (16, Some(at)) => {
                    if acceptance.is_none() && it.params[1].is_finite() {
                        acceptance = Some(f64::from(it.params[1]));
                    }
                    Item::Waypoint { at, lift_m: 0.0 }
                }
                (19, Some(at)) => Item::LoiterTime {
                    at,
                    seconds: f64::from(it.params[0]),
                    lift_m: 0.0,
                },
                (21, Some(at)) => Item::Land {
                    at: Position::new(
                        MapPoint {
                            z: at.ground,
                            ..at.map
                        },
                        at.ground,
                    ),
                },
                (20, _) => Item::ReturnToLaunch,
                (178, _) => Item::ChangeSpeed {
                    speed_mps: f64::from(it.params[1]),
                },
                (command, at) => Item::Other { command, at },
            };
            if let Some(p) = item.position() {
                here = p;
            }
            items.push(item);
        }
        Ok(Mission {
            anchor,
            items,
            acceptance_radius: acceptance.unwrap_or(0.0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::raw::{Firmware, RawItem};

    fn anchor() -> Anchor {
        Anchor::new(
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
        .unwrap()
    }

    #[test]
    fn anchor_places_home_at_the_start_ground_point() {
        let a = anchor();
        let g = a.to_geodetic(MapPoint {
            x: 10.0,
            y: 10.0,
            z: 0.5,
        });
        assert!((g.lat_deg + 35.363262).abs() < 1e-12 && (g.lon_deg - 149.165237).abs() < 1e-12);
        assert!((g.height_m - 584.0).abs() < 1e-6);
        let p = MapPoint {
            x: 90.0,
            y: 90.0,
            z: 30.0,
        };
        let back = a.to_map(a.to_geodetic(p));
        assert!(back.distance(p) < 1e-6);
        // North of home is a larger latitude, east a larger longitude.
        let g = a.to_geodetic(p);
        assert!(g.lat_deg > -35.363262 && g.lon_deg > 149.165237);
        let alts = a.altitudes(&Position::new(p, 2.0));
        assert!((alts.relative - 29.5).abs() < 0.01 && (alts.terrain - 28.0).abs() < 1e-12);
    }

    #[test]
    fn from_raw_resolves_each_frame() {
        let a = anchor();
        let target = MapPoint {
            x: 40.0,
            y: 60.0,
            z: 20.5,
        };
        let g = a.to_geodetic(target);
        let item = |frame, alt: f64, command| RawItem {
            command,
            frame,
            params: [0.0, 2.0, 0.0, f32::NAN],
            lat: g.lat_deg,
            lon: g.lon_deg,
            alt: alt as f32,
            autocontinue: true,
        };
        let raw = RawMission {
            firmware: Firmware::ArduPilot,
            home: Some(a.home()),
            items: vec![
                RawItem {
                    lat: 0.0,
                    lon: 0.0,
                    ..item(3, 10.0, 22)
                },
                item(3, g.height_m - 584.0, 16),
                item(0, g.height_m, 16),
                item(10, 20.5 - 3.0, 16),
                RawItem {
                    frame: 2,
                    ..item(2, 0.0, 20)
                },
            ],
        };
        let m = Mission::from_raw(&raw, a, &|_, _| 3.0).unwrap();
        assert!(
            matches!(m.items[0], Item::Takeoff { at, .. } if at.map.x == 10.0 && (at.map.z - 10.5).abs() < 1e-3)
        );
        for i in 1..4 {
            let p = m.items[i].position().unwrap();
            assert!(p.map.distance(target) < 1e-3, "item {i}: {:?}", p.map);
        }
        assert_eq!(m.items[4], Item::ReturnToLaunch);
        assert_eq!(m.acceptance_radius, 2.0);
    }

    #[test]
    fn waypoint_without_position_is_refused() {
        let raw = RawMission {
            firmware: Firmware::ArduPilot,
            home: None,
            items: vec![RawItem {
                command: 16,
                frame: 3,
                params: [0.0; 4],
                lat: 0.0,
                lon: 0.0,
                alt: 10.0,
                autocontinue: true,
            }],
        };
        let e = Mission::from_raw(&raw, anchor(), &|_, _| 0.0).unwrap_err();
        assert_eq!(
            e,
            ImportError::NoPosition {
                index: 1,
                command: 16
            }
        );
    }
}
