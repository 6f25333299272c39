//! Clear of a list (the mission, fence or rally points) on the vehicle, as
//! a [`Transaction`]: MISSION_CLEAR_ALL until the vehicle's MISSION_ACK.
//! ACCEPTED ends it and INVALID_SEQUENCE is ignored. Any other result may be
//! a stale answer to an earlier transfer, so the clear is sent again and
//! the refusal believed only when it keeps coming.

use super::transaction::{for_us, Action, Endpoints, Event, Retries, Timing, Transaction, MISSION};
use crate::link::error::{result_name, ProtocolError};
use crate::link::MavMessage;
use mavlink::dialects::ardupilotmega::{MavMissionResult, MavMissionType, MISSION_CLEAR_ALL_DATA};

/// MISSION_CLEAR_ALL until the vehicle ACKs.
#[derive(Debug, Clone)]
pub struct Clear {
    ep: Endpoints,
    /// Which list: mission, fence or rally points.
    mission_type: MavMissionType,
    retries: Retries,
    finished: bool,
}

impl Clear {
    /// The same transaction on the list of `mission_type` (fence or
    /// rally points; the mission by default).
    pub(crate) fn of_type(mut self, mission_type: MavMissionType) -> Self {
        self.mission_type = mission_type;
        self
    }

    /// A clear of the vehicle's mission.
    pub fn new(ep: Endpoints, timing: Timing) -> Self {
        Clear {
            ep,
            mission_type: MISSION,
            retries: Retries::new(timing),
            finished: false,
        }
    }

    fn msg(&self) -> MavMessage {
        MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            mission_type: self.mission_type,
        })
    }
}

impl Transaction for Clear {
    type Output = ();

    fn start(&mut self) -> Vec<Action<()>> {
        vec![
            Action::Send(self.msg()),
            Action::StartTimer(self.retries.timing.timeout),
        ]
    }

    fn on_message(&mut self, from: u8, msg: &MavMessage) -> Vec<Action<()>> {
        self.retries.hear(from, &self.ep);
        match msg {
            MavMessage::MISSION_ACK(m)
                if !self.finished
                    && for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                match m.mavtype {
                    MavMissionResult::MAV_MISSION_ACCEPTED => {
                        self.finished = true;
                        vec![Action::Done(Ok(()))]
                    }
                    MavMissionResult::MAV_MISSION_INVALID_SEQUENCE => Vec::new(),
                    // Possibly stale (see Download): believe it when it repeats.
                    result => match self.retries.next() {
                        None => {
                            self.finished = true;
                            vec![Action::Done(Err(ProtocolError::Rejected {
                                operation: "clear",
                                result,
                            }))]
                        }
                        Some(attempt) => vec![
                            Action::Send(self.msg()),
                            Action::StartTimer(self.retries.timing.timeout),
                            Action::Event(Event::Retry {
                                waiting_for: format!(
                                    "an answer other than {}",
                                    result_name(result)
                                ),
                                attempt,
                                of: self.retries.timing.retries,
                            }),
                        ],
                    },
                }
            }
            _ => Vec::new(),
        }
    }

    fn on_timeout(&mut self) -> Vec<Action<()>> {
        if self.finished {
            return Vec::new();
        }
        let waiting_for = "MISSION_ACK after MISSION_CLEAR_ALL".to_string();
        let Some(attempt) = self.retries.next_after_timeout() else {
            self.finished = true;
            return vec![self.retries.timeout(waiting_for)];
        };
        vec![
            Action::Send(self.msg()),
            Action::StartTimer(self.retries.timing.timeout),
            Action::Event(Event::Retry {
                waiting_for,
                attempt,
                of: self.retries.shown_limit(),
            }),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::gcs::transaction::tests::{done, sent, vehicle_ack, EP, T};

    #[test]
    fn clear_retries_then_reports_the_ack() {
        let mut c = Clear::new(EP, T);
        assert!(matches!(
            sent(&c.start())[0],
            MavMessage::MISSION_CLEAR_ALL(_)
        ));
        assert!(matches!(
            sent(&c.on_timeout())[0],
            MavMessage::MISSION_CLEAR_ALL(_)
        ));
        assert_eq!(
            done(&c.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED))),
            Some(Ok(()))
        );
        let mut c = Clear::new(EP, T);
        c.start();
        let denied = vehicle_ack(MavMissionResult::MAV_MISSION_DENIED);
        // Asked again while the refusal might be stale, believed when it repeats.
        for _ in 0..3 {
            let a = c.on_message(1, &denied);
            assert!(matches!(&sent(&a)[0], MavMessage::MISSION_CLEAR_ALL(_)));
        }
        let e = done(&c.on_message(1, &denied)).unwrap().unwrap_err();
        assert!(e.to_string().contains("MAV_MISSION_DENIED"));
    }
}
