//! Digital elevation models read from files: GeoTIFF (through the `tiff`
//! crate plus our own georeferencing in [`georef`]) and SRTM `.hgt` tiles.
//!
//! A [`Dem`] is a regular grid of height samples in geographic
//! coordinates (WGS84 latitude and longitude, degrees). Heights are
//! metres above the DEM's vertical datum ([`VerticalDatum`]): SRTM heights
//! are above the EGM96 geoid, which is what "mean sea level" means for
//! MAVLink's AMSL frames too, so an SRTM height is directly an AMSL
//! altitude.
//!
//! Lookups interpolate bilinearly between the four samples around a point
//! and refuse ([`LookupError`]) a point outside the sampled extent or one
//! whose interpolation would use a void sample: no height is ever made up
//! across a gap in the data.
//!
//! [`ground`] puts a DEM under a mission's map frame; [`record`] is how
//! plan.json records that ground so that it can be rebuilt.

pub(crate) mod georef;
pub(crate) mod geotiff;
pub mod ground;
pub(crate) mod hgt;
mod lzw_chunks;
pub mod record;
pub mod tiles;

use std::fmt;
use std::path::{Path, PathBuf};

/// Most samples a DEM may hold (a 1" SRTM tile is 13 million; this allows
/// a few of them mosaicked and refuses a corrupt header asking for more).
pub(crate) const MAX_SAMPLES: usize = 100_000_000;

/// Most memory a DEM's samples may take while it is read, bytes: the
/// decoded raster (samples x the file's bytes per sample) plus the f32
/// heights kept (samples x 4). 512 MiB holds a 1" tile as float64 many
/// times over; a small compressed file claiming more is refused before
/// anything is allocated for it.
pub(crate) const MAX_DECODED_BYTES: u64 = 512 * 1024 * 1024;
/// Lowest height a DEM sample may hold, metres: the shore of the Dead Sea
/// is at -430 m. A lower sample is a fill value, read as a void.
pub(crate) const LOWEST_M: f64 = -500.0;
/// Highest height a DEM sample may hold, metres: Everest is 8849 m. A
/// higher sample is a fill value, read as a void.
pub(crate) const HIGHEST_M: f64 = 9000.0;

/// Whether `z` metres can be a height of the ground: finite and within
/// [`LOWEST_M`]..=[`HIGHEST_M`]. Samples that are not are voids, so a plan
/// that needs them is refused where they are, never flown over a made-up
/// height (fill values such as -3.4e38, -1e30 or inf otherwise enter the
/// interpolation as heights).
pub(crate) fn plausible_height(z: f64) -> bool {
    (LOWEST_M..=HIGHEST_M).contains(&z)
}

/// A DEM file could not be used.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DemError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The DEM file.
        file: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// The file ends before the data its header announces.
    #[error("{file}: truncated: {detail}")]
    Truncated {
        /// The DEM file.
        file: PathBuf,
        /// Which part is missing.
        detail: String,
    },
    /// The file is not a well-formed TIFF (or `.hgt`).
    #[error("{file}: not a valid {format} file: {reason}")]
    Malformed {
        /// The DEM file.
        file: PathBuf,
        /// "TIFF" or "SRTM .hgt".
        format: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A well-formed file using a feature this reader does not support
    /// (compression, sample type, band count, layout).
    #[error("{file}: unsupported {what}: {reason}")]
    Unsupported {
        /// The DEM file.
        file: PathBuf,
        /// "compression", "sample format", "layout", ...
        what: &'static str,
        /// The value found, and what is supported.
        reason: String,
    },
    /// The georeferencing is missing or not one this reader understands.
    #[error("{file}: {source}")]
    Georef {
        /// The DEM file.
        file: PathBuf,
        /// What is wrong with it.
        source: georef::GeorefError,
    },
    /// A tile folder lacks a tile the route needs (see [`tiles`]).
    #[error("{dir}: the route needs the SRTM tile {tile}, which is not in the folder")]
    MissingTile {
        /// The tile folder.
        dir: PathBuf,
        /// The tile's file name.
        tile: String,
    },
    /// The file name or extension says nothing this module reads.
    #[error("{file}: {reason}")]
    Name {
        /// The DEM file.
        file: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

/// Why a height lookup gave no height.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LookupError {
    /// The point is outside the sampled extent.
    #[error("lat {lat:.6}, lon {lon:.6} is outside the DEM (lat {lat_min:.6}..{lat_max:.6}, lon {lon_min:.6}..{lon_max:.6})")]
    Outside {
        /// Latitude asked for, degrees.
        lat: f64,
        /// Longitude asked for, degrees.
        lon: f64,
        /// Southern edge of the sampled extent, degrees.
        lat_min: f64,
        /// Northern edge, degrees.
        lat_max: f64,
        /// Western edge, degrees.
        lon_min: f64,
        /// Eastern edge, degrees.
        lon_max: f64,
    },
    /// A sample the interpolation needs is a void (no data).
    #[error("lat {lat:.6}, lon {lon:.6} is over a void in the DEM (no data there)")]
    Void {
        /// Latitude asked for, degrees.
        lat: f64,
        /// Longitude asked for, degrees.
        lon: f64,
    },
}

/// What a DEM's heights are measured from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VerticalDatum {
    /// Mean sea level as the EGM96 geoid (SRTM; also what MAVLink's AMSL
    /// frames mean).
    #[default]
    Egm96,
    /// The WGS84 ellipsoid.
    Wgs84,
}

impl VerticalDatum {
    /// The name used in mission files.
    pub fn name(self) -> &'static str {
        match self {
            VerticalDatum::Egm96 => "egm96",
            VerticalDatum::Wgs84 => "wgs84",
        }
    }
}

/// A height grid in geographic coordinates.
///
/// Sample (col, row) sits at longitude `lon0 + col * dlon` and latitude
/// `lat0 + row * dlat` (degrees, WGS84); `dlon > 0`, and `dlat` is
/// negative for the usual north-up raster whose first row is the northern
/// one. Heights are metres above [`Dem::datum`]; a void is NaN.
#[derive(Clone, PartialEq)]
pub struct Dem {
    source: PathBuf,
    cols: usize,
    rows: usize,
    lon0: f64,
    lat0: f64,
    dlon: f64,
    dlat: f64,
    z: Vec<f32>,
    datum: VerticalDatum,
}

impl fmt::Debug for Dem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Dem")
            .field("source", &self.source)
            .field("cols", &self.cols)
            .field("rows", &self.rows)
            .field("lon0", &self.lon0)
            .field("lat0", &self.lat0)
            .field("dlon", &self.dlon)
            .field("dlat", &self.dlat)
            .finish_non_exhaustive()
    }
}

/// The sample lattice of a raster: where sample (0, 0) is and the step
/// between samples, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleLattice {
    /// Longitude of column 0's samples, degrees.
    pub lon0: f64,
    /// Latitude of row 0's samples, degrees.
    pub lat0: f64,
    /// Longitude step per column, degrees (> 0).
    pub dlon: f64,
    /// Latitude step per row, degrees (< 0 when row 0 is the northern one).
    pub dlat: f64,
}

impl Dem {
    /// A DEM from its samples, row-major (`rows` rows of `cols`), NaN for
    /// a void. `source` names the file in messages.
    ///
    /// # Panics
    /// When `z.len() != cols * rows`, when fewer than 2 x 2 samples are
    /// given, or when the lattice steps are not finite and non-zero with
    /// `dlon > 0` (readers check all of these before calling).
    pub fn new(
        source: PathBuf,
        cols: usize,
        rows: usize,
        lattice: SampleLattice,
        z: Vec<f32>,
        datum: VerticalDatum,
    ) -> Dem {
        assert_eq!(z.len(), cols * rows, "one height per sample");
        assert!(cols >= 2 && rows >= 2, "at least 2 x 2 samples");
        assert!(lattice.dlon.is_finite() && lattice.dlon > 0.0);
        assert!(lattice.dlat.is_finite() && lattice.dlat != 0.0);
        Dem {
            source,
            cols,
            rows,
            lon0: lattice.lon0,
            lat0: lattice.lat0,
            dlon: lattice.dlon,
            dlat: lattice.dlat,
            z,
            datum,
        }
    }

    /// Read a DEM file: `.tif` / `.tiff` as GeoTIFF, `.hgt` as an SRTM
    /// tile (its position from its name).
    pub fn load(path: &Path) -> Result<Dem, DemError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("tif" | "tiff") => geotiff::read(path),
            Some("hgt") => hgt::read(path),
            _ => Err(DemError::Name {
                file: path.to_path_buf(),
                reason: "unknown DEM file type: expected .tif/.tiff (GeoTIFF) or .hgt (SRTM)"
                    .into(),
            }),
        }
    }

    /// The file this DEM was read from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Samples per row and number of rows.
    pub fn dims(&self) -> [usize; 2] {
        [self.cols, self.rows]
    }

    /// Where the samples are.
    pub fn lattice(&self) -> SampleLattice {
        SampleLattice {
            lon0: self.lon0,
            lat0: self.lat0,
            dlon: self.dlon,
            dlat: self.dlat,
        }
    }

    /// What the heights are measured from.
    pub fn datum(&self) -> VerticalDatum {
        self.datum
    }

    /// Set the vertical datum (a mission file can say which one its DEM uses).
    pub(crate) fn with_datum(mut self, datum: VerticalDatum) -> Dem {
        self.datum = datum;
        self
    }

    /// Sample (col, row), metres; NaN for a void.
    ///
    /// # Panics
    /// When the indices are outside [`Dem::dims`].
    pub fn sample(&self, col: usize, row: usize) -> f32 {
        assert!(col < self.cols && row < self.rows);
        self.z[row * self.cols + col]
    }

    /// The sampled extent [lat_min, lat_max, lon_min, lon_max], degrees:
    /// the outermost sample positions, where interpolation is defined.
    pub fn extent(&self) -> [f64; 4] {
        let lat_end = self.lat0 + (self.rows - 1) as f64 * self.dlat;
        let lon_end = self.lon0 + (self.cols - 1) as f64 * self.dlon;
        [
            self.lat0.min(lat_end),
            self.lat0.max(lat_end),
            self.lon0,
            lon_end,
        ]
    }

    /// Lowest and highest valid sample, metres (None when all are voids).
    pub fn range(&self) -> Option<[f64; 2]> {
        let mut r: Option<[f64; 2]> = None;
        for &z in self.z.iter().filter(|z| !z.is_nan()) {
            let z = f64::from(z);
            r = Some(r.map_or([z, z], |[lo, hi]| [lo.min(z), hi.max(z)]));
        }
        r
    }

    /// Height at (lat, lon), metres above the datum, interpolated
    /// bilinearly between the four samples around the point.
    ///
    /// Refused outside [`Dem::extent`] (up to a billionth of a sample
    /// step) and where a sample with non-zero weight is a void.
    pub fn height(&self, lat: f64, lon: f64) -> Result<f64, LookupError> {
        let outside = || {
            let [lat_min, lat_max, lon_min, lon_max] = self.extent();
            LookupError::Outside {
                lat,
                lon,
                lat_min,
                lat_max,
                lon_min,
                lon_max,
            }
        };
        let fx = (lon - self.lon0) / self.dlon;
        let fy = (lat - self.lat0) / self.dlat;
        let (cmax, rmax) = ((self.cols - 1) as f64, (self.rows - 1) as f64);
        const SLACK: f64 = 1e-9;
        if !(fx >= -SLACK && fx <= cmax + SLACK && fy >= -SLACK && fy <= rmax + SLACK) {
            return Err(outside());
        }
        let fx = fx.clamp(0.0, cmax);
        let fy = fy.clamp(0.0, rmax);
        let i = (fx.floor() as usize).min(self.cols - 2);
        let j = (fy.floor() as usize).min(self.rows - 2);
        let (tx, ty) = (fx - i as f64, fy - j as f64);
        let at = |c: usize, r: usize| f64::from(self.z[r * self.cols + c]);
        let corners = [
            ((1.0 - tx) * (1.0 - ty), at(i, j)),
            (tx * (1.0 - ty), at(i + 1, j)),
            ((1.0 - tx) * ty, at(i, j + 1)),
            (tx * ty, at(i + 1, j + 1)),
        ];
        let mut h = 0.0;
        for (w, z) in corners {
            if w > 0.0 {
                if z.is_nan() {
                    return Err(LookupError::Void { lat, lon });
                }
                h += w * z;
            }
        }
        Ok(h)
    }
}

/// Check a raster's size before room is made for it.
pub(crate) fn check_size(file: &Path, cols: usize, rows: usize) -> Result<(), DemError> {
    if cols < 2 || rows < 2 {
        return Err(DemError::Unsupported {
            file: file.to_path_buf(),
            what: "size",
            reason: format!("{cols} x {rows} samples; at least 2 x 2 are needed to interpolate"),
        });
    }
    if cols.saturating_mul(rows) > MAX_SAMPLES {
        return Err(DemError::Unsupported {
            file: file.to_path_buf(),
            what: "size",
            reason: format!("{cols} x {rows} samples; at most {MAX_SAMPLES} are read"),
        });
    }
    Ok(())
}

/// Check the memory a raster of `samples` samples of `bytes_per_sample`
/// bytes each takes to read against [`MAX_DECODED_BYTES`], before any of
/// it is allocated.
pub(crate) fn check_memory(
    file: &Path,
    cols: usize,
    rows: usize,
    bytes_per_sample: u64,
) -> Result<(), DemError> {
    let samples = (cols as u64).saturating_mul(rows as u64);
    let need = samples.saturating_mul(bytes_per_sample.saturating_add(4));
    if need > MAX_DECODED_BYTES {
        return Err(DemError::Unsupported {
            file: file.to_path_buf(),
            what: "size",
            reason: format!(
                "{cols} x {rows} samples of {bytes_per_sample} bytes take {} MiB to read; \
                 at most {} MiB are allowed",
                need.div_ceil(1024 * 1024),
                MAX_DECODED_BYTES / (1024 * 1024)
            ),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 x 3 samples of z = 10 col + 100 row at 1-degree steps, north row first.
    fn ramp(void: Option<(usize, usize)>) -> Dem {
        let mut z: Vec<f32> = (0..9)
            .map(|k| (10 * (k % 3) + 100 * (k / 3)) as f32)
            .collect();
        if let Some((c, r)) = void {
            z[r * 3 + c] = f32::NAN;
        }
        Dem::new(
            "ramp.tif".into(),
            3,
            3,
            SampleLattice {
                lon0: 10.0,
                lat0: 50.0,
                dlon: 1.0,
                dlat: -1.0,
            },
            z,
            VerticalDatum::Egm96,
        )
    }

    #[test]
    fn bilinear_is_exact_on_a_plane() {
        let d = ramp(None);
        for (lat, lon, want) in [
            (50.0, 10.0, 0.0),
            (48.0, 12.0, 220.0),
            (49.5, 10.25, 52.5),
            (48.75, 11.9, 144.0),
        ] {
            let h = d.height(lat, lon).unwrap();
            assert!((h - want).abs() < 1e-9, "({lat}, {lon}): {h} vs {want}");
        }
    }

    #[test]
    fn outside_the_sampled_extent_is_refused() {
        let d = ramp(None);
        assert_eq!(d.extent(), [48.0, 50.0, 10.0, 12.0]);
        for (lat, lon) in [(50.001, 11.0), (47.999, 11.0), (49.0, 9.999), (49.0, 12.01)] {
            assert!(matches!(
                d.height(lat, lon),
                Err(LookupError::Outside { .. })
            ));
        }
        assert!(d.height(f64::NAN, 11.0).is_err());
    }

    #[test]
    fn never_interpolates_across_a_void() {
        let d = ramp(Some((1, 1)));
        // Every cell touches the centre sample: only the outer samples
        // themselves (weight 1 on a valid sample) still have a height.
        assert!(matches!(
            d.height(49.5, 10.5),
            Err(LookupError::Void { .. })
        ));
        assert!(matches!(
            d.height(49.0, 11.0),
            Err(LookupError::Void { .. })
        ));
        assert!(d.height(49.999, 10.001).is_err());
        assert_eq!(d.height(50.0, 10.0).unwrap(), 0.0);
        // On the edge between two valid samples, the void has weight 0.
        assert!((d.height(50.0, 11.5).unwrap() - 15.0).abs() < 1e-9);
        assert_eq!(d.range(), Some([0.0, 220.0]));
    }
}
