//! The ground-station side of ArduPilot's terrain protocol, as a state
//! machine without I/O: TERRAIN_REQUEST in, TERRAIN_DATA out, at a bounded
//! rate, as MAVProxy's terrain module answers.
//!
//! A TERRAIN_REQUEST names a block (its south-west corner in 1e-7 degrees
//! and the grid spacing in metres) and a mask of the 4 x 4 sub-grids the
//! vehicle lacks. Each wanted sub-grid is answered with one TERRAIN_DATA:
//! the block's corner and spacing, the bit, and 16 heights in whole
//! metres AMSL (row by row northwards, each row eastwards), at the grid
//! points [`crate::apterrain`] places exactly as the vehicle does. A later
//! request for the same block replaces the earlier one's mask (the
//! vehicle asks again, every two seconds, for what it still lacks). Bits
//! the height source cannot fill are dropped and counted.
//!
//! Times are milliseconds on the caller's clock; the caller sends what
//! [`TerrainServer::poll`] returns and calls it again by
//! [`TerrainServer::next_due`].

use super::MavMessage;
use crate::apterrain::{subgrid_heights, BlockId, HeightSource, FULL_MASK};
use mavlink::dialects::ardupilotmega::TERRAIN_DATA_DATA;
use std::collections::VecDeque;

/// Default most TERRAIN_DATA messages per second. A TERRAIN_DATA frame is
/// 55 bytes in MAVLink 2, so this is about all a 57600 baud telemetry
/// radio carries: lower it where the radio is shared with other traffic.
pub const DEFAULT_RATE_HZ: f64 = 100.0;

/// Counters of a server.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TerrainStats {
    /// TERRAIN_REQUEST messages handled.
    pub requests: u64,
    /// TERRAIN_DATA messages sent.
    pub sent: u64,
    /// Sub-grids asked for that the source could not fill.
    pub unavailable: u64,
    /// Requests refused: those with spacing 0. A corner is not checked
    /// against the vehicle's block layout: heights are computed at the
    /// grid points offset from the corner the request names, so they are
    /// the true heights of the points the vehicle will store them for.
    pub refused: u64,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    lat: i32,
    lon: i32,
    spacing: u16,
    mask: u64,
}

/// Answers TERRAIN_REQUEST from a height source.
pub struct TerrainServer<S> {
    source: S,
    pending: VecDeque<Pending>,
    interval_ms: f64,
    next_ms: f64,
    stats: TerrainStats,
}

impl<S: HeightSource> TerrainServer<S> {
    /// A server over `source` sending at most `rate_hz` TERRAIN_DATA per second.
    pub fn new(source: S, rate_hz: f64) -> TerrainServer<S> {
        TerrainServer {
            source,
            pending: VecDeque::new(),
            interval_ms: 1000.0 / rate_hz.max(0.001),
            next_ms: 0.0,
            stats: TerrainStats::default(),
        }
    }

    /// Counters so far.
    pub fn stats(&self) -> TerrainStats {
        self.stats
    }

    /// Whether sub-grids are waiting to be sent.
    pub fn busy(&self) -> bool {
        !self.pending.is_empty()
    }

    /// Take a message from the vehicle; anything but TERRAIN_REQUEST is ignored.
    pub fn handle(&mut self, msg: &MavMessage) {
        let MavMessage::TERRAIN_REQUEST(r) = msg else {
            return;
        };
        self.stats.requests += 1;
        if r.grid_spacing == 0 {
            self.stats.refused += 1;
            return;
        }
        let mask = r.mask & FULL_MASK;
        match self
            .pending
            .iter_mut()
            .find(|p| (p.lat, p.lon, p.spacing) == (r.lat, r.lon, r.grid_spacing))
        {
            Some(p) => p.mask = mask,
            None if mask != 0 => self.pending.push_back(Pending {
                lat: r.lat,
                lon: r.lon,
                spacing: r.grid_spacing,
                mask,
            }),
            None => {}
        }
    }

    /// When the next message may go, ms (None when nothing is pending).
    pub fn next_due(&self) -> Option<f64> {
        self.busy().then_some(self.next_ms)
    }

    /// The next TERRAIN_DATA to send at `now_ms`, if one is due.
    pub fn poll(&mut self, now_ms: f64) -> Option<MavMessage> {
        if now_ms < self.next_ms {
            return None;
        }
        while let Some(p) = self.pending.front_mut() {
            if p.mask == 0 {
                self.pending.pop_front();
                continue;
            }
            let bit = p.mask.trailing_zeros();
            p.mask &= !(1u64 << bit);
            let block = block_at(p.lat, p.lon, p.spacing);
            let Some(data) = subgrid_heights(&self.source, &block, bit) else {
                self.stats.unavailable += 1;
                continue;
            };
            self.stats.sent += 1;
            self.next_ms = now_ms.max(self.next_ms) + self.interval_ms;
            return Some(MavMessage::TERRAIN_DATA(TERRAIN_DATA_DATA {
                lat: p.lat,
                lon: p.lon,
                grid_spacing: p.spacing,
                data,
                gridbit: bit as u8,
            }));
        }
        None
    }
}

/// The block whose corner the vehicle named: grid points are offsets from
/// that corner, so only the corner and spacing matter here; the indices
/// are what a vehicle would compute for a point just inside it.
fn block_at(lat: i32, lon: i32, spacing: u16) -> BlockId {
    BlockId {
        lat,
        lon,
        spacing,
        ..BlockId::containing(
            f64::from(lat) * 1e-7 + 1e-7,
            f64::from(lon) * 1e-7 + 1e-7,
            spacing,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega::TERRAIN_REQUEST_DATA;

    fn request(b: &BlockId, mask: u64) -> MavMessage {
        MavMessage::TERRAIN_REQUEST(TERRAIN_REQUEST_DATA {
            mask,
            lat: b.lat,
            lon: b.lon,
            grid_spacing: b.spacing,
        })
    }

    #[test]
    fn answers_each_wanted_subgrid_at_the_rate() {
        let source = |lat: f64, _lon: f64| Some(600.0 + (lat + 35.0) * 10_000.0);
        let mut s = TerrainServer::new(source, 10.0);
        let b = BlockId::containing(-35.36, 149.16, 100);
        s.handle(&request(&b, 0b1010_0001));
        let mut sent = Vec::new();
        let mut t: f64 = 0.0;
        while let Some(due) = s.next_due() {
            t = t.max(due);
            if let Some(MavMessage::TERRAIN_DATA(d)) = s.poll(t) {
                sent.push((t, d));
            }
        }
        let bits: Vec<u8> = sent.iter().map(|(_, d)| d.gridbit).collect();
        assert_eq!(bits, [0, 5, 7]);
        // 10 per second: 100 ms apart.
        assert_eq!(sent[2].0 - sent[0].0, 200.0);
        // Heights are the source's at the block's grid points.
        let d = &sent[1].1;
        let (lat, lon) = b.point(0, 5 * 4 + 1);
        assert_eq!(
            d.data[1],
            crate::apterrain::stored_height(source(lat, lon).unwrap())
        );
        assert_eq!(s.stats().sent, 3);
    }

    #[test]
    fn a_new_request_replaces_the_mask_and_gaps_are_counted() {
        let source = |lat: f64, _lon: f64| (lat > -35.0).then_some(10.0);
        let mut s = TerrainServer::new(source, 1000.0);
        let b = BlockId::containing(-35.36, 149.16, 100);
        s.handle(&request(&b, 0b11));
        s.handle(&request(&b, 0b100));
        assert!(s.poll(0.0).is_none());
        assert_eq!(s.stats().unavailable, 1);
        assert!(!s.busy());
    }
}
