//! MAVLink frames to and from bytes, for the transports that the mock runs on
//! its own sockets (to tell ground stations apart it needs every datagram's
//! sender and every TCP connection, which rust-mavlink's one-peer
//! connections hide). Always the ardupilotmega dialect, MAVLink 2 out, 1 or 2
//! in; with signing data, unsigned or badly signed frames are dropped here.

use super::signing::Signer;
use super::MavMessage;
use mavlink::{MAVLinkMessageRaw, MavHeader, MavlinkReader, MavlinkVersion};

/// Why a frame could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WireError {
    /// rust-mavlink refused to serialise the message.
    #[error("cannot encode {name}: {reason}")]
    Encode {
        /// The message name.
        name: &'static str,
        /// rust-mavlink's reason.
        reason: String,
    },
}

/// One MAVLink 2 frame, signed when a signer is given.
pub fn encode(
    header: MavHeader,
    msg: &MavMessage,
    signing: Option<&Signer>,
) -> Result<Vec<u8>, WireError> {
    if let Some(signer) = signing {
        return Ok(signer.sign(header, msg).raw_bytes().to_vec());
    }
    let mut out = Vec::with_capacity(64);
    mavlink::write_versioned_msg(&mut out, MavlinkVersion::V2, header, msg).map_err(|e| {
        WireError::Encode {
            name: mavlink::Message::message_name(msg),
            reason: e.to_string(),
        }
    })?;
    Ok(out)
}

/// The message in a raw frame the signer (if any) accepts; `None` for a
/// refused frame or one that does not parse (e.g. a MAV_CMD unknown to the
/// dialect).
pub fn accept(
    raw: &MAVLinkMessageRaw,
    signing: Option<&Signer>,
) -> Option<(MavHeader, MavMessage)> {
    if let Some(signer) = signing {
        signer.check(raw).ok()?;
    }
    let msg =
        <MavMessage as mavlink::Message>::parse(raw.version(), raw.message_id(), raw.payload())
            .ok()?;
    let header = MavHeader {
        system_id: raw.system_id(),
        component_id: raw.component_id(),
        sequence: raw.sequence(),
    };
    Some((header, msg))
}

/// Every valid frame in one datagram. Frames that fail the CRC, the
/// signature check or parsing are skipped; the rest of the datagram is
/// still read.
pub fn decode_datagram(buf: &[u8], signing: Option<&Signer>) -> Vec<(MavHeader, MavMessage)> {
    let mut reader = MavlinkReader::new(buf);
    let mut out = Vec::new();
    loop {
        match reader.read_any_raw_message::<MavMessage>() {
            Ok(raw) => out.extend(accept(&raw, signing)),
            Err(mavlink::error::MessageReadError::Parse(_)) => continue,
            Err(_) => break,
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::signing::{SignerState, SigningKey};
    use mavlink::dialects::ardupilotmega::MISSION_CLEAR_ALL_DATA;

    fn msg() -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            ..Default::default()
        })
    }
    const H: MavHeader = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 7,
    };

    #[test]
    fn two_frames_in_one_datagram_both_come_out() {
        let mut buf = encode(H, &msg(), None).unwrap();
        buf.extend(encode(H, &msg(), None).unwrap());
        let got = decode_datagram(&buf, None);
        assert_eq!(got.len(), 2);
        assert_eq!(got[0].0.system_id, 255);
        assert_eq!(got[0].1, msg());
    }

    #[test]
    fn signing_rejects_unsigned_wrong_key_and_replay() {
        let key = SigningKey([7u8; 32]);
        let new = |k: &SigningKey| Signer::new(k, 0, false, SignerState::default());
        let (sender, receiver, stranger) = (new(&key), new(&key), new(&SigningKey([8u8; 32])));
        let unsigned = encode(H, &msg(), None).unwrap();
        assert!(decode_datagram(&unsigned, Some(&receiver)).is_empty());
        let wrong = encode(H, &msg(), Some(&stranger)).unwrap();
        assert!(decode_datagram(&wrong, Some(&receiver)).is_empty());
        let signed = encode(H, &msg(), Some(&sender)).unwrap();
        assert_eq!(decode_datagram(&signed, Some(&receiver)).len(), 1);
        // The same frame again: its timestamp is not newer, so it is a replay.
        assert!(decode_datagram(&signed, Some(&receiver)).is_empty());
        let newer = encode(H, &msg(), Some(&sender)).unwrap();
        assert_eq!(decode_datagram(&newer, Some(&receiver)).len(), 1);
    }
}
