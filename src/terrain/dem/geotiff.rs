//! GeoTIFF DEMs: one band of int16, uint16, int32, float32 or float64
//! samples, in strips or tiles, uncompressed, LZW or Deflate (with or
//! without a predictor), decoded by the `tiff` crate and placed on the
//! earth by [`super::georef`]. GDAL's nodata tag (42113, an ASCII number)
//! marks voids; so does a sample that is not a height on the earth (NaN,
//! infinite, or outside [`super::LOWEST_M`]..[`super::HIGHEST_M`]).
//! Heights in feet (VerticalUnitsGeoKey) are converted to metres; another
//! vertical unit is refused.
//!
//! Before any sample is decoded, every strip or tile the header lists is
//! checked to lie inside the file, so a truncated download is named as
//! such rather than as a decoding failure.

use super::georef::{self, GeoKeys};
use super::{check_size, Dem, DemError, VerticalDatum};
use std::io::{BufReader, Read, Seek};
use std::path::Path;
use tiff::decoder::{ChunkType, Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::TiffError;

/// TIFF compression codes this reader decodes.
const COMPRESSIONS: [(u16, &str); 4] = [
    (1, "none"),
    (5, "LZW"),
    (8, "Deflate"),
    (32946, "Deflate (old code)"),
];

/// Read a GeoTIFF DEM.
pub fn read(path: &Path) -> Result<Dem, DemError> {
    let file = crate::util::input::open_regular_file(path).map_err(|source| DemError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let len = file
        .metadata()
        .map_err(|source| DemError::Io {
            file: path.to_path_buf(),
            source,
        })?
        .len();
    read_from(path, BufReader::new(file), len)
}

/// Read a GeoTIFF DEM of `len` bytes from `r`; `path` names it in messages.
pub(crate) fn read_from<R: Read + Seek>(path: &Path, r: R, len: u64) -> Result<Dem, DemError> {
    let err = |e: TiffError, part: &str| tiff_error(path, e, part);
    if len < 8 {
        return Err(DemError::Truncated {
            file: path.to_path_buf(),
            detail: format!("{len} bytes, shorter than a TIFF header (8)"),
        });
    }
    let mut limits = Limits::default();
    // Room for the largest raster read; check_memory refuses more first.
    limits.decoding_buffer_size = super::MAX_DECODED_BYTES as usize;
    let mut dec = Decoder::new(r)
        .map_err(|e| err(e, "header"))?
        .with_limits(limits);

    let compression = dec
        .find_tag_unsigned::<u16>(Tag::Compression)
        .map_err(|e| err(e, "Compression tag"))?
        .unwrap_or(1);
    if !COMPRESSIONS.iter().any(|(c, _)| *c == compression) {
        let names: Vec<&str> = COMPRESSIONS[..3].iter().map(|(_, n)| *n).collect();
        return Err(DemError::Unsupported {
            file: path.to_path_buf(),
            what: "compression",
            reason: format!(
                "TIFF compression {compression} ({}); supported: {}",
                compression_name(compression),
                names.join(", ")
            ),
        });
    }
    let bands = dec
        .find_tag_unsigned::<u16>(Tag::SamplesPerPixel)
        .map_err(|e| err(e, "SamplesPerPixel tag"))?
        .unwrap_or(1);
    if bands != 1 {
        return Err(DemError::Unsupported {
            file: path.to_path_buf(),
            what: "layout",
            reason: format!("{bands} samples per pixel; a DEM has one band"),
        });
    }
    let (w, h) = dec.dimensions().map_err(|e| err(e, "image size"))?;
    let (cols, rows) = (w as usize, h as usize);
    check_size(path, cols, rows)?;
    let bits = dec
        .find_tag_unsigned::<u16>(Tag::BitsPerSample)
        .map_err(|e| err(e, "BitsPerSample tag"))?
        .unwrap_or(1);
    super::check_memory(path, cols, rows, u64::from(bits.max(8)).div_ceil(8))?;
    let (offsets, counts) = check_chunks(path, &mut dec, len)?;

    let keys = match dec.find_tag(Tag::GeoKeyDirectoryTag) {
        Ok(Some(v)) => GeoKeys::parse(&v.into_u16_vec().map_err(|e| err(e, "GeoKeyDirectoryTag"))?),
        Ok(None) => Err(georef::GeorefError::NoGeoKeys),
        Err(e) => return Err(err(e, "GeoKeyDirectoryTag")),
    }
    .map_err(|source| DemError::Georef {
        file: path.to_path_buf(),
        source,
    })?;
    let mut f64s = |tag: Tag, name: &str| -> Result<Option<Vec<f64>>, DemError> {
        match dec.find_tag(tag) {
            Ok(Some(v)) => Ok(Some(v.into_f64_vec().map_err(|e| err(e, name))?)),
            Ok(None) => Ok(None),
            Err(e) => Err(err(e, name)),
        }
    };
    let tiepoint = f64s(Tag::ModelTiepointTag, "ModelTiepointTag")?;
    let scale = f64s(Tag::ModelPixelScaleTag, "ModelPixelScaleTag")?;
    let matrix = f64s(Tag::ModelTransformationTag, "ModelTransformationTag")?;
    let lattice = georef::lattice(
        &keys,
        tiepoint.as_deref(),
        scale.as_deref(),
        matrix.as_deref(),
    )
    .map_err(|source| DemError::Georef {
        file: path.to_path_buf(),
        source,
    })?;
    georef::check_extent(&lattice, cols, rows).map_err(|source| DemError::Georef {
        file: path.to_path_buf(),
        source,
    })?;
    let metres_per_unit = keys.metres_per_unit().map_err(|source| DemError::Georef {
        file: path.to_path_buf(),
        source,
    })?;
    let nodata = nodata(path, &mut dec)?;

    let samples = match dec.read_image() {
        Ok(s) => s,
        Err(TiffError::IoError(e))
            if compression == 5 && e.kind() == std::io::ErrorKind::UnexpectedEof =>
        {
            // Every chunk is inside the file (checked above): the crate's
            // LZW reader gave up early; decode the chunks here instead.
            lzw_fallback(path, &mut dec, [cols, rows], &offsets, &counts)?
        }
        Err(e) => return Err(err(e, "image data")),
    };
    let z = to_heights(path, samples, nodata, metres_per_unit)?;
    if z.len() != cols * rows {
        return Err(DemError::Malformed {
            file: path.to_path_buf(),
            format: "TIFF",
            reason: format!("decoded {} samples for a {cols} x {rows} image", z.len()),
        });
    }
    // Heights are taken as above the EGM96 geoid (SRTM's datum) unless the
    // mission file says otherwise: most DEM GeoTIFFs carry no vertical key.
    Ok(Dem::new(
        path.to_path_buf(),
        cols,
        rows,
        lattice,
        z,
        VerticalDatum::Egm96,
    ))
}

fn compression_name(code: u16) -> &'static str {
    match code {
        2 => "CCITT Huffman",
        3 => "CCITT Group 3 fax",
        4 => "CCITT Group 4 fax",
        6 | 7 => "JPEG",
        32773 => "PackBits",
        34887 => "LERC",
        34925 => "LZMA",
        50000 => "Zstandard",
        50001 => "WebP",
        _ => "unknown",
    }
}

/// Every strip or tile the header lists must lie inside the file; their
/// offsets and byte counts.
fn check_chunks<R: Read + Seek>(
    path: &Path,
    dec: &mut Decoder<R>,
    len: u64,
) -> Result<(Vec<u64>, Vec<u64>), DemError> {
    let (kind, offsets, counts) = match dec.get_chunk_type() {
        ChunkType::Strip => ("strip", Tag::StripOffsets, Tag::StripByteCounts),
        ChunkType::Tile => ("tile", Tag::TileOffsets, Tag::TileByteCounts),
    };
    let offsets = dec
        .get_tag_u64_vec(offsets)
        .map_err(|e| tiff_error(path, e, "chunk offsets"))?;
    let counts = dec
        .get_tag_u64_vec(counts)
        .map_err(|e| tiff_error(path, e, "chunk byte counts"))?;
    if offsets.len() != counts.len() {
        return Err(DemError::Malformed {
            file: path.to_path_buf(),
            format: "TIFF",
            reason: format!(
                "{} {kind} offsets but {} byte counts",
                offsets.len(),
                counts.len()
            ),
        });
    }
    for (k, (&o, &c)) in offsets.iter().zip(&counts).enumerate() {
        let end = o.saturating_add(c);
        if end > len {
            return Err(DemError::Truncated {
                file: path.to_path_buf(),
                detail: format!(
                    "{kind} {} of {} ends at byte {end}, but the file has {len} bytes",
                    k + 1,
                    offsets.len()
                ),
            });
        }
    }
    Ok((offsets, counts))
}

/// The image decoded by [`super::lzw_chunks`], as the decoder would give it.
fn lzw_fallback<R: Read + Seek>(
    path: &Path,
    dec: &mut Decoder<R>,
    size: [usize; 2],
    offsets: &[u64],
    counts: &[u64],
) -> Result<DecodingResult, DemError> {
    let tag = |dec: &mut Decoder<R>, t: Tag, name: &str, default: u16| {
        dec.find_tag_unsigned::<u16>(t)
            .map(|v| v.unwrap_or(default))
            .map_err(|e| tiff_error(path, e, name))
    };
    let bits = tag(dec, Tag::BitsPerSample, "BitsPerSample tag", 1)?;
    let format = tag(dec, Tag::SampleFormat, "SampleFormat tag", 1)?;
    let predictor = tag(dec, Tag::Predictor, "Predictor tag", 1)?;
    let (cw, ch) = dec.chunk_dimensions();
    let layout = super::lzw_chunks::Layout {
        size,
        chunk: [cw as usize, ch as usize],
        tiled: dec.get_chunk_type() == ChunkType::Tile,
        bytes: usize::from(bits / 8),
        predictor,
        little_endian: dec.byte_order() == tiff::tags::ByteOrder::LittleEndian,
    };
    let unsupported = |reason: String| DemError::Unsupported {
        file: path.to_path_buf(),
        what: "sample format",
        reason,
    };
    if !matches!((bits, format), (16, 1 | 2) | (32, 2 | 3) | (64, 3)) {
        return Err(unsupported(format!(
            "{bits}-bit samples of SampleFormat {format} in LZW chunks"
        )));
    }
    let bytes =
        super::lzw_chunks::decode(dec.inner(), &layout, offsets, counts).map_err(|detail| {
            DemError::Truncated {
                file: path.to_path_buf(),
                detail,
            }
        })?;
    let words = |n: usize| bytes.chunks_exact(n);
    Ok(match (bits, format) {
        (16, 1) => {
            DecodingResult::U16(words(2).map(|b| u16::from_le_bytes([b[0], b[1]])).collect())
        }
        (16, _) => {
            DecodingResult::I16(words(2).map(|b| i16::from_le_bytes([b[0], b[1]])).collect())
        }
        (32, 2) => DecodingResult::I32(
            words(4)
                .map(|b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
        ),
        (32, _) => DecodingResult::F32(
            words(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect(),
        ),
        _ => DecodingResult::F64(
            words(8)
                .map(|b| f64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
                .collect(),
        ),
    })
}

/// GDAL_NODATA (tag 42113): the void value as ASCII text, if any.
fn nodata<R: Read + Seek>(path: &Path, dec: &mut Decoder<R>) -> Result<Option<f64>, DemError> {
    let text = match dec.find_tag(Tag::GdalNodata) {
        Ok(Some(v)) => v
            .into_string()
            .map_err(|e| tiff_error(path, e, "GDAL_NODATA tag"))?,
        Ok(None) => return Ok(None),
        Err(e) => return Err(tiff_error(path, e, "GDAL_NODATA tag")),
    };
    let t = text.trim_matches(|c: char| c == '\0' || c.is_whitespace());
    if t.eq_ignore_ascii_case("nan") {
        return Ok(Some(f64::NAN));
    }
    t.parse::<f64>().map(Some).map_err(|_| DemError::Malformed {
        file: path.to_path_buf(),
        format: "TIFF",
        reason: format!("GDAL_NODATA tag (42113) is {text:?}, not a number"),
    })
}

/// Samples as f32 heights in metres (each sample times
/// `metres_per_unit`), NaN for a void: the nodata value, and any sample
/// that is not a height on the earth ([`super::plausible_height`]).
fn to_heights(
    path: &Path,
    d: DecodingResult,
    nodata: Option<f64>,
    metres_per_unit: f64,
) -> Result<Vec<f32>, DemError> {
    let conv = |v: &mut dyn Iterator<Item = f64>| -> Vec<f32> {
        v.map(|z| {
            let m = z * metres_per_unit;
            if Some(z) == nodata || !super::plausible_height(m) {
                f32::NAN
            } else {
                m as f32
            }
        })
        .collect()
    };
    Ok(match d {
        DecodingResult::I16(v) => conv(&mut v.into_iter().map(f64::from)),
        DecodingResult::U16(v) => conv(&mut v.into_iter().map(f64::from)),
        DecodingResult::I32(v) => conv(&mut v.into_iter().map(f64::from)),
        DecodingResult::F32(v) => conv(&mut v.into_iter().map(f64::from)),
        DecodingResult::F64(v) => conv(&mut v.into_iter()),
        other => {
            let kind = match other {
                DecodingResult::U8(_) => "uint8",
                DecodingResult::I8(_) => "int8",
                DecodingResult::U32(_) => "uint32",
                DecodingResult::U64(_) => "uint64",
                DecodingResult::I64(_) => "int64",
                DecodingResult::F16(_) => "float16",
                _ => "this",
            };
            return Err(DemError::Unsupported {
                file: path.to_path_buf(),
                what: "sample format",
                reason: format!(
                    "{kind} samples; supported: int16, uint16, int32, float32, float64"
                ),
            });
        }
    })
}

/// A decoder error as a DEM error naming the part being read.
fn tiff_error(path: &Path, e: TiffError, part: &str) -> DemError {
    let file = path.to_path_buf();
    match e {
        TiffError::IoError(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            DemError::Truncated {
                file,
                detail: format!("the file ends inside its {part}"),
            }
        }
        TiffError::IoError(source) => DemError::Io { file, source },
        TiffError::UnsupportedError(u) => DemError::Unsupported {
            file,
            what: "TIFF feature",
            reason: format!("{part}: {u}"),
        },
        other => DemError::Malformed {
            file,
            format: "TIFF",
            reason: format!("{part}: {other}"),
        },
    }
}
