//! The thin tokio driver of the terrain server: feeds a
//! [`TerrainServer`] the vehicle's messages from a [`Session`] and sends
//! what it answers when it is due. All protocol decisions stay in the
//! state machine.

use super::driver::{DriverError, Session};
use super::terrain::{TerrainServer, TerrainStats};
use crate::apterrain::HeightSource;
use crate::link::MavMessage;
use std::time::Duration;
use tokio::time::Instant;

/// When to stop serving.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServeUntil {
    /// Stop once nothing new has been asked or sent for this long (ArduPilot
    /// asks again every two seconds while it lacks anything, so a few
    /// seconds of quiet mean it has all it wants). `None`: serve until
    /// the link closes.
    pub idle: Option<Duration>,
}

/// What happened while serving, for the caller to show.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TerrainEvent {
    /// A TERRAIN_REQUEST: block corner (1e-7 degrees), spacing (m), sub-grids asked for.
    Request {
        /// Corner latitude, 1e-7 degrees.
        lat: i32,
        /// Corner longitude, 1e-7 degrees.
        lon: i32,
        /// Grid spacing, metres.
        spacing: u16,
        /// Sub-grids wanted.
        subgrids: u32,
    },
}

/// How often the EXTRA3 stream is asked for again while serving (a vehicle
/// that rebooted, or a link another program reset, has forgotten it).
pub(crate) const STREAM_REFRESH: Duration = Duration::from_secs(10);

/// Serve terrain to the session's vehicle until `until` says stop (or the
/// link closes, which is an error only when serving was to go on). First,
/// and every [`STREAM_REFRESH`], the vehicle is asked for the stream that
/// carries its terrain requests ([`super::terrain::extra3_request`]).
pub async fn serve_terrain<S: HeightSource>(
    session: &mut Session,
    server: &mut TerrainServer<S>,
    until: ServeUntil,
    on_event: &mut (dyn FnMut(&TerrainEvent) + Send),
) -> Result<TerrainStats, DriverError> {
    let info = session.vehicle();
    let vehicle = info.system;
    let stream = super::terrain::extra3_request(info.system, info.component);
    let start = Instant::now();
    let mut last_activity = Instant::now();
    let mut stream_due = Instant::now();
    loop {
        if Instant::now() >= stream_due {
            session.send(&stream).await?;
            stream_due = Instant::now() + STREAM_REFRESH;
        }
        let now_ms = start.elapsed().as_secs_f64() * 1000.0;
        while let Some(msg) = server.poll(now_ms) {
            session.send(&msg).await?;
            last_activity = Instant::now();
        }
        let due = server
            .next_due()
            .map(|ms| start + Duration::from_secs_f64(ms.max(0.0) / 1000.0));
        let idle_end = until.idle.map(|d| last_activity + d);
        let wake = [due, idle_end, Some(stream_due)]
            .into_iter()
            .flatten()
            .min();
        tokio::select! {
            got = session.recv() => {
                let (sys, msg) = got?;
                if sys != vehicle {
                    continue;
                }
                if let MavMessage::TERRAIN_REQUEST(r) = &msg {
                    on_event(&TerrainEvent::Request {
                        lat: r.lat,
                        lon: r.lon,
                        spacing: r.grid_spacing,
                        subgrids: (r.mask & crate::apterrain::FULL_MASK).count_ones(),
                    });
                }
                if server.handle(&msg) {
                    last_activity = Instant::now();
                }
            }
            _ = tokio::time::sleep_until(wake.unwrap_or_else(Instant::now)), if wake.is_some() => {
                if !server.busy() && idle_end.is_some_and(|t| Instant::now() >= t) {
                    return Ok(server.stats());
                }
            }
        }
    }
}
