//! The mock autopilot's receive path on raw bytes: decoded as MAVLink
//! frames (optionally signing-required, as `--require-signing`), each
//! delivered from a transport peer chosen by its system id, with clock
//! ticks in between, for either personality.
#![no_main]

use dhole::link::wire::decode_datagram;
use dhole_fuzz::{split, vehicle, vehicle_step};
use libfuzzer_sys::fuzz_target;
use dhole::link::signing::{Signer, SignerState, SigningKey};
use std::time::Duration;

fuzz_target!(|data: &[u8]| {
    let (opts, bytes) = split(data);
    let mut v = vehicle(opts & 1 != 0);
    let signing = (opts & 0x80 != 0)
        .then(|| Signer::new(&SigningKey([7u8; 32]), 0, false, SignerState::default()));
    let mut now = Duration::ZERO;
    for (h, m) in decode_datagram(bytes, signing.as_ref()) {
        // As the mock runner does: a system id that is no u8 reads as 0.
        let from = (u8::try_from(h.system_id).unwrap_or(0), h.component_id);
        let peer = h.system_id % 3;
        vehicle_step(&mut v, &mut now, peer, from, Some(&m), 0);
        if h.sequence % 4 == 3 {
            vehicle_step(
                &mut v,
                &mut now,
                peer,
                (0, 0),
                None,
                u16::from(h.sequence) * 40,
            );
        }
    }
});
