//! LZW-compressed GeoTIFF chunks decoded here, for the files the `tiff`
//! crate (0.11) refuses: with some tile sizes its LZW reader stops with
//! "no lzw end code found" once the output is full but before it has
//! read the chunk's end-of-information code, although every sample was
//! decoded. libtiff stops as soon as the
//! chunk's samples are out; so does this decoder, and a chunk that yields
//! fewer bytes than it must is still refused as truncated.
//!
//! Handles one band of 16-, 32- or 64-bit samples in strips or tiles,
//! without a predictor, with the horizontal predictor (2) for integers or
//! the floating-point predictor (3), in either byte order.

use std::io::{Read, Seek, SeekFrom};

/// How the chunks are laid out and what a sample is.
pub(crate) struct Layout {
    /// Image width and height, samples.
    pub size: [usize; 2],
    /// Chunk width and height, samples (a strip is `size[0]` wide).
    pub(crate) chunk: [usize; 2],
    /// Whether the chunks are tiles (else strips).
    pub(crate) tiled: bool,
    /// Bytes per sample: 2, 4 or 8.
    pub bytes: usize,
    /// TIFF Predictor tag: 1 none, 2 horizontal, 3 floating point.
    pub(crate) predictor: u16,
    /// Whether the file is little-endian.
    pub(crate) little_endian: bool,
}

/// Decode every chunk and return the image's samples in file byte order
/// converted to native bytes, row-major, `bytes` per sample. Err names
/// the chunk that failed and why.
pub(crate) fn decode<R: Read + Seek>(
    r: &mut R,
    l: &Layout,
    offsets: &[u64],
    counts: &[u64],
) -> Result<Vec<u8>, String> {
    let [w, h] = l.size;
    let [cw, ch] = l.chunk;
    let across = if l.tiled { w.div_ceil(cw) } else { 1 };
    let mut image = vec![0u8; w * h * l.bytes];
    for (k, (&off, &count)) in offsets.iter().zip(counts).enumerate() {
        let (c0, r0) = ((k % across) * cw, (k / across) * ch);
        if r0 >= h {
            break;
        }
        // A strip's last one holds only the rows left; a tile is always whole.
        let rows = if l.tiled { ch } else { ch.min(h - r0) };
        let mut input = vec![0u8; count as usize];
        r.seek(SeekFrom::Start(off))
            .and_then(|_| r.read_exact(&mut input))
            .map_err(|e| format!("chunk {} of {}: {e}", k + 1, offsets.len()))?;
        let mut out = vec![0u8; cw * rows * l.bytes];
        let mut dec = weezl::decode::Decoder::with_tiff_size_switch(weezl::BitOrder::Msb, 8);
        let (mut at_in, mut at_out) = (0, 0);
        while at_out < out.len() {
            let res = dec.decode_bytes(&input[at_in..], &mut out[at_out..]);
            at_in += res.consumed_in;
            at_out += res.consumed_out;
            match res.status {
                Ok(weezl::LzwStatus::Ok) if res.consumed_in + res.consumed_out > 0 => {}
                Ok(_) => break,
                Err(e) => return Err(format!("chunk {} of {}: LZW: {e}", k + 1, offsets.len())),
            }
        }
        if at_out < out.len() {
            return Err(format!(
                "chunk {} of {} decodes to {at_out} of its {} bytes",
                k + 1,
                offsets.len(),
                out.len()
            ));
        }
        for row in out.chunks_exact_mut(cw * l.bytes) {
            unpredict(row, l)?;
        }
        for dr in 0..rows.min(h - r0) {
            let n = cw.min(w - c0) * l.bytes;
            let src = &out[dr * cw * l.bytes..][..n];
            let dst = ((r0 + dr) * w + c0) * l.bytes;
            image[dst..dst + n].copy_from_slice(src);
        }
    }
    Ok(image)
}

/// Undo the predictor on one row and leave its samples in native byte order.
fn unpredict(row: &mut [u8], l: &Layout) -> Result<(), String> {
    let b = l.bytes;
    match l.predictor {
        1 | 2 => {
            if !l.little_endian {
                for s in row.chunks_exact_mut(b) {
                    s.reverse();
                }
            }
            if cfg!(target_endian = "big") {
                for s in row.chunks_exact_mut(b) {
                    s.reverse();
                }
            }
            if l.predictor == 2 {
                // Integer sums wrap: each sample adds its left neighbour.
                let mut prev = 0u64;
                for s in row.chunks_exact_mut(b) {
                    let mut v = [0u8; 8];
                    v[..b].copy_from_slice(s);
                    let cur = u64::from_le_bytes(v).wrapping_add(prev);
                    let cur = if b == 8 {
                        cur
                    } else {
                        cur & ((1u64 << (8 * b)) - 1)
                    };
                    s.copy_from_slice(&cur.to_le_bytes()[..b]);
                    prev = cur;
                }
            }
            Ok(())
        }
        3 => {
            // Bytes differenced along the row, then stored plane by plane,
            // most significant byte of every sample first.
            for i in 1..row.len() {
                row[i] = row[i].wrapping_add(row[i - 1]);
            }
            let n = row.len() / b;
            let planes = row.to_vec();
            for s in 0..n {
                for k in 0..b {
                    // Big-endian sample bytes into native (little) order.
                    row[s * b + (b - 1 - k)] = planes[k * n + s];
                }
            }
            if cfg!(target_endian = "big") {
                for s in row.chunks_exact_mut(b) {
                    s.reverse();
                }
            }
            Ok(())
        }
        p => Err(format!("predictor {p} is not one of 1, 2, 3")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(bytes: usize, predictor: u16, little_endian: bool) -> Layout {
        Layout {
            size: [3, 1],
            chunk: [3, 1],
            tiled: false,
            bytes,
            predictor,
            little_endian,
        }
    }

    #[test]
    fn horizontal_predictor_sums_with_wrap_around() {
        // 1, +2, -1 (0xffff) as little-endian int16 differences.
        let mut row = [1, 0, 2, 0, 255, 255];
        unpredict(&mut row, &layout(2, 2, true)).unwrap();
        let v: Vec<i16> = row
            .chunks(2)
            .map(|b| i16::from_le_bytes([b[0], b[1]]))
            .collect();
        assert_eq!(v, [1, 3, 2]);
        // The same differences stored big-endian.
        let mut row = [0, 1, 0, 2, 255, 255];
        unpredict(&mut row, &layout(2, 2, false)).unwrap();
        let v: Vec<i16> = row
            .chunks(2)
            .map(|b| i16::from_le_bytes([b[0], b[1]]))
            .collect();
        assert_eq!(v, [1, 3, 2]);
    }

    #[test]
    fn floating_point_predictor_undoes_byte_planes() {
        // 1.0, 2.0, -0.5 as float32: big-endian bytes 3f800000, 40000000,
        // bf000000, stored plane by plane (3f 40 bf | 80 00 00 | 00.. | 00..)
        // and then differenced byte by byte.
        let planes = [0x3fu8, 0x40, 0xbf, 0x80, 0, 0, 0, 0, 0, 0, 0, 0];
        let mut row = planes;
        for i in (1..row.len()).rev() {
            row[i] = row[i].wrapping_sub(row[i - 1]);
        }
        unpredict(&mut row, &layout(4, 3, true)).unwrap();
        let v: Vec<f32> = row
            .chunks(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
        assert_eq!(v, [1.0, 2.0, -0.5]);
    }
}
