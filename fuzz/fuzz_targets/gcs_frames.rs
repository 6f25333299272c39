//! The ground station's receive path on raw bytes: whatever arrives is
//! decoded as MAVLink 1/2 frames (optionally with signing required) and fed
//! to an upload, download or clear, with a timer expiry after some frames.
#![no_main]

use dhole::link::wire::decode_datagram;
use dhole_fuzz::{run_gcs, split, Which};
use libfuzzer_sys::fuzz_target;
use dhole::link::signing::{Signer, SignerState, SigningKey};

fuzz_target!(|data: &[u8]| {
    let (opts, bytes) = split(data);
    let which = match opts % 3 {
        0 => Which::Upload(opts / 8),
        1 => Which::Download,
        _ => Which::Clear,
    };
    let signing = (opts & 0x80 != 0)
        .then(|| Signer::new(&SigningKey([7u8; 32]), 0, false, SignerState::default()));
    let frames = decode_datagram(bytes, signing.as_ref());
    // As the driver does: a system id that is no u8 is not the vehicle.
    let inputs = frames.into_iter().flat_map(|(h, m)| {
        let tick = (h.sequence % 4 == 3).then_some(None);
        let msg = u8::try_from(h.system_id).ok().map(|s| Some((s, m)));
        msg.into_iter().chain(tick)
    });
    run_gcs(which, inputs);
});
