//! The ground-station side of ArduPilot's terrain protocol, as a state
//! machine without I/O: TERRAIN_REQUEST in, TERRAIN_DATA out, at a bounded
//! rate, as MAVProxy's terrain module answers.
//!
//! A TERRAIN_REQUEST names a block (its south-west corner in 1e-7 degrees
//! and the grid spacing in metres) and a mask of the 4 x 4 sub-grids the
//! vehicle lacks. Each wanted sub-grid is answered with one TERRAIN_DATA:
//! the block's corner and spacing, the bit, and 16 heights in whole
//! metres AMSL (row by row northwards, each row eastwards), at the grid
//! points [`crate::apterrain`] places exactly as the vehicle does, by the
//! server's [`Placement`] (ArduPilot 4.1 and later unless told otherwise).
//! A request whose corner is no block's under that placement is refused
//! and counted: the vehicle places its grid by the other convention, and
//! heights sent for it would land tens of metres from where they belong.
//! A later
//! request for the same block replaces the earlier one's mask (the
//! vehicle asks again, every two seconds, for what it still lacks). Bits
//! the height source cannot fill are dropped and counted.
//!
//! Times are milliseconds on the caller's clock; the caller sends what
//! [`TerrainServer::poll`] returns and calls it again by
//! [`TerrainServer::next_due`].

use crate::apterrain::{subgrid_heights, BlockId, HeightSource, Placement, FULL_MASK};
use crate::link::MavMessage;
use mavlink::dialects::ardupilotmega::TERRAIN_DATA_DATA;
#[allow(deprecated)] // REQUEST_DATA_STREAM: see extra3_request
use mavlink::dialects::ardupilotmega::{MavDataStream, REQUEST_DATA_STREAM_DATA};
use std::collections::{HashMap, VecDeque};

/// Default most TERRAIN_DATA messages per second. A TERRAIN_DATA frame is
/// 55 bytes in MAVLink 2, so this is about all a 57600 baud telemetry
/// radio carries: lower it where the radio is shared with other traffic.
pub const DEFAULT_RATE_HZ: f64 = 100.0;

/// Stream rate asked for, Hz. ArduPilot sends at most one TERRAIN_REQUEST
/// per stream tick and waits two seconds between requests on a link, so
/// any rate from 0.5 Hz up gets every request it makes; 2 Hz halves the
/// wait after a block is complete.
pub(crate) const EXTRA3_RATE_HZ: u16 = 2;

/// The message that makes ArduPilot ask this link for terrain.
///
/// ArduPilot sends TERRAIN_REQUEST (and TERRAIN_REPORT) as part of its
/// EXTRA3 stream, on each link only as fast as that link's ground station
/// asked for the stream (REQUEST_DATA_STREAM or the SRn_EXTRA3 parameter).
/// A fresh link has asked for nothing, so a vehicle with missing terrain
/// never asks a ground station that does not send this. It goes to the
/// link it arrives on only, and leaves the other links' rates alone.
/// MAVLink marks REQUEST_DATA_STREAM deprecated in favour of message
/// intervals, but ArduPilot's streams are still set by it, as every
/// ground station that serves terrain (MAVProxy, Mission Planner) does.
#[allow(deprecated)]
pub fn extra3_request(target_system: u8, target_component: u8) -> MavMessage {
    MavMessage::REQUEST_DATA_STREAM(REQUEST_DATA_STREAM_DATA {
        req_message_rate: EXTRA3_RATE_HZ,
        target_system,
        target_component,
        req_stream_id: MavDataStream::MAV_DATA_STREAM_EXTRA3,
        start_stop: 1,
    })
}

/// Counters of a server.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TerrainStats {
    /// TERRAIN_REQUEST messages handled.
    pub requests: u64,
    /// TERRAIN_DATA messages sent.
    pub sent: u64,
    /// Sub-grids asked for that the source could not fill.
    pub unavailable: u64,
    /// Requests refused: spacing 0, or a corner that is no block's corner
    /// under this server's placement (see [`BlockId::with_corner`]).
    pub refused: u64,
}

#[derive(Debug, Clone, Copy)]
struct Pending {
    block: BlockId,
    mask: u64,
}

/// Answers TERRAIN_REQUEST from a height source.
pub struct TerrainServer<S> {
    source: S,
    pending: VecDeque<Pending>,
    interval_ms: f64,
    next_ms: f64,
    stats: TerrainStats,
    placement: Placement,
    /// Per block, the sub-grids found unavailable: asked for again, they
    /// are not new work.
    unavailable: HashMap<BlockId, u64>,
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
            placement: Placement::default(),
            unavailable: HashMap::new(),
        }
    }

    /// The same server placing blocks by `placement`.
    pub fn with_placement(mut self, placement: Placement) -> TerrainServer<S> {
        self.placement = placement;
        self
    }

    /// The placement the server answers by.
    pub fn placement(&self) -> Placement {
        self.placement
    }

    /// Counters so far.
    pub fn stats(&self) -> TerrainStats {
        self.stats
    }

    /// Whether sub-grids are waiting to be sent.
    pub fn busy(&self) -> bool {
        !self.pending.is_empty()
    }

    /// Take a message from the vehicle; anything but TERRAIN_REQUEST is
    /// ignored. True when the request asks for sub-grids the server can
    /// still try to send (not refused, not all known to be unavailable):
    /// a vehicle asking again and again for what nobody has is not work.
    pub fn handle(&mut self, msg: &MavMessage) -> bool {
        let MavMessage::TERRAIN_REQUEST(r) = msg else {
            return false;
        };
        self.stats.requests += 1;
        let Some(block) = BlockId::with_corner(r.lat, r.lon, r.grid_spacing, self.placement) else {
            self.stats.refused += 1;
            return false;
        };
        let mask = r.mask & FULL_MASK & !self.unavailable.get(&block).copied().unwrap_or(0);
        match self.pending.iter_mut().find(|p| p.block == block) {
            Some(p) => p.mask = mask,
            None if mask != 0 => self.pending.push_back(Pending { block, mask }),
            None => {}
        }
        mask != 0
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
            let block = p.block;
            let Some(data) = subgrid_heights(&self.source, &block, bit) else {
                self.stats.unavailable += 1;
                *self.unavailable.entry(block).or_default() |= 1u64 << bit;
                continue;
            };
            self.stats.sent += 1;
            self.next_ms = now_ms.max(self.next_ms) + self.interval_ms;
            return Some(MavMessage::TERRAIN_DATA(TERRAIN_DATA_DATA {
                lat: block.lat,
                lon: block.lon,
                grid_spacing: block.spacing,
                data,
                gridbit: bit as u8,
            }));
        }
        None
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
        let b = BlockId::containing(-35.36, 149.16, 100, Placement::Current);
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
        let b = BlockId::containing(-35.36, 149.16, 100, Placement::Current);
        assert!(s.handle(&request(&b, 0b11)));
        assert!(s.handle(&request(&b, 0b100)));
        assert!(s.poll(0.0).is_none());
        assert_eq!(s.stats().unavailable, 1);
        assert!(!s.busy());
        // Asked again for what is known to be missing: nothing to do.
        assert!(!s.handle(&request(&b, 0b100)));
        assert!(!s.busy());
        assert_eq!(s.stats().unavailable, 1);
    }

    #[test]
    fn corners_of_the_other_placement_are_refused() {
        let source = |_: f64, _: f64| Some(600.0);
        let old = BlockId::containing(-35.363262, 149.165237, 100, Placement::Pre41);
        let new = BlockId::containing(-35.363262, 149.165237, 100, Placement::Current);
        let mut s = TerrainServer::new(source, 1000.0);
        s.handle(&request(&old, 1));
        assert_eq!(s.stats().refused, 1);
        assert!(!s.busy());
        s.handle(&request(&new, 1));
        assert!(matches!(s.poll(0.0), Some(MavMessage::TERRAIN_DATA(d)) if d.lon == new.lon));
        let mut s = TerrainServer::new(source, 1000.0).with_placement(Placement::Pre41);
        s.handle(&request(&new, 1));
        s.handle(&request(&old, 1));
        assert_eq!(s.stats().refused, 1);
        assert!(matches!(s.poll(0.0), Some(MavMessage::TERRAIN_DATA(d)) if d.lon == old.lon));
    }
}
