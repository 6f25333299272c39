//! Local east-north-up (ENU) coordinates <-> WGS84 geodetic positions,
//! through earth-centred earth-fixed (ECEF) coordinates on the WGS84
//! ellipsoid.
//!
//! The planner works on a flat local map in metres; the autopilot flies
//! latitude, longitude and altitude. A flat-earth (equirectangular)
//! conversion is off by decimetres at a kilometre, so this module uses the
//! exact ellipsoidal transform: geodetic -> ECEF (closed form), ECEF offset
//! rotated into the tangent plane at the origin, and back with an iterated
//! latitude that converges to well below a millimetre (B. Hofmann-Wellenhof
//! et al., *GNSS*, Springer 2008, sections 10.2.1 and 10.2.2; constants from
//! NIMA TR8350.2).
//!
//! Units: latitude and longitude in degrees, heights and ENU components in
//! metres. Heights are ellipsoidal. The mission layer feeds altitudes above
//! mean sea level through as if they were ellipsoidal: the geoid undulation
//! is constant to centimetres over a mission-sized area, so relative
//! heights are exact and the horizontal scale error is below 2 cm per km.
//!
//! It sits beside `terrain` and `mission` rather than inside either because
//! both need it: DEM grounds project their geodetic posts into the map
//! frame, and missions turn map points into WGS84 waypoints.

use std::fmt;

/// WGS84 semi-major axis, metres.
pub(crate) const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub(crate) const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 first eccentricity squared, e^2 = f (2 - f).
pub(crate) const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// A position on the WGS84 ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Latitude, degrees, positive north.
    pub lat_deg: f64,
    /// Longitude, degrees, positive east.
    pub lon_deg: f64,
    /// Height above the ellipsoid, metres (see the module note on AMSL).
    pub height_m: f64,
}

/// Earth-centred earth-fixed Cartesian coordinates, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ecef {
    /// Towards lat 0, lon 0.
    pub x: f64,
    /// Towards lat 0, lon 90 E.
    pub y: f64,
    /// Towards the north pole.
    pub z: f64,
}

/// A point in a local tangent plane, metres from the plane's origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Enu {
    /// East, metres.
    pub east: f64,
    /// North, metres.
    pub north: f64,
    /// Up along the ellipsoid normal at the origin, metres.
    pub up: f64,
}

/// Why a frame cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FrameError {
    /// The origin is not a usable position.
    #[error("frame origin lat {lat}, lon {lon}, height {height} m is not a valid WGS84 position")]
    BadOrigin {
        /// Latitude, degrees.
        lat: f64,
        /// Longitude, degrees.
        lon: f64,
        /// Height, metres.
        height: f64,
    },
}

impl fmt::Display for Geodetic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{:.7}, {:.7}, {:.2} m",
            self.lat_deg, self.lon_deg, self.height_m
        )
    }
}

impl Geodetic {
    /// ECEF coordinates of this position (closed form).
    pub fn to_ecef(self) -> Ecef {
        let (slat, clat) = self.lat_deg.to_radians().sin_cos();
        let (slon, clon) = self.lon_deg.to_radians().sin_cos();
        let n = WGS84_A / (1.0 - WGS84_E2 * slat * slat).sqrt();
        Ecef {
            x: (n + self.height_m) * clat * clon,
            y: (n + self.height_m) * clat * slon,
            z: (n * (1.0 - WGS84_E2) + self.height_m) * slat,
        }
    }
}

impl Ecef {
    /// Geodetic position of this point. The latitude is iterated from the
    /// spherical guess; for points within a few hundred kilometres of the
    /// ellipsoid surface each step gains more than three digits, and eight
    /// steps leave it at rounding level.
    pub fn to_geodetic(self) -> Geodetic {
        let p = self.x.hypot(self.y);
        let lon = self.y.atan2(self.x);
        let mut lat = self.z.atan2(p * (1.0 - WGS84_E2));
        let mut height = 0.0;
        for _ in 0..8 {
            let (slat, clat) = lat.sin_cos();
            let n = WGS84_A / (1.0 - WGS84_E2 * slat * slat).sqrt();
            // This form of the height has no 1/cos(lat) and stays accurate
            // near the poles.
            height = p * clat + self.z * slat - n * (1.0 - WGS84_E2 * slat * slat);
            lat = self.z.atan2(p * (1.0 - WGS84_E2 * n / (n + height)));
        }
        Geodetic {
            lat_deg: lat.to_degrees(),
            lon_deg: lon.to_degrees(),
            height_m: height,
        }
    }
}

/// A local ENU tangent plane anchored at a geodetic origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    origin: Geodetic,
    origin_ecef: Ecef,
    sin_lat: f64,
    cos_lat: f64,
    sin_lon: f64,
    cos_lon: f64,
}

impl LocalFrame {
    /// A frame at `origin`; refuses non-finite values, |lat| > 90 and
    /// |lon| > 180.
    pub fn new(origin: Geodetic) -> Result<LocalFrame, FrameError> {
        let ok = origin.lat_deg.is_finite()
            && origin.lon_deg.is_finite()
            && origin.height_m.is_finite()
            && origin.lat_deg.abs() <= 90.0
            && origin.lon_deg.abs() <= 180.0
            && origin.height_m.abs() < 1.0e6;
        if !ok {
            return Err(FrameError::BadOrigin {
                lat: origin.lat_deg,
                lon: origin.lon_deg,
                height: origin.height_m,
            });
        }
        let (sin_lat, cos_lat) = origin.lat_deg.to_radians().sin_cos();
        let (sin_lon, cos_lon) = origin.lon_deg.to_radians().sin_cos();
        Ok(LocalFrame {
            origin,
            origin_ecef: origin.to_ecef(),
            sin_lat,
            cos_lat,
            sin_lon,
            cos_lon,
        })
    }

    /// The origin this frame was built at.
    pub fn origin(&self) -> Geodetic {
        self.origin
    }

    /// Geodetic position of a local point.
    pub fn to_geodetic(&self, p: Enu) -> Geodetic {
        let (sl, cl, so, co) = (self.sin_lat, self.cos_lat, self.sin_lon, self.cos_lon);
        let dx = -so * p.east - sl * co * p.north + cl * co * p.up;
        let dy = co * p.east - sl * so * p.north + cl * so * p.up;
        let dz = cl * p.north + sl * p.up;
        Ecef {
            x: self.origin_ecef.x + dx,
            y: self.origin_ecef.y + dy,
            z: self.origin_ecef.z + dz,
        }
        .to_geodetic()
    }

    /// Local coordinates of a geodetic position.
    pub fn to_enu(&self, g: Geodetic) -> Enu {
        let e = g.to_ecef();
        let (dx, dy, dz) = (
            e.x - self.origin_ecef.x,
            e.y - self.origin_ecef.y,
            e.z - self.origin_ecef.z,
        );
        let (sl, cl, so, co) = (self.sin_lat, self.cos_lat, self.sin_lon, self.cos_lon);
        Enu {
            east: -so * dx + co * dy,
            north: -sl * co * dx - sl * so * dy + cl * dz,
            up: cl * co * dx + cl * so * dy + sl * dz,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn zurich() -> LocalFrame {
        LocalFrame::new(Geodetic {
            lat_deg: 47.3977,
            lon_deg: 8.5456,
            height_m: 488.0,
        })
        .unwrap()
    }

    #[test]
    fn issue_test_vector() {
        let g = zurich().to_geodetic(Enu {
            east: 100.0,
            north: 50.0,
            up: 30.0,
        });
        assert!(
            (g.lat_deg - 47.398149682616).abs() < 1e-9,
            "lat {}",
            g.lat_deg
        );
        assert!(
            (g.lon_deg - 8.546924586112).abs() < 1e-9,
            "lon {}",
            g.lon_deg
        );
        assert!(
            (g.height_m - 518.000978656).abs() < 1e-3,
            "h {}",
            g.height_m
        );
        let back = zurich().to_enu(g);
        assert!((back.east - 100.0).abs() < 1e-6 && (back.north - 50.0).abs() < 1e-6);
        assert!((back.up - 30.0).abs() < 1e-6);
    }

    #[test]
    fn origin_maps_to_zero() {
        let f = zurich();
        let e = f.to_enu(f.origin());
        assert!(e.east.abs() < 1e-9 && e.north.abs() < 1e-9 && e.up.abs() < 1e-9);
    }

    #[test]
    fn known_ecef_points() {
        // On the equator at lon 0 the ECEF x is the semi-major axis.
        let e = Geodetic {
            lat_deg: 0.0,
            lon_deg: 0.0,
            height_m: 0.0,
        }
        .to_ecef();
        assert!((e.x - WGS84_A).abs() < 1e-6 && e.y.abs() < 1e-6 && e.z.abs() < 1e-6);
        // At the pole the ECEF z is the semi-minor axis b = a (1 - f).
        let g = Ecef {
            x: 0.0,
            y: 0.0,
            z: WGS84_A * (1.0 - WGS84_F) + 10.0,
        }
        .to_geodetic();
        assert!((g.lat_deg - 90.0).abs() < 1e-9 && (g.height_m - 10.0).abs() < 1e-6);
    }

    #[test]
    fn flat_earth_would_fail_the_vector() {
        // A tangent plane is not the ellipsoid: 1 km east the surface drops
        // about 8 cm below the plane, which this module must reproduce.
        let g = zurich().to_geodetic(Enu {
            east: 1000.0,
            north: 0.0,
            up: 0.0,
        });
        assert!(
            (g.height_m - 488.0 - 0.0785).abs() < 0.005,
            "h {}",
            g.height_m
        );
    }

    #[test]
    fn bad_origins_are_refused() {
        for (lat, lon, h) in [
            (91.0, 0.0, 0.0),
            (0.0, 181.0, 0.0),
            (f64::NAN, 0.0, 0.0),
            (0.0, 0.0, f64::INFINITY),
        ] {
            assert!(LocalFrame::new(Geodetic {
                lat_deg: lat,
                lon_deg: lon,
                height_m: h
            })
            .is_err());
        }
    }

    proptest! {
        #[test]
        fn enu_round_trip_within_a_millimetre(
            lat in -85.0f64..85.0, lon in -180.0f64..180.0, h in -100.0f64..5000.0,
            east in -10_000.0f64..10_000.0, north in -10_000.0f64..10_000.0, up in -1000.0f64..3000.0,
        ) {
            let f = LocalFrame::new(Geodetic { lat_deg: lat, lon_deg: lon, height_m: h }).unwrap();
            let p = Enu { east, north, up };
            let q = f.to_enu(f.to_geodetic(p));
            let err = ((q.east - p.east).powi(2) + (q.north - p.north).powi(2) + (q.up - p.up).powi(2)).sqrt();
            prop_assert!(err < 1e-3, "error {} m", err);
        }

        #[test]
        fn geodetic_round_trip_within_a_millimetre(
            lat in -85.0f64..85.0, lon in -180.0f64..180.0, h in -100.0f64..5000.0,
            dlat in -0.09f64..0.09, dlon in -0.09f64..0.09, dh in -1000.0f64..3000.0,
        ) {
            let f = LocalFrame::new(Geodetic { lat_deg: lat, lon_deg: lon, height_m: h }).unwrap();
            let g = Geodetic { lat_deg: lat + dlat, lon_deg: lon + dlon, height_m: h + dh };
            let back = f.to_geodetic(f.to_enu(g));
            // 1e-8 degrees is about a millimetre on the ground.
            prop_assert!((back.lat_deg - g.lat_deg).abs() < 1e-8);
            let dlon_err = (back.lon_deg - g.lon_deg + 540.0).rem_euclid(360.0) - 180.0;
            prop_assert!(dlon_err.abs() * lat.to_radians().cos().max(1e-3) < 1e-8);
            prop_assert!((back.height_m - g.height_m).abs() < 1e-3);
        }
    }
}
