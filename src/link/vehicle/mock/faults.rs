//! The mock vehicle's seeded link faults: what [`Faults`] configures and the
//! one place the fault RNG is drawn. A probability of zero draws nothing, so
//! a fault-free vehicle never touches its RNG, and the same seed with the
//! same input gives the same losses, duplicates and delays.

use super::{Dest, MockVehicle, Outgoing};
use crate::link::MavMessage;
use rand::Rng;
use std::time::Duration;

/// Seeded link faults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Faults {
    /// Probability that any one message (in either direction) is lost.
    pub loss: f64,
    /// Probability that a sent message is sent twice.
    pub duplicate: f64,
    /// Each sent message is delayed by a uniform 0..=delay.
    pub delay: Duration,
}

impl Faults {
    /// No faults at all.
    pub(crate) const NONE: Faults = Faults {
        loss: 0.0,
        duplicate: 0.0,
        delay: Duration::ZERO,
    };
}

impl MockVehicle {
    /// One fault draw: true with probability `p` (clamped to 0..=1); no
    /// draw at all unless `p` is positive.
    fn chance(&mut self, p: f64) -> bool {
        p > 0.0 && self.rng.random_bool(p.clamp(0.0, 1.0))
    }

    /// The loss fault for one message, received or sent: true when it is
    /// lost, which counts it in [`MockStats::dropped`](super::MockStats).
    pub(super) fn lost(&mut self) -> bool {
        let lost = self.chance(self.cfg.faults.loss);
        if lost {
            self.stats.dropped += 1;
        }
        lost
    }

    /// Queue `msg` for `to` through the send faults: sent twice with
    /// probability `duplicate`, each copy then lost with `loss` or delayed
    /// by a uniform 0..=`delay`.
    pub(super) fn send(&mut self, out: &mut Vec<Outgoing>, to: Dest, msg: MavMessage) {
        let f = self.cfg.faults;
        let copies = if self.chance(f.duplicate) {
            self.stats.duplicated += 1;
            2
        } else {
            1
        };
        for _ in 0..copies {
            if self.lost() {
                continue;
            }
            let delay = if f.delay.is_zero() {
                Duration::ZERO
            } else {
                let ms = f.delay.as_millis() as u64;
                Duration::from_millis(self.rng.random_range(0..=ms))
            };
            out.push(Outgoing {
                to,
                msg: msg.clone(),
                delay,
            });
        }
    }
}
