//! Leg lengths and bearings of a mission straight from its WGS84
//! coordinates, on the ellipsoid (Karney's geodesics through the `geo`
//! crate), for files that come from elsewhere and have no map behind them.
//!
//! The clearance check works in map coordinates (through `frames`); this
//! is the ground-truth measure a ground station shows, and the test below
//! holds the two to each other.

use super::model::command_has_position;
use super::raw::RawMission;
use geo::{Bearing, Distance, Geodesic, Point};

/// One leg between positioned items, measured on the ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeodesicLeg {
    /// Item number the leg starts at (1 = first item; home is 0).
    pub from: usize,
    /// Item number the leg ends at.
    pub to: usize,
    /// Length along the ellipsoid, metres.
    pub(crate) distance_m: f64,
    /// Initial bearing, degrees clockwise from north in [0, 360).
    pub(crate) bearing_deg: f64,
}

/// The legs between consecutive items that carry a position (items at
/// 0, 0, such as Mission Planner's TAKEOFF, are where the vehicle already
/// is and start no leg).
pub fn geodesic_legs(m: &RawMission) -> Vec<GeodesicLeg> {
    let mut legs = Vec::new();
    let mut prev: Option<(usize, Point<f64>)> = m.home.map(|h| (0, Point::new(h.lon, h.lat)));
    for (i, it) in m.items.iter().enumerate() {
        if !command_has_position(it.command) || it.frame == 2 || (it.lat == 0.0 && it.lon == 0.0) {
            continue;
        }
        let here = Point::new(it.lon, it.lat);
        if let Some((from, p)) = prev {
            let distance_m = Geodesic.distance(p, here);
            if distance_m > 1e-3 {
                let bearing_deg = Geodesic.bearing(p, here).rem_euclid(360.0);
                legs.push(GeodesicLeg {
                    from,
                    to: i + 1,
                    distance_m,
                    bearing_deg,
                });
            }
        }
        prev = Some((i + 1, here));
    }
    legs
}

/// Total horizontal track length over the ellipsoid, metres.
pub fn track_length(m: &RawMission) -> f64 {
    geodesic_legs(m)
        .iter()
        .fold(0.0, |sum, l| sum + l.distance_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{Enu, Geodetic, LocalFrame};
    use crate::mission::raw::{Firmware, RawHome, RawItem};

    #[test]
    fn geodesics_agree_with_the_enu_frame() {
        // Points up to 1.4 km from home, on the ellipsoid surface: the
        // geodesic distance and bearing must match the ENU offsets (the
        // tangent plane stretches distances by under 1e-4 at this range).
        let home = RawHome {
            lat: -35.363262,
            lon: 149.165237,
            alt_amsl: 0.0,
        };
        let f = LocalFrame::new(Geodetic {
            lat_deg: home.lat,
            lon_deg: home.lon,
            height_m: 0.0,
        })
        .unwrap();
        let offsets = [
            (1000.0, 0.0),
            (0.0, 1000.0),
            (-700.0, 700.0),
            (300.0, -1200.0),
        ];
        let items = offsets
            .iter()
            .map(|&(e, n)| {
                let g = f.to_geodetic(Enu {
                    east: e,
                    north: n,
                    up: 0.0,
                });
                RawItem {
                    command: 16,
                    frame: 3,
                    params: [0.0; 4],
                    lat: g.lat_deg,
                    lon: g.lon_deg,
                    alt: 10.0,
                    autocontinue: true,
                }
            })
            .collect();
        let m = RawMission {
            firmware: Firmware::ArduPilot,
            home: Some(home),
            items,
        };
        let legs = geodesic_legs(&m);
        assert_eq!(legs.len(), 4);
        let mut prev = (0.0f64, 0.0f64);
        for (leg, &(e, n)) in legs.iter().zip(&offsets) {
            let (de, dn) = (e - prev.0, n - prev.1);
            let d = de.hypot(dn);
            assert!(
                (leg.distance_m - d).abs() < 1e-4 * d,
                "{} vs {d}",
                leg.distance_m
            );
            let b = de.atan2(dn).to_degrees().rem_euclid(360.0);
            let db = (leg.bearing_deg - b + 540.0).rem_euclid(360.0) - 180.0;
            assert!(db.abs() < 0.02, "bearing {} vs {b}", leg.bearing_deg);
            prev = (e, n);
        }
        assert!((track_length(&m) - legs.iter().map(|l| l.distance_m).sum::<f64>()).abs() < 1e-9);
    }

    #[test]
    fn items_without_position_start_no_leg() {
        let it = |command, frame, lat, lon| RawItem {
            command,
            frame,
            params: [0.0; 4],
            lat,
            lon,
            alt: 10.0,
            autocontinue: true,
        };
        let m = RawMission {
            firmware: Firmware::ArduPilot,
            home: Some(RawHome {
                lat: 47.0,
                lon: 8.0,
                alt_amsl: 400.0,
            }),
            items: vec![
                it(22, 3, 0.0, 0.0),
                it(178, 2, 0.0, 0.0),
                it(16, 3, 47.001, 8.0),
                it(20, 3, 0.0, 0.0),
            ],
        };
        let legs = geodesic_legs(&m);
        assert_eq!(legs.len(), 1);
        assert_eq!((legs[0].from, legs[0].to), (0, 3));
        assert!((legs[0].distance_m - 111.2).abs() < 0.5 && legs[0].bearing_deg.abs() < 1e-6);
    }
}
