//! The DEM readers against surfaces known exactly: a plane and a Gaussian
//! written in every encoding the GeoTIFF reader claims (int16 and
//! float32; strips and tiles; none, LZW and Deflate; tiepoint + scale or a
//! transformation matrix; PixelIsArea and PixelIsPoint) and as an SRTM
//! tile; the committed Jacksboro GeoTIFF against its `.hgt` equivalent;
//! and the broken files each reader must refuse by name.

use crate::common::dem as dem_support;

use dem_support::{hgt_bytes, wgs84_keys, Layout, SampleType, Spec};
use dhole::terrain::dem::{Dem, DemError, LookupError};
use rand::{Rng, SeedableRng};
use std::path::{Path, PathBuf};

/// 3" step, degrees.
const STEP: f64 = 1.0 / 1200.0;

/// The plane 100 + 2 m per 3" east + 3 m per 3" south of (37 N, 85 W):
/// whole metres at every sample of the 3" lattice of tile N36W085.
fn plane(lat: f64, lon: f64) -> f64 {
    100.0 + 2.0 * (lon + 85.0) / STEP + 3.0 * (37.0 - lat) / STEP
}

/// A Gaussian hill of 800 m over a 200 m floor centred in the fixture.
fn gauss(lat: f64, lon: f64) -> f64 {
    let (lat_c, lon_c, s) = (36.8, -84.93, 12.0 * STEP);
    200.0 + 800.0 * (-((lat - lat_c) / s).powi(2) - ((lon - lon_c) / s).powi(2)).exp()
}

/// The fixture window: samples at lon -85 + (C0 + c) STEP, lat 37 -
/// (R0 + r) STEP.
const C0: usize = 60;
const R0: usize = 200;
const COLS: usize = 53;
const ROWS: usize = 41;

fn sample_pos(c: usize, r: usize) -> (f64, f64) {
    (
        37.0 - (R0 + r) as f64 * STEP,
        -85.0 + (C0 + c) as f64 * STEP,
    )
}

fn spec(f: fn(f64, f64) -> f64, point: bool) -> Spec {
    let z = (0..ROWS * COLS)
        .map(|k| {
            let (lat, lon) = sample_pos(k % COLS, k / COLS);
            f(lat, lon)
        })
        .collect();
    let (lat, lon) = sample_pos(0, 0);
    let half = if point { 0.0 } else { 0.5 * STEP };
    let mut s = Spec::new(COLS, ROWS, z, lon - half, lat + half, [STEP, STEP]);
    s.pixel_is_point = point;
    s.geokeys = Some(wgs84_keys(point));
    s
}

/// Every encoding, as (name, spec) pairs.
fn encodings(f: fn(f64, f64) -> f64) -> Vec<(String, Spec)> {
    let mut out = Vec::new();
    for sample in [SampleType::I16, SampleType::F32] {
        for layout in [Layout::Strips(7), Layout::Tiles(16, 32)] {
            for compression in [1u16, 5, 8] {
                for (point, matrix) in [(false, false), (true, false), (false, true)] {
                    let mut s = spec(f, point);
                    s.sample = sample;
                    s.layout = layout;
                    s.compression = compression;
                    s.matrix = matrix;
                    let name = format!(
                        "{sample:?}-{layout:?}-c{compression}-{}{}",
                        if point { "point" } else { "area" },
                        if matrix { "-matrix" } else { "" }
                    );
                    out.push((name, s));
                }
            }
        }
    }
    out
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// Bilinear interpolation of `f` between the four lattice samples around
/// (lat, lon), computed here from the surface itself.
fn expected_bilinear(f: fn(f64, f64) -> f64, lat: f64, lon: f64, round: bool) -> f64 {
    let fx = (lon + 85.0) / STEP;
    let fy = (37.0 - lat) / STEP;
    let (i, j) = (fx.floor(), fy.floor());
    let (tx, ty) = (fx - i, fy - j);
    let z = |i: f64, j: f64| {
        let v = f(37.0 - j * STEP, -85.0 + i * STEP);
        if round {
            v.round()
        } else {
            f64::from(v as f32)
        }
    };
    (1.0 - tx) * (1.0 - ty) * z(i, j)
        + tx * (1.0 - ty) * z(i + 1.0, j)
        + (1.0 - tx) * ty * z(i, j + 1.0)
        + tx * ty * z(i + 1.0, j + 1.0)
}

/// Points strictly inside the fixture window.
fn points(n: usize) -> Vec<(f64, f64)> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
    (0..n)
        .map(|_| {
            let c = rng.random_range(0.0..(COLS - 1) as f64);
            let r = rng.random_range(0.0..(ROWS - 1) as f64);
            (
                37.0 - (R0 as f64 + r) * STEP,
                -85.0 + (C0 as f64 + c) * STEP,
            )
        })
        .collect()
}

#[test]
fn a_plane_reads_back_exactly_in_every_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points(500);
    for (name, s) in encodings(plane) {
        let path = write(dir.path(), &format!("{name}.tif"), &s.bytes());
        let dem = Dem::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(dem.dims(), [COLS, ROWS], "{name}");
        for &(lat, lon) in &pts {
            let h = dem.height(lat, lon).unwrap();
            // Bilinear interpolation reproduces a plane; the samples are
            // whole metres, exact in int16 and float32.
            assert!(
                (h - plane(lat, lon)).abs() < 1e-6,
                "{name} at ({lat}, {lon}): {h}"
            );
        }
        let [lat_min, lat_max, lon_min, lon_max] = dem.extent();
        let (n, w) = sample_pos(0, 0);
        let (s_, e) = sample_pos(COLS - 1, ROWS - 1);
        for (got, want) in [(lat_max, n), (lon_min, w), (lat_min, s_), (lon_max, e)] {
            assert!((got - want).abs() < 1e-9, "{name}: extent {got} vs {want}");
        }
        assert!(matches!(
            dem.height(n + 0.1 * STEP, w + STEP),
            Err(LookupError::Outside { .. })
        ));
    }
}

#[test]
fn a_gaussian_reads_back_in_every_encoding() {
    let dir = tempfile::tempdir().unwrap();
    let pts = points(500);
    for (name, s) in encodings(gauss) {
        let round = s.sample == SampleType::I16;
        let path = write(dir.path(), &format!("{name}.tif"), &s.bytes());
        let dem = Dem::load(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        for r in 0..ROWS {
            for c in 0..COLS {
                let (lat, lon) = sample_pos(c, r);
                let h = dem.height(lat, lon).unwrap();
                let tol = if round { 0.5 + 1e-9 } else { 1e-3 };
                assert!(
                    (h - gauss(lat, lon)).abs() <= tol,
                    "{name} sample ({c}, {r}): {h}"
                );
            }
        }
        for &(lat, lon) in &pts {
            let h = dem.height(lat, lon).unwrap();
            let want = expected_bilinear(gauss, lat, lon, round);
            assert!(
                (h - want).abs() < 1e-6,
                "{name} at ({lat}, {lon}): {h} vs {want}"
            );
        }
    }
}

#[test]
fn an_srtm_tile_reads_the_same_surfaces() {
    let dir = tempfile::tempdir().unwrap();
    for (f, tol) in [(plane as fn(f64, f64) -> f64, 1e-6), (gauss, 1e-6)] {
        let bytes = hgt_bytes(1201, |c, r| {
            f(37.0 - r as f64 * STEP, -85.0 + c as f64 * STEP)
        });
        let path = write(dir.path(), "N36W085.hgt", &bytes);
        let dem = Dem::load(&path).unwrap();
        assert_eq!(dem.dims(), [1201, 1201]);
        assert_eq!(dem.extent(), [36.0, 37.0, -85.0, -84.0]);
        for (lat, lon) in points(500) {
            let h = dem.height(lat, lon).unwrap();
            let want = expected_bilinear(f, lat, lon, true);
            assert!((h - want).abs() < tol, "({lat}, {lon}): {h} vs {want}");
        }
    }
}

#[test]
fn voids_are_refused_in_both_formats() {
    let dir = tempfile::tempdir().unwrap();
    let void = |lat: f64, lon: f64| {
        let (vlat, vlon) = sample_pos(20, 20);
        if (lat - vlat).abs() < 1e-9 && (lon - vlon).abs() < 1e-9 {
            f64::NAN
        } else {
            plane(lat, lon)
        }
    };
    let (vlat, vlon) = sample_pos(20, 20);
    let near = (vlat + 0.3 * STEP, vlon - 0.6 * STEP);
    let far = sample_pos(5, 5);
    for sample in [SampleType::I16, SampleType::F32] {
        let mut s = spec(void, false);
        s.sample = sample;
        s.compression = 8;
        let path = write(dir.path(), &format!("void-{sample:?}.tif"), &s.bytes());
        let dem = Dem::load(&path).unwrap();
        assert!(matches!(
            dem.height(near.0, near.1),
            Err(LookupError::Void { .. })
        ));
        assert!((dem.height(far.0, far.1).unwrap() - plane(far.0, far.1)).abs() < 1e-6);
    }
    let bytes = hgt_bytes(1201, |c, r| {
        void(37.0 - r as f64 * STEP, -85.0 + c as f64 * STEP)
    });
    let dem = Dem::load(&write(dir.path(), "N36W085.hgt", &bytes)).unwrap();
    assert!(dem.height(near.0, near.1).is_err());
    assert!(dem.height(far.0, far.1).is_ok());
}

fn jacksboro() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("missions/dem/jacksboro.tif")
}

#[test]
fn the_jacksboro_geotiff_is_where_its_provenance_says() {
    let dem = Dem::load(&jacksboro()).unwrap();
    assert_eq!(dem.dims(), [403, 344]);
    assert_eq!(dem.range(), Some([236.0, 1076.0]));
    // Cell edges lon -84.41375..-84.07792, lat 36.44625..36.73292: the
    // samples sit half a 3" cell inside.
    let [lat_min, lat_max, lon_min, lon_max] = dem.extent();
    for (got, want) in [
        (lon_min, -84.41375 + STEP / 2.0),
        (lon_max, -84.0779167 - STEP / 2.0),
        (lat_max, 36.7329167 - STEP / 2.0),
        (lat_min, 36.44625 + STEP / 2.0),
    ] {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
    // The first sample of the source array and its highest point.
    assert_eq!(
        dem.height(36.7325, -84.413333333333).unwrap().round(),
        483.0
    );
    assert_eq!(
        dem.height(36.485, -84.2308333333333).unwrap().round(),
        1076.0
    );
}

/// The Jacksboro samples read with the `tiff` crate alone, for the
/// equivalent `.hgt` tile.
fn raw_jacksboro() -> Vec<i16> {
    let f = std::fs::File::open(jacksboro()).unwrap();
    let mut d = tiff::decoder::Decoder::new(std::io::BufReader::new(f)).unwrap();
    match d.read_image().unwrap() {
        tiff::decoder::DecodingResult::I16(v) => v,
        other => panic!("not int16: {other:?}"),
    }
}

#[test]
fn jacksboro_as_an_srtm_tile_gives_the_same_heights_to_the_cm() {
    let raw = raw_jacksboro();
    assert_eq!(raw.len(), 403 * 344);
    // The first sample (lat 36.7325, lon -84.413333) is row 321, column
    // 704 of the 3" tile N36W085 (north edge 37 N, west edge 85 W).
    let (r0, c0) = (321, 704);
    let bytes = hgt_bytes(1201, |c, r| {
        if (c0..c0 + 403).contains(&c) && (r0..r0 + 344).contains(&r) {
            f64::from(raw[(r - r0) * 403 + (c - c0)])
        } else {
            f64::NAN
        }
    });
    let dir = tempfile::tempdir().unwrap();
    let hgt = Dem::load(&write(dir.path(), "N36W085.hgt", &bytes)).unwrap();
    let tif = Dem::load(&jacksboro()).unwrap();
    let [lat_min, lat_max, lon_min, lon_max] = tif.extent();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    for _ in 0..20_000 {
        let lat = rng.random_range(lat_min..lat_max);
        let lon = rng.random_range(lon_min..lon_max);
        let (a, b) = (tif.height(lat, lon).unwrap(), hgt.height(lat, lon).unwrap());
        assert!(
            (a - b).abs() < 0.01,
            "({lat}, {lon}): GeoTIFF {a} m, .hgt {b} m"
        );
    }
    // Just outside the GeoTIFF's samples the tile is void.
    assert!(hgt.height(lat_max + 0.5 * STEP, lon_min + 0.1).is_err());
}

#[test]
fn jacksboro_reencoded_reads_the_same() {
    // The committed file's samples rewritten in the other encodings. The
    // float32 LZW 32 x 32 tiles are a file the `tiff` crate alone stops
    // reading early (its LZW reader wants an end code after the output
    // is full); the reader decodes those chunks itself.
    let raw = raw_jacksboro();
    let tif = Dem::load(&jacksboro()).unwrap();
    let z: Vec<f64> = raw.iter().map(|&v| f64::from(v)).collect();
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
    let [lat_min, lat_max, lon_min, lon_max] = tif.extent();
    let pts: Vec<(f64, f64)> = (0..2000)
        .map(|_| {
            (
                rng.random_range(lat_min..lat_max),
                rng.random_range(lon_min..lon_max),
            )
        })
        .collect();
    for (name, sample, layout, compression) in [
        ("lzw", SampleType::I16, Layout::Strips(16), 5),
        ("deflate-tiles", SampleType::I16, Layout::Tiles(64, 32), 8),
        (
            "float32-lzw-tiles",
            SampleType::F32,
            Layout::Tiles(32, 32),
            5,
        ),
        ("float32-plain", SampleType::F32, Layout::Strips(1), 1),
    ] {
        let mut s = Spec::new(
            403,
            344,
            z.clone(),
            -84.41375,
            36.7329166666667,
            [STEP, STEP],
        );
        s.sample = sample;
        s.layout = layout;
        s.compression = compression;
        let dem = Dem::load(&write(dir.path(), &format!("{name}.tif"), &s.bytes())).unwrap();
        for &(lat, lon) in &pts {
            let (a, b) = (tif.height(lat, lon).unwrap(), dem.height(lat, lon).unwrap());
            assert!((a - b).abs() < 1e-6, "{name} at ({lat}, {lon}): {a} vs {b}");
        }
    }
}

#[test]
fn lzw_tiles_from_another_writer_read_the_same() {
    // tifffile + imagecodecs wrote these (tests/fixtures/dem/make_lzw_tiles.py):
    // a 96 x 80 crop of Jacksboro in 16 x 16 LZW tiles, with the
    // horizontal and floating-point predictors and without one.
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/dem");
    let tif = Dem::load(&jacksboro()).unwrap();
    for name in [
        "crop-i16-lzw-pred2-tiles.tif",
        "crop-f32-lzw-pred3-tiles.tif",
        "crop-f32-lzw-tiles.tif",
    ] {
        let path = dir.join(name);
        let dem = Dem::load(&path).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(dem.dims(), [96, 80], "{name}");
        let [lat_min, lat_max, lon_min, lon_max] = dem.extent();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(9);
        for _ in 0..2000 {
            let lat = rng.random_range(lat_min..lat_max);
            let lon = rng.random_range(lon_min..lon_max);
            let (a, b) = (tif.height(lat, lon).unwrap(), dem.height(lat, lon).unwrap());
            assert!((a - b).abs() < 1e-6, "{name} at ({lat}, {lon}): {a} vs {b}");
        }
    }
}

/// The error for `bytes` written as `name`, as text.
fn refused(dir: &Path, name: &str, bytes: &[u8]) -> (DemError, String) {
    let path = write(dir, name, bytes);
    let e = Dem::load(&path).expect_err(name);
    let msg = e.to_string();
    assert!(msg.starts_with(&path.display().to_string()), "{msg}");
    (e, msg)
}

#[test]
fn broken_files_are_refused_by_name_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let good = spec(plane, false);
    let bytes = good.bytes();

    let (e, msg) = refused(d, "cut-data.tif", &bytes[..bytes.len() - 100]);
    assert!(matches!(e, DemError::Truncated { .. }), "{msg}");
    assert!(msg.contains("strip 6 of 6 ends at byte"), "{msg}");
    let (e, msg) = refused(d, "cut-header.tif", &bytes[..60]);
    assert!(matches!(e, DemError::Truncated { .. }), "{msg}");
    let (_, msg) = refused(d, "empty.tif", &[]);
    assert!(msg.contains("truncated"), "{msg}");
    let (e, msg) = refused(d, "text.tif", b"not a tiff at all, just text");
    assert!(matches!(e, DemError::Malformed { .. }), "{msg}");

    for (code, name) in [(7u16, "JPEG"), (34887, "LERC"), (32773, "PackBits")] {
        let mut s = good.clone();
        s.compression = code;
        let (e, msg) = refused(d, &format!("c{code}.tif"), &s.bytes());
        assert!(matches!(e, DemError::Unsupported { .. }), "{msg}");
        assert!(
            msg.contains(&format!(
                "unsupported compression: TIFF compression {code} ({name})"
            )),
            "{msg}"
        );
    }

    let mut utm = good.clone();
    utm.geokeys = Some(vec![(1024, 1), (1025, 1), (3072, 32616)]);
    let (_, msg) = refused(d, "utm.tif", &utm.bytes());
    assert!(
        msg.contains("unsupported projection: projected coordinates (EPSG:32616)"),
        "{msg}"
    );

    let mut plain = good.clone();
    plain.geokeys = None;
    let (_, msg) = refused(d, "plain.tif", &plain.bytes());
    assert!(
        msg.contains("missing geokeys: no GeoKeyDirectoryTag (34735)"),
        "{msg}"
    );
    let mut no_gcs = good.clone();
    no_gcs.geokeys = Some(vec![(1024, 2), (1025, 1)]);
    let (_, msg) = refused(d, "no-gcs.tif", &no_gcs.bytes());
    assert!(
        msg.contains("missing geokeys: no GeographicTypeGeoKey (2048)"),
        "{msg}"
    );

    let mut bad_nodata = good.clone();
    bad_nodata.nodata = Some("none".into());
    let (_, msg) = refused(d, "nodata.tif", &bad_nodata.bytes());
    assert!(msg.contains("GDAL_NODATA"), "{msg}");

    let (_, msg) = refused(d, "N36W085.hgt", &[0u8; 1000]);
    assert!(msg.contains("1000 bytes"), "{msg}");
    let (_, msg) = refused(d, "tile.hgt", &hgt_bytes(1201, |_, _| 0.0));
    assert!(msg.contains("named after its south-west corner"), "{msg}");
    let (_, msg) = refused(d, "dem.asc", b"ncols 2");
    assert!(msg.contains("unknown DEM file type"), "{msg}");
    let e = Dem::load(&d.join("missing.tif")).unwrap_err();
    assert!(matches!(e, DemError::Io { .. }));
}

/// The fixture's plane with its heights in another unit, as float32.
fn plane_in(metres_per_unit: f64, unit_key: Option<u16>) -> Spec {
    let mut s = spec(plane, false);
    s.sample = SampleType::F32;
    s.z = s.z.iter().map(|m| m / metres_per_unit).collect();
    if let Some(u) = unit_key {
        s.geokeys.as_mut().unwrap().push((4099, u));
    }
    s
}

#[test]
fn heights_in_feet_read_as_metres() {
    let dir = tempfile::tempdir().unwrap();
    for (name, per, key) in [
        ("metre.tif", 1.0, Some(9001)),
        ("foot.tif", 0.3048, Some(9002)),
        ("ussft.tif", 1200.0 / 3937.0, Some(9003)),
    ] {
        let dem = Dem::load(&write(dir.path(), name, &plane_in(per, key).bytes())).unwrap();
        for (lat, lon) in points(50) {
            let h = dem.height(lat, lon).unwrap();
            let want = expected_bilinear(plane, lat, lon, false);
            // float32 keeps about 7 digits of the feet.
            assert!(
                (h - want).abs() < 1e-3,
                "{name} ({lat}, {lon}): {h} vs {want}"
            );
        }
    }
    // NAVD88 in US survey feet, said only by the vertical system.
    let mut s = plane_in(1200.0 / 3937.0, None);
    s.geokeys.as_mut().unwrap().push((4096, 6360));
    let dem = Dem::load(&write(dir.path(), "navd88ft.tif", &s.bytes())).unwrap();
    let (lat, lon) = sample_pos(10, 10);
    assert!((dem.height(lat, lon).unwrap() - plane(lat, lon)).abs() < 1e-3);
}

#[test]
fn units_and_places_that_are_not_real_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (e, msg) = refused(d, "km.tif", &plane_in(1000.0, Some(9036)).bytes());
    assert!(matches!(e, DemError::Georef { .. }), "{msg}");
    assert!(
        msg.contains("unsupported unit in VerticalUnitsGeoKey (4099): EPSG unit 9036 (kilometre)"),
        "{msg}"
    );

    let mut radians = spec(plane, false);
    for k in radians.geokeys.as_mut().unwrap() {
        if k.0 == 2054 {
            k.1 = 9101;
        }
    }
    let (_, msg) = refused(d, "radians.tif", &radians.bytes());
    assert!(
        msg.contains("GeogAngularUnitsGeoKey (2054)") && msg.contains("radian"),
        "{msg}"
    );

    // A pixel scale in metres where degrees belong.
    let mut metres = spec(plane, false);
    metres.step = [90.0, 90.0];
    let (_, msg) = refused(d, "metre-scale.tif", &metres.bytes());
    assert!(msg.contains("sample step of 90 deg"), "{msg}");

    // Latitude and longitude swapped in the tiepoint.
    let mut swapped = spec(plane, false);
    (swapped.west, swapped.north) = (swapped.north, swapped.west);
    swapped.north = -swapped.north + 100.0;
    let (_, msg) = refused(d, "swapped.tif", &swapped.bytes());
    assert!(msg.contains("beyond +-90"), "{msg}");
}

#[test]
fn samples_no_ground_has_are_voids() {
    let dir = tempfile::tempdir().unwrap();
    let (vlat, vlon) = sample_pos(20, 20);
    let near = (vlat + 0.3 * STEP, vlon - 0.6 * STEP);
    let far = sample_pos(5, 5);
    for (k, bad) in [
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e30,
        -1e30,
        -3.4e38,
        12_000.0,
    ]
    .into_iter()
    .enumerate()
    {
        let mut s = spec(plane, false);
        s.sample = SampleType::F32;
        s.nodata = None;
        s.z[20 * COLS + 20] = bad;
        let dem = Dem::load(&write(dir.path(), &format!("bad{k}.tif"), &s.bytes())).unwrap();
        assert!(
            matches!(dem.height(near.0, near.1), Err(LookupError::Void { .. })),
            "{bad}"
        );
        assert!((dem.height(far.0, far.1).unwrap() - plane(far.0, far.1)).abs() < 1e-3);
        let [lo, hi] = dem.range().unwrap();
        assert!(lo > 0.0 && hi < 2000.0, "{bad}: range {lo}..{hi}");
    }
}
