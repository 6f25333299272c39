//! The vehicle side of ArduPilot's terrain protocol, for the mock
//! autopilot: what AP_Terrain asks a ground station for once it holds a
//! terrain-frame mission, as a state machine without I/O.
//!
//! The blocks wanted are those AP_Terrain's mission check looks up
//! (TerrainMission.cpp): for every NAV_WAYPOINT, the waypoint itself and
//! four points ten grid spacings away at bearings 45, 135, 225 and 315
//! degrees; and the nine blocks around home that its position check asks
//! for (TerrainGCS.cpp). Each block still missing sub-grids is asked for
//! with TERRAIN_REQUEST (its corner, spacing and the mask of missing
//! sub-grids) and asked again two seconds later while anything is missing,
//! as AP_Terrain re-asks. ArduPilot paces itself to one request per two
//! seconds per link; the mock asks for every block at once, so that a
//! ground station's rate limit, not the mock's pacing, sets how long the
//! terrain takes.

use crate::apterrain::{e7, BlockId, Placement, FULL_MASK, MUL_Y, SIZE_X, SIZE_Y, SUBGRID};
use crate::link::MavMessage;
use crate::mission::raw::{RawHome, RawMission};
use mavlink::dialects::ardupilotmega::TERRAIN_REQUEST_DATA;

/// Milliseconds between requests for a block still missing sub-grids.
pub(crate) const RETRY_MS: f64 = 2000.0;

struct Wanted {
    id: BlockId,
    bitmap: u64,
    asked_ms: Option<f64>,
    height: Box<[[i16; SIZE_Y]; SIZE_X]>,
}

/// How far the vehicle has got.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainProgress {
    /// Blocks wanted.
    pub blocks: usize,
    /// Of them, complete.
    pub complete: usize,
    /// Sub-grids received (each counted once).
    pub subgrids: u32,
    /// TERRAIN_REQUEST messages sent.
    pub requests: u64,
    /// When the last block was completed, ms after the mission was stored.
    pub done_ms: Option<f64>,
}

/// The terrain a vehicle wants for its mission, and what it has.
pub(crate) struct TerrainRequester {
    blocks: Vec<Wanted>,
    started_ms: Option<f64>,
    done_ms: Option<f64>,
    requests: u64,
}

/// The five points AP_Terrain checks for a waypoint at (lat, lon) degrees.
fn waypoint_points(lat: f64, lon: f64, spacing: u16) -> Vec<(f64, f64)> {
    let d = f64::from(spacing) * 10.0;
    let mut pts = vec![(lat, lon)];
    for k in 0..4 {
        let bearing = (45.0 + 90.0 * f64::from(k)).to_radians();
        let (la, lo) =
            Placement::Current.offset(e7(lat), e7(lon), d * bearing.cos(), d * bearing.sin());
        pts.push((la as f64 * 1e-7, lo as f64 * 1e-7));
    }
    pts
}

impl TerrainRequester {
    /// What a vehicle at `home` wants for `mission` at `spacing` metres:
    /// nothing unless the mission has a terrain-frame item. Blocks are
    /// placed as ArduPilot 4.1 and later place them.
    pub fn for_mission(
        mission: &RawMission,
        home: Option<RawHome>,
        spacing: u16,
    ) -> TerrainRequester {
        let mut ids: Vec<BlockId> = Vec::new();
        let mut add = |b: BlockId| {
            if !ids.contains(&b) {
                ids.push(b);
            }
        };
        if mission.items.iter().any(|i| i.frame == 10) {
            for it in mission.items.iter().filter(|i| i.command == 16) {
                for (lat, lon) in waypoint_points(it.lat, it.lon, spacing) {
                    add(BlockId::containing(lat, lon, spacing, Placement::Current));
                }
            }
            if let Some(h) = home.or(mission.home) {
                for b in BlockId::around(h.lat, h.lon, spacing, Placement::Current) {
                    add(b);
                }
            }
        }
        TerrainRequester {
            blocks: ids
                .into_iter()
                .map(|id| Wanted {
                    id,
                    bitmap: 0,
                    asked_ms: None,
                    height: Box::new([[0; SIZE_Y]; SIZE_X]),
                })
                .collect(),
            started_ms: None,
            done_ms: None,
            requests: 0,
        }
    }

    /// Whether there is anything to ask for at all.
    pub(crate) fn wants_terrain(&self) -> bool {
        !self.blocks.is_empty()
    }

    /// Whether every wanted block is complete.
    pub fn complete(&self) -> bool {
        self.blocks.iter().all(|b| b.bitmap == FULL_MASK)
    }

    /// Progress so far.
    pub fn progress(&self) -> TerrainProgress {
        TerrainProgress {
            blocks: self.blocks.len(),
            complete: self.blocks.iter().filter(|b| b.bitmap == FULL_MASK).count(),
            subgrids: self.blocks.iter().map(|b| b.bitmap.count_ones()).sum(),
            requests: self.requests,
            done_ms: self.done_ms,
        }
    }

    /// The requests due at `now_ms`.
    pub fn poll(&mut self, now_ms: f64) -> Vec<MavMessage> {
        self.started_ms.get_or_insert(now_ms);
        let mut out = Vec::new();
        for b in &mut self.blocks {
            if b.bitmap == FULL_MASK || b.asked_ms.is_some_and(|t| now_ms - t < RETRY_MS) {
                continue;
            }
            b.asked_ms = Some(now_ms);
            self.requests += 1;
            out.push(MavMessage::TERRAIN_REQUEST(TERRAIN_REQUEST_DATA {
                mask: FULL_MASK & !b.bitmap,
                lat: b.id.lat,
                lon: b.id.lon,
                grid_spacing: b.id.spacing,
            }));
        }
        out
    }

    /// Take a message from the ground station at `now_ms`; TERRAIN_DATA
    /// for a wanted block fills its sub-grid (as AP_Terrain::handle_terrain_data).
    pub fn handle(&mut self, msg: &MavMessage, now_ms: f64) {
        let MavMessage::TERRAIN_DATA(d) = msg else {
            return;
        };
        if u32::from(d.gridbit) >= FULL_MASK.count_ones() {
            return;
        }
        let Some(b) = self
            .blocks
            .iter_mut()
            .find(|b| (b.id.lat, b.id.lon, b.id.spacing) == (d.lat, d.lon, d.grid_spacing))
        else {
            return;
        };
        let x0 = (usize::from(d.gridbit) / MUL_Y) * SUBGRID;
        let y0 = (usize::from(d.gridbit) % MUL_Y) * SUBGRID;
        for x in 0..SUBGRID {
            for y in 0..SUBGRID {
                b.height[x0 + x][y0 + y] = d.data[x * SUBGRID + y];
            }
        }
        b.bitmap |= 1 << d.gridbit;
        if self.done_ms.is_none() && self.complete() {
            self.done_ms = Some(now_ms - self.started_ms.unwrap_or(now_ms));
        }
    }

    /// The heights received, per block: (block, grid point, height AMSL m)
    /// for every point of every complete sub-grid.
    pub fn received(&self) -> Vec<(BlockId, (usize, usize), i16)> {
        let mut out = Vec::new();
        for b in &self.blocks {
            for x in 0..SIZE_X {
                for y in 0..SIZE_Y {
                    let bit = (x / SUBGRID) * MUL_Y + y / SUBGRID;
                    if b.bitmap & (1 << bit) != 0 {
                        out.push((b.id, (x, y), b.height[x][y]));
                    }
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::apterrain::HeightSource;
    use crate::link::gcs::terrain::TerrainServer;
    use crate::mission::raw::{Firmware, RawItem};

    fn mission(frame: u8) -> RawMission {
        let wp = |lat: f64, lon: f64| RawItem {
            command: 16,
            frame,
            params: [0.0; 4],
            lat,
            lon,
            alt: 30.0,
            autocontinue: true,
        };
        RawMission {
            firmware: Firmware::ArduPilot,
            home: Some(RawHome {
                lat: -35.363262,
                lon: 149.165237,
                alt_amsl: 584.0,
            }),
            items: vec![wp(-35.36, 149.17), wp(-35.33, 149.20)],
        }
    }

    #[test]
    fn only_terrain_frame_missions_want_terrain() {
        assert!(!TerrainRequester::for_mission(&mission(3), None, 100).wants_terrain());
        assert!(TerrainRequester::for_mission(&mission(10), None, 100).wants_terrain());
    }

    #[test]
    fn a_server_fills_every_block_and_retries_cover_losses() {
        let source =
            |lat: f64, lon: f64| Some(500.0 + (lat + 36.0) * 300.0 + (lon - 149.0) * 200.0);
        let mut v = TerrainRequester::for_mission(&mission(10), None, 100);
        let mut s = TerrainServer::new(source, 100.0);
        let mut t = 0.0;
        let mut lost = 0u64;
        while !v.complete() && t < 60_000.0 {
            for r in v.poll(t) {
                s.handle(&r);
            }
            while let Some(d) = s.poll(t) {
                // Lose every seventh sub-grid: the retry asks again.
                lost += 1;
                if !lost.is_multiple_of(7) {
                    v.handle(&d, t);
                }
            }
            t += 10.0;
        }
        let p = v.progress();
        assert!(v.complete(), "{p:?}");
        assert!(p.requests > p.blocks as u64, "losses needed retries: {p:?}");
        for (block, (x, y), h) in v.received() {
            let (lat, lon) = block.point(x, y);
            assert!((f64::from(h) - source.height_amsl(lat, lon).unwrap()).abs() <= 0.5);
        }
    }
}
