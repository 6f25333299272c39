//! GeoTIFF georeferencing: from the raw values of the GeoTIFF tags to the
//! geographic position of every sample.
//!
//! What is read (GeoTIFF 1.1, OGC 19-008r4):
//! - GeoKeyDirectoryTag (34735): the model must be geographic
//!   (GTModelTypeGeoKey 1024 = 2) on WGS84 (GeographicTypeGeoKey 2048 =
//!   4326); GTRasterTypeGeoKey (1025) says whether a raster position
//!   names a pixel's corner (PixelIsArea, 1, the default) or its sample
//!   point (PixelIsPoint, 2).
//! - ModelTiepointTag (33922) with ModelPixelScaleTag (33550): raster
//!   (I, J) = (0, 0) is at model (X, Y) = (lon, lat), and each pixel spans
//!   (ScaleX, -ScaleY) degrees; or ModelTransformationTag (34264), a 4 x 4
//!   affine matrix, without rotation or shear.
//!
//! Under PixelIsArea the sample of pixel (i, j) is at the pixel's centre,
//! raster position (i + 0.5, j + 0.5); under PixelIsPoint it is at (i, j).

use super::SampleLattice;

/// GeoKey: model type (projected, geographic, geocentric).
pub(crate) const GT_MODEL_TYPE: u16 = 1024;
/// GeoKey: raster type (PixelIsArea or PixelIsPoint).
pub(crate) const GT_RASTER_TYPE: u16 = 1025;
/// GeoKey: geographic coordinate reference system (EPSG code).
pub(crate) const GEOGRAPHIC_TYPE: u16 = 2048;
/// GeoKey: projected coordinate reference system (EPSG code).
pub(crate) const PROJECTED_CS_TYPE: u16 = 3072;
/// GeoKey: vertical coordinate reference system (EPSG code).
pub(crate) const VERTICAL_CS_TYPE: u16 = 4096;
/// GeoKey: unit of the heights (EPSG unit code).
pub(crate) const VERTICAL_UNITS: u16 = 4099;
/// GeoKey: unit of the geographic coordinates (EPSG unit code).
pub(crate) const GEOG_ANGULAR_UNITS: u16 = 2054;
/// EPSG unit code of the metre.
pub(crate) const UNIT_METRE: u16 = 9001;
/// EPSG unit code of the international foot (0.3048 m).
pub(crate) const UNIT_FOOT: u16 = 9002;
/// EPSG unit code of the US survey foot (1200/3937 m).
pub(crate) const UNIT_US_SURVEY_FOOT: u16 = 9003;
/// EPSG unit code of the degree.
pub(crate) const UNIT_DEGREE: u16 = 9102;
/// Coarsest sample step read, degrees: a DEM coarser than a degree says
/// nothing about the ground a few hundred metres from a path.
pub(crate) const MAX_STEP_DEG: f64 = 1.0;
/// Finest sample step read, degrees (about a millimetre): anything finer
/// is a scale written in the wrong unit.
pub(crate) const MIN_STEP_DEG: f64 = 1e-8;
/// GTModelTypeGeoKey value of a geographic (latitude/longitude) model.
pub(crate) const MODEL_GEOGRAPHIC: u16 = 2;
/// GTRasterTypeGeoKey value: a raster position names a pixel's corner.
pub(crate) const RASTER_PIXEL_IS_AREA: u16 = 1;
/// GTRasterTypeGeoKey value: a raster position names a sample point.
pub(crate) const RASTER_PIXEL_IS_POINT: u16 = 2;
/// EPSG code of WGS84 geographic coordinates.
pub(crate) const EPSG_WGS84: u16 = 4326;

/// What is wrong with a file's georeferencing.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GeorefError {
    /// No GeoKeyDirectoryTag (34735): not a GeoTIFF.
    #[error("missing geokeys: no GeoKeyDirectoryTag (34735), so not a GeoTIFF")]
    NoGeoKeys,
    /// A required GeoKey is absent.
    #[error("missing geokeys: no {key} ({id}) in the GeoKeyDirectory")]
    MissingKey {
        /// Key name.
        key: &'static str,
        /// Key number.
        id: u16,
    },
    /// The GeoKeyDirectory is not laid out as the standard says.
    #[error("malformed GeoKeyDirectory: {0}")]
    BadDirectory(String),
    /// A coordinate system other than geographic WGS84.
    #[error("unsupported projection: {0}; only geographic WGS84 (EPSG:4326) is read")]
    UnsupportedProjection(String),
    /// A unit (of heights or of coordinates) this reader does not convert.
    #[error("unsupported unit in {key} ({id}): {reason}")]
    UnsupportedUnit {
        /// Key name.
        key: &'static str,
        /// Key number.
        id: u16,
        /// The unit found, and what is read.
        reason: String,
    },
    /// Neither tiepoint + pixel scale nor a transformation matrix.
    #[error("missing georeferencing: neither ModelTiepointTag (33922) with ModelPixelScaleTag (33550) nor ModelTransformationTag (34264)")]
    NoTransform,
    /// A transform tag with the wrong number of values or unusable values.
    #[error("bad {tag}: {reason}")]
    BadTransform {
        /// Tag name.
        tag: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// The GeoKeys this reader uses, from the GeoKeyDirectoryTag.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct GeoKeys {
    /// GTModelTypeGeoKey.
    pub(crate) model_type: Option<u16>,
    /// GTRasterTypeGeoKey.
    pub(crate) raster_type: Option<u16>,
    /// GeographicTypeGeoKey.
    pub(crate) geographic_type: Option<u16>,
    /// ProjectedCSTypeGeoKey.
    pub(crate) projected_type: Option<u16>,
    /// VerticalCSTypeGeoKey.
    pub(crate) vertical_type: Option<u16>,
    /// VerticalUnitsGeoKey.
    pub(crate) vertical_units: Option<u16>,
    /// GeogAngularUnitsGeoKey.
    pub(crate) angular_units: Option<u16>,
}

impl GeoKeys {
    /// Parse the GeoKeyDirectoryTag's shorts: a header (version 1,
    /// revision, minor revision, key count) and then four shorts per key
    /// (id, tag location, count, value). Only keys stored in the
    /// directory itself (location 0) are taken; the ones this reader uses
    /// are all stored so.
    pub fn parse(dir: &[u16]) -> Result<GeoKeys, GeorefError> {
        let bad = |s: String| Err(GeorefError::BadDirectory(s));
        if dir.len() < 4 {
            return bad(format!(
                "{} values, fewer than the 4 of its header",
                dir.len()
            ));
        }
        if dir[0] != 1 {
            return bad(format!("KeyDirectoryVersion {} (only 1 exists)", dir[0]));
        }
        let n = usize::from(dir[3]);
        if dir.len() < 4 + 4 * n {
            return bad(format!(
                "announces {n} keys but holds {} values (needs {})",
                dir.len(),
                4 + 4 * n
            ));
        }
        let mut keys = GeoKeys::default();
        for k in dir[4..4 + 4 * n].chunks_exact(4) {
            let (id, location, value) = (k[0], k[1], k[3]);
            if location != 0 {
                continue;
            }
            let slot = match id {
                GT_MODEL_TYPE => &mut keys.model_type,
                GT_RASTER_TYPE => &mut keys.raster_type,
                GEOGRAPHIC_TYPE => &mut keys.geographic_type,
                PROJECTED_CS_TYPE => &mut keys.projected_type,
                VERTICAL_CS_TYPE => &mut keys.vertical_type,
                VERTICAL_UNITS => &mut keys.vertical_units,
                GEOG_ANGULAR_UNITS => &mut keys.angular_units,
                _ => continue,
            };
            *slot = Some(value);
        }
        Ok(keys)
    }

    /// Check that the model is geographic WGS84 and return whether sample
    /// positions name sample points (PixelIsPoint) rather than pixel
    /// corners (PixelIsArea).
    pub fn pixel_is_point(&self) -> Result<bool, GeorefError> {
        let model = self.model_type.ok_or(GeorefError::MissingKey {
            key: "GTModelTypeGeoKey",
            id: GT_MODEL_TYPE,
        })?;
        if model != MODEL_GEOGRAPHIC {
            let what = match (model, self.projected_type) {
                (1, Some(p)) => format!("projected coordinates (EPSG:{p})"),
                (1, None) => "projected coordinates".to_string(),
                (3, _) => "geocentric coordinates".to_string(),
                (m, _) => format!("GTModelTypeGeoKey {m}"),
            };
            return Err(GeorefError::UnsupportedProjection(what));
        }
        let gcs = self.geographic_type.ok_or(GeorefError::MissingKey {
            key: "GeographicTypeGeoKey",
            id: GEOGRAPHIC_TYPE,
        })?;
        if gcs != EPSG_WGS84 {
            return Err(GeorefError::UnsupportedProjection(format!(
                "geographic coordinates on EPSG:{gcs}"
            )));
        }
        if let Some(u) = self.angular_units.filter(|&u| u != UNIT_DEGREE) {
            return Err(GeorefError::UnsupportedUnit {
                key: "GeogAngularUnitsGeoKey",
                id: GEOG_ANGULAR_UNITS,
                reason: format!(
                    "EPSG unit {u} ({}); only degrees (9102) are read",
                    unit_name(u)
                ),
            });
        }
        match self.raster_type.unwrap_or(RASTER_PIXEL_IS_AREA) {
            RASTER_PIXEL_IS_AREA => Ok(false),
            RASTER_PIXEL_IS_POINT => Ok(true),
            r => Err(GeorefError::BadDirectory(format!(
                "GTRasterTypeGeoKey {r} (1 = PixelIsArea, 2 = PixelIsPoint)"
            ))),
        }
    }
}

impl GeoKeys {
    /// Metres per unit of the samples: from VerticalUnitsGeoKey (metre,
    /// international foot, US survey foot), else from a vertical system
    /// known to be in feet, else 1 (metres, as almost every DEM is).
    /// Another unit is refused rather than read as metres.
    pub fn metres_per_unit(&self) -> Result<f64, GeorefError> {
        let unit = match (self.vertical_units, self.vertical_type) {
            (Some(u), _) => u,
            // NAVD88 height in US survey feet, and in international feet.
            (None, Some(6360)) => UNIT_US_SURVEY_FOOT,
            (None, Some(8228)) => UNIT_FOOT,
            (None, _) => UNIT_METRE,
        };
        match unit {
            UNIT_METRE => Ok(1.0),
            UNIT_FOOT => Ok(0.3048),
            UNIT_US_SURVEY_FOOT => Ok(1200.0 / 3937.0),
            u => Err(GeorefError::UnsupportedUnit {
                key: "VerticalUnitsGeoKey",
                id: VERTICAL_UNITS,
                reason: format!(
                    "EPSG unit {u} ({}); heights are read in metres (9001), feet (9002) or US survey feet (9003)",
                    unit_name(u)
                ),
            }),
        }
    }
}

/// A few EPSG unit names, for messages.
fn unit_name(code: u16) -> &'static str {
    match code {
        9001 => "metre",
        9002 => "foot",
        9003 => "US survey foot",
        9030 => "nautical mile",
        9036 => "kilometre",
        9101 => "radian",
        9102 => "degree",
        9105 => "grad",
        32767 => "user-defined",
        _ => "unknown",
    }
}

/// Check that a `cols` x `rows` raster on lattice `l` lies on the earth:
/// every sample's latitude within +-90 degrees, longitudes within
/// -180..360, and the steps between [`MIN_STEP_DEG`] and [`MAX_STEP_DEG`]
/// (a step outside that range is a scale in the wrong unit, such as
/// metres written where degrees belong).
pub(crate) fn check_extent(l: &SampleLattice, cols: usize, rows: usize) -> Result<(), GeorefError> {
    for (axis, step) in [("east", l.dlon), ("north", l.dlat)] {
        let s = step.abs();
        if !(MIN_STEP_DEG..=MAX_STEP_DEG).contains(&s) {
            return Err(GeorefError::BadTransform {
                tag: "ModelPixelScaleTag",
                reason: format!(
                    "a sample step of {step} deg ({axis}) is not a DEM's: steps from {MIN_STEP_DEG} to {MAX_STEP_DEG} deg are read (are the scales in metres?)"
                ),
            });
        }
    }
    let lat_end = l.lat0 + (rows.saturating_sub(1)) as f64 * l.dlat;
    let lon_end = l.lon0 + (cols.saturating_sub(1)) as f64 * l.dlon;
    let (lat_lo, lat_hi) = (l.lat0.min(lat_end), l.lat0.max(lat_end));
    if lat_lo < -90.0 - 1e-9 || lat_hi > 90.0 + 1e-9 {
        return Err(GeorefError::BadTransform {
            tag: "ModelTiepointTag",
            reason: format!(
                "the samples span latitude {lat_lo:.6}..{lat_hi:.6} deg, beyond +-90 (are latitude and longitude swapped?)"
            ),
        });
    }
    if l.lon0 < -180.0 - 1e-9 || lon_end > 360.0 + 1e-9 {
        return Err(GeorefError::BadTransform {
            tag: "ModelTiepointTag",
            reason: format!(
                "the samples span longitude {:.6}..{lon_end:.6} deg, beyond -180..360",
                l.lon0
            ),
        });
    }
    Ok(())
}

/// The raster -> model mapping of the transform tags: lon = lon_at_0 + i
/// * dlon, lat = lat_at_0 + j * dlat for raster position (i, j).
#[derive(Debug, Clone, Copy, PartialEq)]
struct RasterToModel {
    lon_at_0: f64,
    lat_at_0: f64,
    dlon: f64,
    dlat: f64,
}

/// The geographic position of every sample from the transform tags'
/// values (`None` for an absent tag) and the GeoKeys.
pub fn lattice(
    keys: &GeoKeys,
    tiepoint: Option<&[f64]>,
    scale: Option<&[f64]>,
    transformation: Option<&[f64]>,
) -> Result<SampleLattice, GeorefError> {
    let point = keys.pixel_is_point()?;
    let m = match (tiepoint, scale, transformation) {
        (Some(t), Some(s), _) => from_tiepoint(t, s)?,
        (_, _, Some(m)) => from_matrix(m)?,
        _ => return Err(GeorefError::NoTransform),
    };
    let half = if point { 0.0 } else { 0.5 };
    let l = SampleLattice {
        lon0: m.lon_at_0 + half * m.dlon,
        lat0: m.lat_at_0 + half * m.dlat,
        dlon: m.dlon,
        dlat: m.dlat,
    };
    let finite = [l.lon0, l.lat0, l.dlon, l.dlat]
        .iter()
        .all(|v| v.is_finite());
    if !finite || l.dlon <= 0.0 || l.dlat == 0.0 {
        return Err(GeorefError::BadTransform {
            tag: "georeferencing",
            reason: format!(
                "sample steps {} deg (east) and {} deg (north) are not usable (east must be > 0)",
                l.dlon, l.dlat
            ),
        });
    }
    Ok(l)
}

fn from_tiepoint(t: &[f64], s: &[f64]) -> Result<RasterToModel, GeorefError> {
    if t.len() < 6 || !t.len().is_multiple_of(6) {
        return Err(GeorefError::BadTransform {
            tag: "ModelTiepointTag",
            reason: format!("{} values; expected 6 (I, J, K, X, Y, Z)", t.len()),
        });
    }
    if t.len() > 6 {
        return Err(GeorefError::BadTransform {
            tag: "ModelTiepointTag",
            reason: format!(
                "{} tiepoints; a grid of tiepoints (a warped raster) is not read, only one",
                t.len() / 6
            ),
        });
    }
    if s.len() < 2 {
        return Err(GeorefError::BadTransform {
            tag: "ModelPixelScaleTag",
            reason: format!("{} values; expected 3 (ScaleX, ScaleY, ScaleZ)", s.len()),
        });
    }
    // Tiepoint raster (I, J) is at model (X, Y); the model Y axis points
    // up (north) while raster J points down, hence -ScaleY.
    let (i, j, x, y) = (t[0], t[1], t[3], t[4]);
    let (sx, sy) = (s[0], s[1]);
    Ok(RasterToModel {
        lon_at_0: x - i * sx,
        lat_at_0: y + j * sy,
        dlon: sx,
        dlat: -sy,
    })
}

fn from_matrix(m: &[f64]) -> Result<RasterToModel, GeorefError> {
    if m.len() != 16 {
        return Err(GeorefError::BadTransform {
            tag: "ModelTransformationTag",
            reason: format!("{} values; expected 16 (a 4 x 4 matrix)", m.len()),
        });
    }
    // Row-major: X = m0 I + m1 J + m3, Y = m4 I + m5 J + m7.
    if m[1] != 0.0 || m[4] != 0.0 {
        return Err(GeorefError::BadTransform {
            tag: "ModelTransformationTag",
            reason: "a rotated or sheared raster is not read (terms m01, m10 must be 0)".into(),
        });
    }
    Ok(RasterToModel {
        lon_at_0: m[3],
        lat_at_0: m[7],
        dlon: m[0],
        dlat: m[5],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(keys: &[(u16, u16)]) -> Vec<u16> {
        let mut d = vec![1, 1, 0, keys.len() as u16];
        for &(id, v) in keys {
            d.extend([id, 0, 1, v]);
        }
        d
    }

    fn wgs84(raster: u16) -> GeoKeys {
        GeoKeys::parse(&dir(&[
            (GT_MODEL_TYPE, MODEL_GEOGRAPHIC),
            (GT_RASTER_TYPE, raster),
            (GEOGRAPHIC_TYPE, EPSG_WGS84),
        ]))
        .unwrap()
    }

    const STEP: f64 = 1.0 / 1200.0;

    #[test]
    fn pixel_is_area_puts_samples_at_pixel_centres() {
        let l = lattice(
            &wgs84(RASTER_PIXEL_IS_AREA),
            Some(&[0.0, 0.0, 0.0, -84.5, 36.75, 0.0]),
            Some(&[STEP, STEP, 0.0]),
            None,
        )
        .unwrap();
        assert!((l.lon0 - (-84.5 + STEP / 2.0)).abs() < 1e-12);
        assert!((l.lat0 - (36.75 - STEP / 2.0)).abs() < 1e-12);
        assert_eq!((l.dlon, l.dlat), (STEP, -STEP));
    }

    #[test]
    fn pixel_is_point_puts_samples_at_raster_positions() {
        // A tiepoint at raster (10, 20) instead of (0, 0).
        let l = lattice(
            &wgs84(RASTER_PIXEL_IS_POINT),
            Some(&[10.0, 20.0, 0.0, 7.0, 45.0, 0.0]),
            Some(&[0.5, 0.25, 0.0]),
            None,
        )
        .unwrap();
        assert_eq!((l.lon0, l.lat0, l.dlon, l.dlat), (2.0, 50.0, 0.5, -0.25));
    }

    #[test]
    fn a_transformation_matrix_gives_the_same_lattice() {
        let m = [
            STEP, 0.0, 0.0, -84.5, 0.0, -STEP, 0.0, 36.75, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ];
        let a = lattice(&wgs84(1), None, None, Some(&m)).unwrap();
        let b = lattice(
            &wgs84(1),
            Some(&[0.0, 0.0, 0.0, -84.5, 36.75, 0.0]),
            Some(&[STEP, STEP, 0.0]),
            None,
        )
        .unwrap();
        assert_eq!(a, b);
        let mut rotated = m;
        rotated[1] = 1e-6;
        assert!(matches!(
            lattice(&wgs84(1), None, None, Some(&rotated)),
            Err(GeorefError::BadTransform { .. })
        ));
    }

    #[test]
    fn refuses_what_it_cannot_place() {
        let utm = GeoKeys::parse(&dir(&[(GT_MODEL_TYPE, 1), (PROJECTED_CS_TYPE, 32616)])).unwrap();
        let e = utm.pixel_is_point().unwrap_err();
        assert!(e
            .to_string()
            .contains("unsupported projection: projected coordinates (EPSG:32616)"));
        let nad27 = GeoKeys::parse(&dir(&[(GT_MODEL_TYPE, 2), (GEOGRAPHIC_TYPE, 4267)])).unwrap();
        assert!(matches!(
            nad27.pixel_is_point(),
            Err(GeorefError::UnsupportedProjection(_))
        ));
        let no_model = GeoKeys::parse(&dir(&[(GEOGRAPHIC_TYPE, 4326)])).unwrap();
        assert!(no_model
            .pixel_is_point()
            .unwrap_err()
            .to_string()
            .contains("missing geokeys: no GTModelTypeGeoKey (1024)"));
        assert!(matches!(
            GeoKeys::parse(&[1, 1, 0, 3, 1024, 0, 1, 2]),
            Err(GeorefError::BadDirectory(_))
        ));
        assert_eq!(
            lattice(&wgs84(1), None, Some(&[1.0, 1.0, 0.0]), None),
            Err(GeorefError::NoTransform)
        );
    }
}
