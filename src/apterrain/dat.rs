//! AP_Terrain's per-degree `.DAT` files, for vehicles loaded from an SD
//! card (the `terrain/` directory ArduPilot reads before asking a ground
//! station).
//!
//! A file (`S36E149.DAT`: the integer degrees south-west of its area)
//! is a sequence of 2048-byte IO blocks. Block `n = stride * grid_idx_x +
//! grid_idx_y` sits at byte `2048 n`, where `stride` is the number of block
//! columns per degree at that latitude (AP_Terrain::east_blocks, with two
//! spare). Each IO block starts with the packed `grid_block` struct of
//! AP_Terrain.h, little-endian, 1821 bytes, then zeros:
//!
//! | bytes | field |
//! |---|---|
//! | 0..8 | bitmap (u64): sub-grids present |
//! | 8..12, 12..16 | lat, lon (i32, 1e-7 deg) of the south-west corner |
//! | 16..18 | crc (u16): CRC-16/XMODEM of the 1821 bytes with crc = 0 |
//! | 18..20 | version (u16) = 1 |
//! | 20..22 | spacing (u16), metres |
//! | 22..1814 | height[28][32] (i16, metres AMSL; x north, y east) |
//! | 1814..1818 | grid_idx_x, grid_idx_y (u16) |
//! | 1818..1820 | lon_degrees (i16) |
//! | 1820 | lat_degrees (i8) |
//!
//! Blocks between the ones written are left zero: ArduPilot reads such a
//! block as absent (bad version and CRC) and asks for it over MAVLink.

use super::{subgrid_heights, BlockId, HeightSource, Placement};
use super::{FULL_MASK, MUL_Y, SIZE_X, SIZE_Y, SPACING_Y, SUBGRID, SUBGRIDS};
use std::collections::BTreeMap;

/// Bytes of an IO block on disk.
pub const IO_BLOCK: usize = 2048;
/// Bytes of the packed grid_block struct.
pub const BLOCK_DATA: usize = 1821;
/// TERRAIN_GRID_FORMAT_VERSION.
pub const FORMAT_VERSION: u16 = 1;

/// CRC-16/XMODEM (CCITT polynomial 0x1021, initial 0, no reflection), as
/// ArduPilot's crc16_ccitt with a zero seed.
pub fn crc16_xmodem(bytes: &[u8]) -> u16 {
    let mut crc: u16 = 0;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x1021
            } else {
                crc << 1
            };
        }
    }
    crc
}

/// Block columns per degree file at the file's latitude
/// (AP_Terrain::east_blocks): the width of the degree at its southern
/// edge plus two blocks, in block steps.
pub fn east_blocks(lat_degrees: i8, lon_degrees: i16, spacing: u16, placement: Placement) -> u32 {
    let lat = i64::from(lat_degrees) * 10_000_000;
    let lon = i64::from(lon_degrees) * 10_000_000;
    let s = f64::from(spacing);
    let (lat2, lon2) = placement.offset(lat, lon + 10_000_000, 0.0, 2.0 * s * SIZE_Y as f64);
    let (_, east) = placement.distance_ne(lat, lon, lat2, lon2);
    (east as f32 / (s * SPACING_Y as f64) as f32) as u32
}

/// A block with its heights, as a file holds it.
#[derive(Debug, Clone, PartialEq)]
pub struct GridBlock {
    /// Where it is.
    pub id: BlockId,
    /// Sub-grids present.
    pub bitmap: u64,
    /// Heights, metres AMSL, `[x north][y east]`.
    pub height: Box<[[i16; SIZE_Y]; SIZE_X]>,
}

impl GridBlock {
    /// The block filled from `source`; a sub-grid with any point the
    /// source lacks is left out of the bitmap (and zero).
    pub fn fill(id: BlockId, source: &dyn HeightSource) -> GridBlock {
        let mut height = Box::new([[0i16; SIZE_Y]; SIZE_X]);
        let mut bitmap = 0u64;
        for bit in 0..SUBGRIDS {
            if let Some(h) = subgrid_heights(source, &id, bit) {
                let (x0, y0) = (
                    (bit as usize / MUL_Y) * SUBGRID,
                    (bit as usize % MUL_Y) * SUBGRID,
                );
                for x in 0..SUBGRID {
                    for y in 0..SUBGRID {
                        height[x0 + x][y0 + y] = h[x * SUBGRID + y];
                    }
                }
                bitmap |= 1 << bit;
            }
        }
        GridBlock { id, bitmap, height }
    }

    /// Whether every sub-grid is present.
    pub fn complete(&self) -> bool {
        self.bitmap & FULL_MASK == FULL_MASK
    }

    /// The IO block number within its degree file.
    pub fn blocknum(&self) -> u32 {
        east_blocks(
            self.id.lat_degrees,
            self.id.lon_degrees,
            self.id.spacing,
            self.id.placement,
        ) * u32::from(self.id.grid_idx_x)
            + u32::from(self.id.grid_idx_y)
    }

    /// The 2048-byte IO block, CRC filled in.
    pub fn to_bytes(&self) -> [u8; IO_BLOCK] {
        let mut b = [0u8; IO_BLOCK];
        b[0..8].copy_from_slice(&self.bitmap.to_le_bytes());
        b[8..12].copy_from_slice(&self.id.lat.to_le_bytes());
        b[12..16].copy_from_slice(&self.id.lon.to_le_bytes());
        b[18..20].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
        b[20..22].copy_from_slice(&self.id.spacing.to_le_bytes());
        let mut at = 22;
        for row in self.height.iter() {
            for h in row {
                b[at..at + 2].copy_from_slice(&h.to_le_bytes());
                at += 2;
            }
        }
        b[1814..1816].copy_from_slice(&self.id.grid_idx_x.to_le_bytes());
        b[1816..1818].copy_from_slice(&self.id.grid_idx_y.to_le_bytes());
        b[1818..1820].copy_from_slice(&self.id.lon_degrees.to_le_bytes());
        b[1820] = self.id.lat_degrees as u8;
        let crc = crc16_xmodem(&b[..BLOCK_DATA]);
        b[16..18].copy_from_slice(&crc.to_le_bytes());
        b
    }

    /// Read an IO block back, as placed by `placement`: `None` for an
    /// empty slot (zero version); an error for a bad CRC or version.
    pub fn from_bytes(b: &[u8], placement: Placement) -> Result<Option<GridBlock>, DatError> {
        if b.len() < BLOCK_DATA {
            return Err(DatError::Short { len: b.len() });
        }
        let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
        let version = u16_at(18);
        if version == 0 && u16_at(20) == 0 {
            return Ok(None);
        }
        if version != FORMAT_VERSION {
            return Err(DatError::Version { found: version });
        }
        let stored = u16_at(16);
        let mut copy = b[..BLOCK_DATA].to_vec();
        copy[16] = 0;
        copy[17] = 0;
        let crc = crc16_xmodem(&copy);
        if crc != stored {
            return Err(DatError::Crc {
                stored,
                computed: crc,
            });
        }
        let i32_at = |i: usize| i32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        let mut height = Box::new([[0i16; SIZE_Y]; SIZE_X]);
        let mut at = 22;
        for row in height.iter_mut() {
            for h in row.iter_mut() {
                *h = i16::from_le_bytes([b[at], b[at + 1]]);
                at += 2;
            }
        }
        let mut bitmap = [0u8; 8];
        bitmap.copy_from_slice(&b[0..8]);
        Ok(Some(GridBlock {
            id: BlockId {
                lat_degrees: b[1820] as i8,
                lon_degrees: i16::from_le_bytes([b[1818], b[1819]]),
                grid_idx_x: u16_at(1814),
                grid_idx_y: u16_at(1816),
                lat: i32_at(8),
                lon: i32_at(12),
                spacing: u16_at(20),
                placement,
            },
            bitmap: u64::from_le_bytes(bitmap),
            height,
        }))
    }
}

/// A .DAT file that cannot be read back.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DatError {
    /// Fewer bytes than a block.
    #[error("block of {len} bytes, shorter than the {BLOCK_DATA}-byte grid_block")]
    Short {
        /// Bytes there.
        len: usize,
    },
    /// An unknown format version.
    #[error("format version {found}, expected {FORMAT_VERSION}")]
    Version {
        /// Version found.
        found: u16,
    },
    /// The CRC does not match the contents.
    #[error("CRC {stored:#06x} stored, {computed:#06x} computed")]
    Crc {
        /// CRC in the block.
        stored: u16,
        /// CRC of the contents.
        computed: u16,
    },
}

/// The file name AP_Terrain gives a degree: `S36E149.DAT`.
pub fn file_name(lat_degrees: i8, lon_degrees: i16) -> String {
    format!(
        "{}{:02}{}{:03}.DAT",
        if lat_degrees < 0 { 'S' } else { 'N' },
        i32::from(lat_degrees).unsigned_abs().min(99),
        if lon_degrees < 0 { 'W' } else { 'E' },
        i32::from(lon_degrees).unsigned_abs().min(999)
    )
}

/// The degree files holding `blocks`: (file name, bytes), each block at
/// its offset and zeros between.
pub fn files(blocks: &[GridBlock]) -> Vec<(String, Vec<u8>)> {
    let mut by_file: BTreeMap<(i8, i16), Vec<&GridBlock>> = BTreeMap::new();
    for b in blocks {
        by_file
            .entry((b.id.lat_degrees, b.id.lon_degrees))
            .or_default()
            .push(b);
    }
    by_file
        .into_iter()
        .map(|((lat, lon), blocks)| {
            let len = blocks
                .iter()
                .map(|b| b.blocknum() as usize + 1)
                .max()
                .unwrap_or(0)
                * IO_BLOCK;
            let mut bytes = vec![0u8; len];
            for b in blocks {
                let at = b.blocknum() as usize * IO_BLOCK;
                bytes[at..at + IO_BLOCK].copy_from_slice(&b.to_bytes());
            }
            (file_name(lat, lon), bytes)
        })
        .collect()
}

/// Every block of a degree file (empty slots skipped), or the first bad
/// block's number and why.
pub fn read_file(bytes: &[u8], placement: Placement) -> Result<Vec<GridBlock>, (usize, DatError)> {
    let mut out = Vec::new();
    for (n, chunk) in bytes.chunks(IO_BLOCK).enumerate() {
        if let Some(b) = GridBlock::from_bytes(chunk, placement).map_err(|e| (n, e))? {
            out.push(b);
        }
    }
    Ok(out)
}

/// The blocks ArduPilot would want for a mission: those around each of
/// `positions` (degrees), as it requests them, at `spacing` metres.
pub fn blocks_for(positions: &[(f64, f64)], spacing: u16, placement: Placement) -> Vec<BlockId> {
    let mut out: Vec<BlockId> = Vec::new();
    for &(lat, lon) in positions {
        for b in BlockId::around(lat, lon, spacing, placement) {
            if !out.contains(&b) {
                out.push(b);
            }
        }
    }
    out.sort();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_is_xmodem() {
        assert_eq!(crc16_xmodem(b"123456789"), 0x31C3);
    }

    #[test]
    fn blocks_read_back_with_their_crc() {
        let source =
            |lat: f64, lon: f64| Some(500.0 + (lat + 35.0) * 1000.0 + (lon - 149.0) * 100.0);
        let id = BlockId::containing(-35.363262, 149.165237, 100, Placement::Current);
        let block = GridBlock::fill(id, &source);
        assert!(block.complete());
        let bytes = block.to_bytes();
        assert_eq!(bytes.len(), IO_BLOCK);
        assert!(bytes[BLOCK_DATA..].iter().all(|&b| b == 0));
        let back = GridBlock::from_bytes(&bytes, Placement::Current)
            .unwrap()
            .unwrap();
        assert_eq!(back, block);
        let mut bad = bytes;
        bad[100] ^= 1;
        assert!(matches!(
            GridBlock::from_bytes(&bad, Placement::Current),
            Err(DatError::Crc { .. })
        ));
        assert_eq!(file_name(-36, 149), "S36E149.DAT");
        assert_eq!(file_name(47, -8), "N47W008.DAT");
    }

    /// ArduCopter 4.7 SITL, served the nine blocks around
    /// (-35.363262, 149.165237), wrote them to S36E149.DAT at IO blocks
    /// 956..958, 990..992 and 1024..1026: 34 block columns per row, the
    /// home block (row 29, column 5) at 991.
    #[test]
    fn blocks_sit_where_arducopter_4_7_writes_them() {
        assert_eq!(east_blocks(-36, 149, 100, Placement::Current), 34);
        let around = BlockId::around(-35.363262, 149.165237, 100, Placement::Current);
        let source = |_: f64, _: f64| Some(1.0);
        let mut nums: Vec<u32> = around
            .iter()
            .map(|&id| GridBlock::fill(id, &source).blocknum())
            .collect();
        assert_eq!(nums[0], 991);
        nums.sort();
        assert_eq!(nums, [956, 957, 958, 990, 991, 992, 1024, 1025, 1026]);
        let files = files(
            &around
                .iter()
                .map(|&id| GridBlock::fill(id, &source))
                .collect::<Vec<_>>(),
        );
        assert_eq!(files.len(), 1);
        assert_eq!(files[0].0, "S36E149.DAT");
        assert_eq!(files[0].1.len(), 1027 * IO_BLOCK);
        let back = read_file(&files[0].1, Placement::Current).unwrap();
        assert_eq!(back.len(), 9);
        assert!(back.iter().all(|b| b.complete() && around.contains(&b.id)));
    }
}
