//! SRTM `.hgt` tiles: a square of big-endian int16 heights (metres above
//! the EGM96 geoid), north row first, -32768 for a void (and so is any
//! sample below [`super::LOWEST_M`]), with no header.
//! The file's size says the resolution (3601 x 3601 samples for 1", 1201 x
//! 1201 for 3") and its name the south-west corner: `N36W085.hgt` spans
//! latitude 36..37 N and longitude 85..84 W, its edge samples lying on the
//! whole-degree lines (shared with the neighbouring tiles).

use super::{Dem, DemError, SampleLattice, VerticalDatum};
use std::io::Read;
use std::path::Path;

/// The void marker of SRTM files.
pub(crate) const VOID: i16 = -32768;

/// South-west corner of a tile from its file name (`N36W085.hgt`, any
/// case, any directory), degrees [lat, lon].
pub(crate) fn corner_from_name(path: &Path) -> Result<[f64; 2], DemError> {
    let bad = |reason: String| DemError::Name {
        file: path.to_path_buf(),
        reason,
    };
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .ok_or_else(|| bad("the file name is not text".into()))?;
    let b = stem.as_bytes();
    let ok = b.len() == 7
        && matches!(b[0].to_ascii_uppercase(), b'N' | b'S')
        && b[1..3].iter().all(u8::is_ascii_digit)
        && matches!(b[3].to_ascii_uppercase(), b'E' | b'W')
        && b[4..7].iter().all(u8::is_ascii_digit);
    if !ok {
        return Err(bad(format!(
            "an SRTM tile is named after its south-west corner, like N36W085.hgt; got {stem:?}"
        )));
    }
    let lat: f64 = stem[1..3].parse().unwrap_or(f64::NAN);
    let lon: f64 = stem[4..7].parse().unwrap_or(f64::NAN);
    let lat = if b[0].eq_ignore_ascii_case(&b'S') {
        -lat
    } else {
        lat
    };
    let lon = if b[3].eq_ignore_ascii_case(&b'W') {
        -lon
    } else {
        lon
    };
    if !(-90.0..90.0).contains(&lat) || !(-180.0..180.0).contains(&lon) {
        return Err(bad(format!(
            "corner lat {lat}, lon {lon} is not a tile on the earth"
        )));
    }
    Ok([lat, lon])
}

/// Read an SRTM `.hgt` tile.
pub fn read(path: &Path) -> Result<Dem, DemError> {
    let [lat, lon] = corner_from_name(path)?;
    let io = |source| DemError::Io {
        file: path.to_path_buf(),
        source,
    };
    let file = crate::util::input::open_regular_file(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    let n = match len {
        l if l == 2 * 3601 * 3601 => 3601,
        l if l == 2 * 1201 * 1201 => 1201,
        l => {
            return Err(DemError::Malformed {
                file: path.to_path_buf(),
                format: "SRTM .hgt",
                reason: format!(
                    "{l} bytes; a 1\" tile has {} (3601 x 3601 samples) and a 3\" tile {} (1201 x 1201)",
                    2 * 3601 * 3601,
                    2 * 1201 * 1201
                ),
            })
        }
    };
    let mut bytes = Vec::with_capacity(2 * n * n);
    file.take(2 * (n * n) as u64)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() != 2 * n * n {
        return Err(DemError::Truncated {
            file: path.to_path_buf(),
            detail: format!("read {} of {} bytes", bytes.len(), 2 * n * n),
        });
    }
    let z = bytes
        .chunks_exact(2)
        .map(|p| match i16::from_be_bytes([p[0], p[1]]) {
            h if h == VOID || !super::plausible_height(f64::from(h)) => f32::NAN,
            h => f32::from(h),
        })
        .collect();
    let step = 1.0 / (n - 1) as f64;
    Ok(Dem::new(
        path.to_path_buf(),
        n,
        n,
        SampleLattice {
            lon0: lon,
            lat0: lat + 1.0,
            dlon: step,
            dlat: -step,
        },
        z,
        VerticalDatum::Egm96,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn corner_from_the_file_name() {
        for (name, want) in [
            ("N36W085.hgt", [36.0, -85.0]),
            ("dir/s12e003.HGT", [-12.0, 3.0]),
            ("S01W180.hgt", [-1.0, -180.0]),
        ] {
            assert_eq!(corner_from_name(Path::new(name)).unwrap(), want, "{name}");
        }
        for name in [
            "N36W85.hgt",
            "X36W085.hgt",
            "N36W085x.hgt",
            "N90E000.hgt",
            "N10E180.hgt",
        ] {
            let e = corner_from_name(Path::new(name)).unwrap_err().to_string();
            assert!(e.starts_with(name), "{e}");
        }
    }

    #[test]
    fn a_tile_is_read_north_row_first_with_voids() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("N36W085.hgt");
        let n = 1201;
        // z = col + 2 row at sample (col, row); one void at (600, 600),
        // and a sample no ground has (-9999 m) at (0, 1200), read as a void.
        let mut bytes = Vec::with_capacity(2 * n * n);
        for row in 0..n {
            for col in 0..n {
                let z = match (col, row) {
                    (600, 600) => VOID,
                    (0, 1200) => -9999,
                    _ => col as i16 + 2 * row as i16,
                };
                bytes.extend(z.to_be_bytes());
            }
        }
        std::fs::write(&path, &bytes).unwrap();
        let d = read(&path).unwrap();
        assert_eq!(d.extent(), [36.0, 37.0, -85.0, -84.0]);
        // North-west corner: row 0, col 0.
        assert_eq!(d.height(37.0, -85.0).unwrap(), 0.0);
        // South-east corner: col 1200, row 1200.
        assert_eq!(d.height(36.0, -84.0).unwrap(), 1200.0 + 2400.0);
        assert!(d.height(36.0, -85.0).is_err());
        // Between samples the plane is interpolated exactly.
        let (lat, lon) = (37.0 - 100.25 / 1200.0, -85.0 + 10.5 / 1200.0);
        assert!((d.height(lat, lon).unwrap() - (10.5 + 200.5)).abs() < 1e-6);
        assert!(d.height(36.5, -84.5).is_err());
        std::fs::write(&path, &bytes[..bytes.len() - 2]).unwrap();
        let e = read(&path).unwrap_err().to_string();
        assert!(e.contains("N36W085.hgt") && e.contains("bytes"), "{e}");
    }
}
