//! Test fixtures for the DEM readers: a GeoTIFF writer independent of the
//! reader under test (its own tag layout, LZW through weezl, Deflate
//! through flate2), able to write every encoding the reader claims and the
//! broken files it must refuse, and an SRTM `.hgt` writer.
#![allow(dead_code)]

use std::io::Write;

/// Sample type of a GeoTIFF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SampleType {
    /// int16 (heights rounded to whole metres).
    I16,
    /// float32.
    F32,
}

/// How the samples are cut into chunks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Layout {
    /// Strips of this many rows.
    Strips(usize),
    /// Tiles of this width and height (multiples of 16).
    Tiles(usize, usize),
}

/// What a GeoTIFF holds and how it is written.
#[derive(Debug, Clone)]
pub struct Spec {
    pub cols: usize,
    pub rows: usize,
    /// Heights, row-major, north row first; NaN writes the nodata value.
    pub z: Vec<f64>,
    pub sample: SampleType,
    pub layout: Layout,
    /// TIFF compression code: 1 none, 5 LZW, 8 Deflate (others are
    /// written as uncompressed data under that code).
    pub compression: u16,
    /// Longitude and latitude of the north-west pixel corner (PixelIsArea)
    /// or of the north-west sample (PixelIsPoint), degrees.
    pub west: f64,
    pub north: f64,
    /// Degrees per pixel east and south.
    pub step: [f64; 2],
    pub pixel_is_point: bool,
    /// Write ModelTransformationTag instead of tiepoint + pixel scale.
    pub matrix: bool,
    /// GeoKeys (id, value); None writes no GeoKeyDirectoryTag at all.
    pub geokeys: Option<Vec<(u16, u16)>>,
    /// GDAL_NODATA text.
    pub nodata: Option<String>,
}

/// GeoKeys of geographic WGS84 with the given raster type.
pub fn wgs84_keys(pixel_is_point: bool) -> Vec<(u16, u16)> {
    vec![
        (1024, 2),
        (1025, if pixel_is_point { 2 } else { 1 }),
        (2048, 4326),
        (2054, 9102),
    ]
}

impl Spec {
    /// Strips of 8 rows, uncompressed int16, PixelIsArea, WGS84, nodata -32768.
    pub fn new(
        cols: usize,
        rows: usize,
        z: Vec<f64>,
        west: f64,
        north: f64,
        step: [f64; 2],
    ) -> Spec {
        assert_eq!(z.len(), cols * rows);
        Spec {
            cols,
            rows,
            z,
            sample: SampleType::I16,
            layout: Layout::Strips(8),
            compression: 1,
            west,
            north,
            step,
            pixel_is_point: false,
            matrix: false,
            geokeys: Some(wgs84_keys(false)),
            nodata: Some("-32768".into()),
        }
    }

    fn sample_bytes(&self, v: f64) -> Vec<u8> {
        match self.sample {
            SampleType::I16 => {
                let s = if v.is_nan() { -32768 } else { v.round() as i16 };
                s.to_le_bytes().to_vec()
            }
            SampleType::F32 => {
                let s = if v.is_nan() {
                    self.nodata
                        .as_deref()
                        .and_then(|t| t.parse::<f32>().ok())
                        .unwrap_or(f32::NAN)
                } else {
                    v as f32
                };
                s.to_le_bytes().to_vec()
            }
        }
    }

    fn compress(&self, raw: &[u8]) -> Vec<u8> {
        match self.compression {
            5 => weezl::encode::Encoder::with_tiff_size_switch(weezl::BitOrder::Msb, 8)
                .encode(raw)
                .expect("LZW"),
            8 => {
                let mut e =
                    flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
                e.write_all(raw).expect("deflate");
                e.finish().expect("deflate")
            }
            _ => raw.to_vec(),
        }
    }

    /// The chunks in file order, compressed.
    fn chunks(&self) -> Vec<Vec<u8>> {
        let at = |c: usize, r: usize| -> f64 {
            if c < self.cols && r < self.rows {
                self.z[r * self.cols + c]
            } else {
                0.0
            }
        };
        let mut out = Vec::new();
        match self.layout {
            Layout::Strips(n) => {
                for r0 in (0..self.rows).step_by(n) {
                    let mut raw = Vec::new();
                    for r in r0..(r0 + n).min(self.rows) {
                        for c in 0..self.cols {
                            raw.extend(self.sample_bytes(at(c, r)));
                        }
                    }
                    out.push(self.compress(&raw));
                }
            }
            Layout::Tiles(tw, th) => {
                for r0 in (0..self.rows).step_by(th) {
                    for c0 in (0..self.cols).step_by(tw) {
                        let mut raw = Vec::new();
                        for r in r0..r0 + th {
                            for c in c0..c0 + tw {
                                raw.extend(self.sample_bytes(at(c, r)));
                            }
                        }
                        out.push(self.compress(&raw));
                    }
                }
            }
        }
        out
    }

    /// The whole file, little-endian classic TIFF.
    pub fn bytes(&self) -> Vec<u8> {
        const SHORT: u16 = 3;
        const LONG: u16 = 4;
        const ASCII: u16 = 2;
        const DOUBLE: u16 = 12;
        enum V {
            S(Vec<u16>),
            L(Vec<u32>),
            D(Vec<f64>),
            A(Vec<u8>),
        }
        let chunks = self.chunks();
        let (bits, format) = match self.sample {
            SampleType::I16 => (16u16, 2u16),
            SampleType::F32 => (32, 3),
        };
        let counts: Vec<u32> = chunks.iter().map(|c| c.len() as u32).collect();
        let mut tags: Vec<(u16, V)> = vec![
            (256, V::L(vec![self.cols as u32])),
            (257, V::L(vec![self.rows as u32])),
            (258, V::S(vec![bits])),
            (259, V::S(vec![self.compression])),
            (262, V::S(vec![1])),
            (277, V::S(vec![1])),
            (284, V::S(vec![1])),
            (339, V::S(vec![format])),
        ];
        let offsets_tag = match self.layout {
            Layout::Strips(n) => {
                tags.push((278, V::L(vec![n as u32])));
                tags.push((279, V::L(counts)));
                273
            }
            Layout::Tiles(tw, th) => {
                tags.push((322, V::L(vec![tw as u32])));
                tags.push((323, V::L(vec![th as u32])));
                tags.push((325, V::L(counts)));
                324
            }
        };
        tags.push((offsets_tag, V::L(vec![0; chunks.len()])));
        if self.matrix {
            let m = vec![
                self.step[0],
                0.0,
                0.0,
                self.west,
                0.0,
                -self.step[1],
                0.0,
                self.north,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
                1.0,
            ];
            tags.push((34264, V::D(m)));
        } else {
            tags.push((33550, V::D(vec![self.step[0], self.step[1], 0.0])));
            tags.push((33922, V::D(vec![0.0, 0.0, 0.0, self.west, self.north, 0.0])));
        }
        if let Some(keys) = &self.geokeys {
            let mut d = vec![1u16, 1, 0, keys.len() as u16];
            let mut keys = keys.clone();
            keys.sort();
            for (id, v) in keys {
                d.extend([id, 0, 1, v]);
            }
            tags.push((34735, V::S(d)));
        }
        if let Some(n) = &self.nodata {
            let mut a = n.as_bytes().to_vec();
            a.push(0);
            tags.push((42113, V::A(a)));
        }
        tags.sort_by_key(|t| t.0);

        let encode = |v: &V| -> (u16, u32, Vec<u8>) {
            match v {
                V::S(s) => (
                    SHORT,
                    s.len() as u32,
                    s.iter().flat_map(|x| x.to_le_bytes()).collect(),
                ),
                V::L(s) => (
                    LONG,
                    s.len() as u32,
                    s.iter().flat_map(|x| x.to_le_bytes()).collect(),
                ),
                V::D(s) => (
                    DOUBLE,
                    s.len() as u32,
                    s.iter().flat_map(|x| x.to_le_bytes()).collect(),
                ),
                V::A(s) => (ASCII, s.len() as u32, s.clone()),
            }
        };
        // Data area after the IFD: out-of-line values, then chunks.
        let ifd_len = 2 + 12 * tags.len() + 4;
        let mut extra_len = 0;
        for (_, v) in &tags {
            let (_, _, b) = encode(v);
            if b.len() > 4 {
                extra_len += b.len() + (b.len() & 1);
            }
        }
        let chunk_start = 8 + ifd_len + extra_len;
        let mut offsets = Vec::new();
        let mut pos = chunk_start as u32;
        for c in &chunks {
            offsets.push(pos);
            pos += c.len() as u32;
        }
        for t in &mut tags {
            if t.0 == offsets_tag {
                t.1 = V::L(offsets.clone());
            }
        }
        let mut out = b"II*\0".to_vec();
        out.extend(8u32.to_le_bytes());
        out.extend((tags.len() as u16).to_le_bytes());
        let mut extra = Vec::new();
        for (tag, v) in &tags {
            let (ty, count, b) = encode(v);
            out.extend(tag.to_le_bytes());
            out.extend(ty.to_le_bytes());
            out.extend(count.to_le_bytes());
            if b.len() <= 4 {
                let mut b = b.clone();
                b.resize(4, 0);
                out.extend(b);
            } else {
                out.extend(((8 + ifd_len + extra.len()) as u32).to_le_bytes());
                extra.extend(&b);
                if b.len() & 1 == 1 {
                    extra.push(0);
                }
            }
        }
        out.extend(0u32.to_le_bytes());
        out.extend(extra);
        assert_eq!(out.len(), chunk_start);
        for c in chunks {
            out.extend(c);
        }
        out
    }
}

/// An SRTM tile's bytes: `n` x `n` big-endian int16 from `z(col, row)`
/// (north row first), NaN written as the void -32768.
pub fn hgt_bytes(n: usize, z: impl Fn(usize, usize) -> f64) -> Vec<u8> {
    let mut out = Vec::with_capacity(2 * n * n);
    for row in 0..n {
        for col in 0..n {
            let v = z(col, row);
            let s: i16 = if v.is_nan() { -32768 } else { v.round() as i16 };
            out.extend(s.to_be_bytes());
        }
    }
    out
}
