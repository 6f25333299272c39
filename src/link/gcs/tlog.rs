//! MAVLink telemetry logs (.tlog) as QGroundControl, Mission Planner and
//! MAVProxy write them: a sequence of records, each an 8-byte big-endian
//! UNIX timestamp in microseconds (when the ground station received it)
//! followed by one whole MAVLink v1 (0xFE) or v2 (0xFD) frame.
//!
//! [`read_tlog`] is pure: it reads any [`Read`], keeps the vehicle's
//! GLOBAL_POSITION_INT, HEARTBEAT and EXTENDED_SYS_STATE, and counts the
//! frames it cannot use (a bad checksum, a message the ardupilotmega
//! dialect does not know). A record that does not start with a frame
//! marker, or that the file ends inside, is an error naming its byte
//! offset: past that point the file cannot be framed again with certainty.

use crate::track::Sample;
use mavlink::dialects::ardupilotmega::{MavMessage, MavModeFlag, MavType};
use mavlink::{calculate_crc, MavlinkVersion, Message};
use std::io::Read;

/// Largest .tlog read, bytes (512 MiB: a day of 5 Hz position telemetry
/// with the usual streams is far below it). A larger file is refused
/// before it is parsed.
pub(crate) const MAX_TLOG_BYTES: u64 = 512 * 1024 * 1024;

/// What is wrong with a .tlog.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TlogError {
    /// The reader failed.
    #[error("cannot read: {0}")]
    Read(#[from] std::io::Error),
    /// Over [`MAX_TLOG_BYTES`].
    #[error("larger than {limit} bytes; a .tlog this large is refused")]
    TooLarge {
        /// The limit, bytes.
        limit: u64,
    },
    /// The file ends inside a record.
    #[error(
        "byte {offset}: the file ends inside a record ({what}: {needed} bytes needed, {have} left)"
    )]
    Truncated {
        /// Offset of the record's first byte.
        offset: u64,
        /// The part that is cut off.
        what: &'static str,
        /// Bytes the record needs from `offset`.
        needed: usize,
        /// Bytes left from `offset`.
        have: usize,
    },
    /// The byte after a record's timestamp is not a MAVLink frame marker.
    #[error("byte {offset}: {byte:#04x} where a MAVLink frame marker (0xfe or 0xfd) should follow the record's timestamp; not a .tlog, or garbled here")]
    Garbled {
        /// Offset of the bad byte.
        offset: u64,
        /// The byte found.
        byte: u8,
    },
    /// No record at all.
    #[error("empty: no records")]
    Empty,
}

/// One GLOBAL_POSITION_INT from the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position {
    /// Ground station receive time, microseconds since the UNIX epoch.
    pub log_time_us: u64,
    /// Vehicle boot time, milliseconds.
    pub time_boot_ms: u32,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude above mean sea level, metres.
    pub alt_amsl_m: f64,
    /// Altitude above home, metres.
    pub(crate) relative_alt_m: f64,
}

/// One HEARTBEAT from the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Heartbeat {
    /// Ground station receive time, microseconds since the UNIX epoch.
    pub log_time_us: u64,
    /// MAV_MODE_FLAG_SAFETY_ARMED is set.
    pub armed: bool,
    /// The autopilot's own mode number (ArduCopter: 3 AUTO, 9 LAND).
    pub custom_mode: u32,
}

/// What a .tlog holds of the vehicle's flight.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tlog {
    /// The vehicle: system and component of the first HEARTBEAT that is
    /// neither a ground station nor an autopilot-less component.
    pub vehicle: Option<(u8, u8)>,
    /// Its GLOBAL_POSITION_INT with a position (ArduPilot sends zeros
    /// before its first fix; those are left out), in log order.
    pub positions: Vec<Position>,
    /// Its HEARTBEATs, in log order.
    pub(crate) heartbeats: Vec<Heartbeat>,
    /// Its EXTENDED_SYS_STATE.landed_state values (MAV_LANDED_STATE:
    /// 1 on ground, 2 in air, 3 taking off, 4 landing), with log times.
    pub(crate) landed_states: Vec<(u64, u8)>,
    /// Records read.
    pub records: usize,
    /// Frames skipped: bad checksum or a message the dialect does not know.
    pub skipped: usize,
}

/// Read a whole .tlog (at most [`MAX_TLOG_BYTES`]).
pub fn read_tlog(reader: impl Read) -> Result<Tlog, TlogError> {
    let mut bytes = Vec::new();
    reader.take(MAX_TLOG_BYTES + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > MAX_TLOG_BYTES {
        return Err(TlogError::TooLarge {
            limit: MAX_TLOG_BYTES,
        });
    }
    parse(&bytes)
}

/// A parsed frame with its sender.
struct Frame {
    log_time_us: u64,
    system: u8,
    component: u8,
    message: MavMessage,
}

fn parse(bytes: &[u8]) -> Result<Tlog, TlogError> {
    let mut frames = Vec::new();
    let mut log = Tlog::default();
    let mut at = 0usize;
    while at < bytes.len() {
        let rest = &bytes[at..];
        let truncated = |what, needed| TlogError::Truncated {
            offset: at as u64,
            what,
            needed,
            have: rest.len(),
        };
        if rest.len() < 10 {
            return Err(truncated("timestamp and frame header", 10));
        }
        let mut stamp = [0u8; 8];
        stamp.copy_from_slice(&rest[..8]);
        let log_time_us = u64::from_be_bytes(stamp);
        let frame = &rest[8..];
        let len = usize::from(frame[1]);
        // Frame layouts: v1 = STX len seq sys comp msgid payload crc(2);
        // v2 = STX len incompat compat seq sys comp msgid(3) payload crc(2)
        // [signature(13) when incompat bit 0 is set].
        let (version, size) = match frame[0] {
            0xFE => (MavlinkVersion::V1, 6 + len + 2),
            0xFD => {
                let signed = frame[2] & 0x01 != 0;
                (
                    MavlinkVersion::V2,
                    10 + len + 2 + if signed { 13 } else { 0 },
                )
            }
            byte => {
                return Err(TlogError::Garbled {
                    offset: at as u64 + 8,
                    byte,
                })
            }
        };
        if frame.len() < size {
            return Err(truncated("MAVLink frame", 8 + size));
        }
        let frame = &frame[..size];
        log.records += 1;
        at += 8 + size;
        match decode(version, frame) {
            Some((system, component, message)) => frames.push(Frame {
                log_time_us,
                system,
                component,
                message,
            }),
            None => log.skipped += 1,
        }
    }
    if log.records == 0 {
        return Err(TlogError::Empty);
    }
    log.vehicle = frames.iter().find_map(|f| match &f.message {
        MavMessage::HEARTBEAT(h)
            if h.mavtype != MavType::MAV_TYPE_GCS
                && h.autopilot
                    != mavlink::dialects::ardupilotmega::MavAutopilot::MAV_AUTOPILOT_INVALID =>
        {
            Some((f.system, f.component))
        }
        _ => None,
    });
    let Some((system, component)) = log.vehicle else {
        return Ok(log);
    };
    for f in frames.iter().filter(|f| f.system == system) {
        match &f.message {
            MavMessage::GLOBAL_POSITION_INT(p) if p.lat != 0 || p.lon != 0 => {
                log.positions.push(Position {
                    log_time_us: f.log_time_us,
                    time_boot_ms: p.time_boot_ms,
                    lat_deg: f64::from(p.lat) * 1e-7,
                    lon_deg: f64::from(p.lon) * 1e-7,
                    alt_amsl_m: f64::from(p.alt) * 1e-3,
                    relative_alt_m: f64::from(p.relative_alt) * 1e-3,
                })
            }
            MavMessage::HEARTBEAT(h) if f.component == component => {
                log.heartbeats.push(Heartbeat {
                    log_time_us: f.log_time_us,
                    armed: h
                        .base_mode
                        .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
                    custom_mode: h.custom_mode,
                })
            }
            MavMessage::EXTENDED_SYS_STATE(s) => log
                .landed_states
                .push((f.log_time_us, s.landed_state as u8)),
            _ => {}
        }
    }
    Ok(log)
}

/// The sender and message of one whole frame, or None when its checksum
/// fails or the dialect does not know it.
fn decode(version: MavlinkVersion, frame: &[u8]) -> Option<(u8, u8, MavMessage)> {
    let len = usize::from(frame[1]);
    let (system, component, id, payload_at) = match version {
        MavlinkVersion::V1 => (frame[3], frame[4], u32::from(frame[5]), 6),
        MavlinkVersion::V2 => (
            frame[5],
            frame[6],
            u32::from_le_bytes([frame[7], frame[8], frame[9], 0]),
            10,
        ),
    };
    let crc_at = payload_at + len;
    let crc = u16::from_le_bytes([frame[crc_at], frame[crc_at + 1]]);
    if crc != calculate_crc(&frame[1..crc_at], MavMessage::extra_crc(id)) {
        return None;
    }
    let message = MavMessage::parse(version, id, &frame[payload_at..crc_at]).ok()?;
    Some((system, component, message))
}

impl Tlog {
    /// The vehicle's positions as track samples, on the vehicle's own
    /// clock (boot time: a simulator's speed-up does not stretch it),
    /// each with the armed state of the last HEARTBEAT logged before it
    /// (false before the first).
    pub fn samples(&self) -> Vec<Sample> {
        let mut beat = 0;
        let mut armed = false;
        self.positions
            .iter()
            .map(|p| {
                while beat < self.heartbeats.len()
                    && self.heartbeats[beat].log_time_us <= p.log_time_us
                {
                    armed = self.heartbeats[beat].armed;
                    beat += 1;
                }
                Sample {
                    t_s: f64::from(p.time_boot_ms) * 1e-3,
                    lat_deg: p.lat_deg,
                    lon_deg: p.lon_deg,
                    alt_amsl_m: p.alt_amsl_m,
                    relative_alt_m: p.relative_alt_m,
                    armed,
                }
            })
            .collect()
    }

    /// Whether the last HEARTBEAT says disarmed (None without any).
    pub fn ends_disarmed(&self) -> Option<bool> {
        self.heartbeats.last().map(|h| !h.armed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mavlink::dialects::ardupilotmega as ap;
    use mavlink::MavHeader;

    fn record(out: &mut Vec<u8>, t_us: u64, version: MavlinkVersion, sys: u8, msg: &MavMessage) {
        out.extend_from_slice(&t_us.to_be_bytes());
        let header = MavHeader {
            system_id: u32::from(sys),
            component_id: 1,
            sequence: 0,
        };
        mavlink::write_versioned_msg(out, version, header, msg).expect("write to a Vec");
    }

    fn heartbeat(mavtype: ap::MavType, armed: bool) -> MavMessage {
        MavMessage::HEARTBEAT(ap::HEARTBEAT_DATA {
            custom_mode: 3,
            mavtype,
            autopilot: ap::MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
            base_mode: if armed {
                ap::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
            } else {
                ap::MavModeFlag::empty()
            },
            system_status: ap::MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        })
    }

    fn position(t_ms: u32, lat: i32, alt_mm: i32) -> MavMessage {
        MavMessage::GLOBAL_POSITION_INT(ap::GLOBAL_POSITION_INT_DATA {
            time_boot_ms: t_ms,
            lat,
            lon: if lat == 0 { 0 } else { 1_491_652_370 },
            alt: alt_mm,
            relative_alt: alt_mm - 584_000,
            vx: 0,
            vy: 0,
            vz: 0,
            hdg: 0,
        })
    }

    fn sample_log() -> Vec<u8> {
        let mut b = Vec::new();
        let gcs = MavMessage::HEARTBEAT(ap::HEARTBEAT_DATA {
            autopilot: ap::MavAutopilot::MAV_AUTOPILOT_INVALID,
            ..match heartbeat(ap::MavType::MAV_TYPE_GCS, false) {
                MavMessage::HEARTBEAT(h) => h,
                _ => unreachable!(),
            }
        });
        record(&mut b, 1, MavlinkVersion::V2, 255, &gcs);
        record(
            &mut b,
            2,
            MavlinkVersion::V2,
            1,
            &heartbeat(ap::MavType::MAV_TYPE_QUADROTOR, false),
        );
        record(&mut b, 3, MavlinkVersion::V1, 1, &position(1000, 0, 0));
        record(
            &mut b,
            4,
            MavlinkVersion::V1,
            1,
            &position(1200, -353_632_620, 584_000),
        );
        record(
            &mut b,
            5,
            MavlinkVersion::V2,
            1,
            &heartbeat(ap::MavType::MAV_TYPE_QUADROTOR, true),
        );
        record(
            &mut b,
            6,
            MavlinkVersion::V2,
            1,
            &position(1400, -353_632_620, 590_500),
        );
        // Another system's position is not the vehicle's.
        record(&mut b, 7, MavlinkVersion::V2, 2, &position(1500, 0, 1));
        b
    }

    #[test]
    fn reads_v1_and_v2_records_of_the_vehicle() {
        let log = read_tlog(&sample_log()[..]).expect("valid log");
        assert_eq!(log.vehicle, Some((1, 1)));
        assert_eq!(log.records, 7);
        assert_eq!(log.skipped, 0);
        assert_eq!(
            log.positions.len(),
            2,
            "the zero fix and system 2 are left out"
        );
        let s = log.samples();
        assert!(!s[0].armed && s[1].armed);
        assert!((s[1].alt_amsl_m - 590.5).abs() < 1e-9);
        assert!((s[1].relative_alt_m - 6.5).abs() < 1e-9);
        assert!((s[1].t_s - 1.4).abs() < 1e-9);
        assert!((s[0].lat_deg + 35.363262).abs() < 1e-9);
        assert_eq!(log.ends_disarmed(), Some(false));
    }

    #[test]
    fn a_bad_checksum_is_skipped_and_counted() {
        let mut b = sample_log();
        // The last payload byte of the fourth record (a v1 position).
        let mut at = 0;
        for _ in 0..4 {
            let len = usize::from(b[at + 9]);
            at += 8 + if b[at + 8] == 0xFE { 8 + len } else { 12 + len };
        }
        b[at - 3] ^= 0xFF;
        let log = read_tlog(&b[..]).expect("still framed");
        assert_eq!(log.skipped, 1);
        assert_eq!(log.positions.len(), 1);
    }

    #[test]
    fn a_cut_file_names_the_record_offset() {
        let b = sample_log();
        let cut = &b[..b.len() - 5];
        let err = read_tlog(cut).expect_err("truncated");
        let text = err.to_string();
        match err {
            TlogError::Truncated { offset, .. } => {
                assert!(offset > 0 && (offset as usize) < cut.len(), "{text}");
            }
            other => panic!("{other:?}"),
        }
        assert!(text.starts_with("byte "), "{text}");
    }

    #[test]
    fn a_file_that_is_not_a_tlog_is_garbled_at_byte_8() {
        let err = read_tlog(&b"this is plain text, not telemetry"[..]).expect_err("garbled");
        assert!(
            matches!(
                err,
                TlogError::Garbled {
                    offset: 8,
                    byte: b'p'
                }
            ),
            "{err}"
        );
        assert!(matches!(read_tlog(&b""[..]), Err(TlogError::Empty)));
    }
}
