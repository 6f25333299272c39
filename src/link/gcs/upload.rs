//! Upload of a list (the mission, fence or rally points) to the vehicle,
//! as a [`Transaction`]: MISSION_COUNT, then answer each
//! MISSION_REQUEST_INT or legacy MISSION_REQUEST (ArduPilot still sends
//! those) with MISSION_ITEM_INT, a repeated request again (our reply was
//! lost), until MISSION_ACK. A timeout re-sends COUNT (no request yet) or
//! the last item. ArduPilot's INVALID_SEQUENCE ACK is not terminal. Any
//! other non-ACCEPTED ACK ends the upload with its MAV_MISSION_RESULT name.
//!
//! Success is only the vehicle's ACCEPTED after every item went out at
//! least once. When every item went out but the verdict is lost or
//! ambiguous the upload ends [`Unconfirmed`](ProtocolError::Unconfirmed),
//! never in success; a vehicle that keeps requesting without accepting is
//! given up on ([`Runaway`](ProtocolError::Runaway)).

use super::transaction::{for_us, Action, Endpoints, Event, Retries, Timing, Transaction, MISSION};
use crate::link::error::ProtocolError;
use crate::link::MavMessage;
use mavlink::dialects::ardupilotmega::{
    MavMissionResult, MavMissionType, MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA,
};

/// What a successful upload reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Uploaded {
    /// Items sent, including ArduPilot's home.
    pub count: u16,
    /// The vehicle's opaque_id for the stored plan (0 = not reported).
    pub opaque_id: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum UpPhase {
    Counting,
    Sending,
    Finished,
}

/// Upload of a list of wire items (already numbered 0..n, home included).
#[derive(Debug, Clone)]
pub struct Upload {
    ep: Endpoints,
    /// Which list: mission, fence or rally points.
    mission_type: MavMissionType,
    items: Vec<MISSION_ITEM_INT_DATA>,
    retries: Retries,
    phase: UpPhase,
    last_sent: Option<u16>,
    /// Which items went out at least once, and how many.
    sent: Vec<bool>,
    sent_count: u16,
    alive_resets: u16,
    answered: u32,
}

impl Upload {
    /// The same transaction on the list of `mission_type` (fence or
    /// rally points; the mission by default).
    pub(crate) fn of_type(mut self, mission_type: MavMissionType) -> Self {
        self.mission_type = mission_type;
        self
    }

    /// An upload of `items` (seq must be 0..n; use [`crate::link::items::to_wire`]).
    pub fn new(ep: Endpoints, items: Vec<MISSION_ITEM_INT_DATA>, timing: Timing) -> Self {
        Upload {
            ep,
            mission_type: MISSION,
            sent: vec![false; items.len()],
            items,
            retries: Retries::new(timing),
            phase: UpPhase::Counting,
            last_sent: None,
            sent_count: 0,
            alive_resets: 0,
            answered: 0,
        }
    }

    fn count(&self) -> u16 {
        self.items.len() as u16
    }

    fn count_msg(&self) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: self.count(),
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            mission_type: self.mission_type,
            opaque_id: 0,
        })
    }

    fn item_msg(&self, seq: u16) -> Option<MavMessage> {
        self.items.get(usize::from(seq)).map(|it| {
            MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                seq,
                target_system: self.ep.target_system,
                target_component: self.ep.target_component,
                mission_type: self.mission_type,
                // As QGroundControl does: seq 0 is flagged current.
                current: u8::from(seq == 0),
                ..it.clone()
            })
        })
    }

    fn on_request(&mut self, seq: u16) -> Vec<Action<Uploaded>> {
        let Some(msg) = self.item_msg(seq) else {
            return vec![Action::Event(Event::Ignored(format!(
                "request for item {seq} of a {}-item mission",
                self.count()
            )))];
        };
        // Requests reset the retry count, so a vehicle that asks forever
        // would keep us forever: cap the items answered per upload.
        self.answered += 1;
        let cap =
            (u32::from(self.count()) + 1) * (u32::from(self.retries.timing.retries) + 1) * 4 + 64;
        if self.answered > cap {
            self.phase = UpPhase::Finished;
            return vec![Action::Done(Err(ProtocolError::Runaway {
                requests: self.answered - 1,
                count: self.count(),
            }))];
        }
        self.phase = UpPhase::Sending;
        self.last_sent = Some(seq);
        self.retries.progress();
        let mut out = vec![
            Action::Send(msg),
            Action::StartTimer(self.retries.timing.timeout),
        ];
        if let Some(flag) = self.sent.get_mut(usize::from(seq)).filter(|f| !**f) {
            *flag = true;
            self.sent_count += 1;
            out.push(Action::Event(Event::Progress {
                done: self.sent_count,
                total: self.count(),
            }));
        }
        out
    }
}

impl Transaction for Upload {
    type Output = Uploaded;

    fn start(&mut self) -> Vec<Action<Uploaded>> {
        vec![
            Action::Send(self.count_msg()),
            Action::StartTimer(self.retries.timing.timeout),
            Action::Event(Event::Progress {
                done: 0,
                total: self.count(),
            }),
        ]
    }

    #[allow(deprecated)] // ArduPilot still requests with MISSION_REQUEST
    fn on_message(&mut self, from: u8, msg: &MavMessage) -> Vec<Action<Uploaded>> {
        self.retries.hear(from, &self.ep);
        if self.phase == UpPhase::Finished {
            return Vec::new();
        }
        match msg {
            MavMessage::MISSION_REQUEST_INT(m)
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                self.on_request(m.seq)
            }
            MavMessage::MISSION_REQUEST(m)
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                self.on_request(m.seq)
            }
            MavMessage::MISSION_ACK(m)
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                use MavMissionResult::*;
                match m.mavtype {
                    MAV_MISSION_ACCEPTED => {
                        // An ACCEPTED before the last item went out belongs to
                        // some earlier transfer; only the vehicle's verdict on
                        // ours ends the upload.
                        if self.count() == 0 || self.sent_count == self.count() {
                            self.phase = UpPhase::Finished;
                            vec![Action::Done(Ok(Uploaded {
                                count: self.count(),
                                opaque_id: m.opaque_id,
                            }))]
                        } else {
                            vec![Action::Event(Event::Ignored(format!(
                                "MISSION_ACK ACCEPTED after only {} of {} items",
                                self.sent_count,
                                self.count()
                            )))]
                        }
                    }
                    MAV_MISSION_INVALID_SEQUENCE => {
                        // ArduPilot's answer to an item it already has: it
                        // is alive and will re-request (after ~1 s) what it
                        // wants. Do not give up on it while it answers, up
                        // to a bound, so a short --timeout-ms cannot outrun
                        // its re-request timer.
                        if self.alive_resets < u16::from(self.retries.timing.retries) * 4 {
                            self.alive_resets += 1;
                            self.retries.progress();
                        }
                        vec![Action::Event(Event::InvalidSequence)]
                    }
                    // After the last item went out, ERROR is what ArduPilot
                    // says to an item once its upload is over (a repeated
                    // or duplicated last item): the verdict is ambiguous.
                    MAV_MISSION_ERROR if self.sent_count == self.count() => {
                        self.phase = UpPhase::Finished;
                        vec![Action::Done(Err(ProtocolError::Unconfirmed {
                            detail: "after the last item it answered MAV_MISSION_ERROR, which is \
                                     ArduPilot's reply to an item once its upload is over \
                                     (probably complete, its ACK lost)"
                                .to_string(),
                        }))]
                    }
                    result => {
                        self.phase = UpPhase::Finished;
                        vec![Action::Done(Err(ProtocolError::Rejected {
                            operation: "upload",
                            result,
                        }))]
                    }
                }
            }
            _ => Vec::new(),
        }
    }

    fn on_timeout(&mut self) -> Vec<Action<Uploaded>> {
        if self.phase == UpPhase::Finished {
            return Vec::new();
        }
        // Once every item has gone out, only the ACK is missing: re-send the
        // final item (vehicles re-ACK a repeated last item), not whichever
        // item a late duplicate request asked for last.
        let last_sent = if self.sent_count == self.count() && self.count() > 0 {
            Some(self.count() - 1)
        } else {
            self.last_sent
        };
        let waiting_for = match (self.phase, last_sent) {
            (UpPhase::Sending, Some(s)) if s + 1 == self.count() => {
                format!("MISSION_ACK after item {s}")
            }
            (UpPhase::Sending, Some(s)) => format!("MISSION_REQUEST for item {}", s + 1),
            _ => "MISSION_REQUEST after MISSION_COUNT".to_string(),
        };
        let all_sent = self.sent_count == self.count() && self.count() > 0;
        let Some(attempt) = self.retries.next_after_timeout() else {
            self.phase = UpPhase::Finished;
            if all_sent {
                return vec![Action::Done(Err(ProtocolError::Unconfirmed {
                    detail: format!(
                        "no MISSION_ACK after the last item in {} attempts of {} ms",
                        self.retries.attempts(),
                        self.retries.timing.timeout.as_millis()
                    ),
                }))];
            }
            return vec![self.retries.timeout(waiting_for)];
        };
        let resend = match (self.phase, last_sent) {
            (UpPhase::Sending, Some(s)) => self.item_msg(s),
            _ => Some(self.count_msg()),
        };
        let mut out: Vec<Action<Uploaded>> = resend.into_iter().map(Action::Send).collect();
        out.push(Action::StartTimer(self.retries.timing.timeout));
        out.push(Action::Event(Event::Retry {
            waiting_for,
            attempt,
            of: self.retries.shown_limit(),
        }));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::gcs::transaction::tests::{done, items, sent, vehicle_ack, EP, T};
    use crate::link::gcs::transaction::ALIVE_RETRY_FACTOR;
    #[allow(deprecated)]
    use mavlink::dialects::ardupilotmega::MISSION_REQUEST_DATA;
    use mavlink::dialects::ardupilotmega::MISSION_REQUEST_INT_DATA;

    fn req_int(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: 255,
            target_component: 190,
            mission_type: MISSION,
        })
    }

    #[allow(deprecated)]
    fn req_legacy(seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST(MISSION_REQUEST_DATA {
            seq,
            target_system: 255,
            target_component: 190,
            mission_type: MISSION,
        })
    }

    fn sent_item_seq<T>(actions: &[Action<T>]) -> Option<u16> {
        sent(actions).iter().find_map(|m| match m {
            MavMessage::MISSION_ITEM_INT(i) => Some(i.seq),
            _ => None,
        })
    }

    #[test]
    fn uploads_answering_request_int_and_legacy_request_with_item_int() {
        let mut up = Upload::new(EP, items(3), T);
        let a = up.start();
        assert!(
            matches!(&sent(&a)[0], MavMessage::MISSION_COUNT(c) if c.count == 3 && c.target_system == 1)
        );
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(0))), Some(0));
        assert_eq!(sent_item_seq(&up.on_message(1, &req_legacy(1))), Some(1));
        let a = up.on_message(1, &req_int(2));
        assert!(
            matches!(&sent(&a)[0], MavMessage::MISSION_ITEM_INT(i) if i.seq == 2 && i.z == 12.0 && i.target_system == 1)
        );
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert_eq!(
            done(&a),
            Some(Ok(Uploaded {
                count: 3,
                opaque_id: 77
            }))
        );
        // Anything after the end is ignored.
        assert!(up.on_message(1, &req_int(0)).is_empty());
        assert!(up.on_timeout().is_empty());
    }

    #[test]
    fn resends_count_until_the_retries_run_out() {
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        for attempt in 1..=3 {
            let a = up.on_timeout();
            assert!(
                matches!(&sent(&a)[0], MavMessage::MISSION_COUNT(_)),
                "attempt {attempt}"
            );
            assert!(a.iter().any(|x| matches!(x, Action::Event(Event::Retry { attempt: n, of: 3, .. }) if *n == attempt)));
        }
        let a = up.on_timeout();
        match done(&a) {
            Some(Err(e @ ProtocolError::Timeout { attempts: 4, .. })) => {
                assert!(
                    e.to_string()
                        .contains("MISSION_REQUEST after MISSION_COUNT"),
                    "{e}"
                )
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn answers_a_repeated_request_again_and_resends_the_last_item_on_timeout() {
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(0))), Some(0));
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(0))), Some(0));
        assert_eq!(sent_item_seq(&up.on_timeout()), Some(0));
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(1))), Some(1));
        // The ACK is lost: the last item goes again, then the late ACK ends it.
        assert_eq!(sent_item_seq(&up.on_timeout()), Some(1));
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(matches!(done(&a), Some(Ok(_))));
    }

    #[test]
    fn a_late_duplicate_request_does_not_hide_the_missing_ack() {
        let mut up = Upload::new(EP, items(3), T);
        up.start();
        for seq in [0, 1, 2, 1] {
            up.on_message(1, &req_int(seq));
        }
        // The ACK was lost; the re-send must be the last item, which the
        // vehicle answers with its ACK again.
        let a = up.on_timeout();
        assert_eq!(sent_item_seq(&a), Some(2));
        assert!(a.iter().any(|x| matches!(x, Action::Event(Event::Retry { waiting_for, .. }) if waiting_for.contains("MISSION_ACK"))));
    }

    #[test]
    fn a_lost_final_ack_is_unconfirmed_not_rejected() {
        // ArduPilot: the repeated last item gets MAV_MISSION_ERROR.
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        up.on_message(1, &req_int(0));
        up.on_message(1, &req_int(1));
        assert_eq!(sent_item_seq(&up.on_timeout()), Some(1));
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ERROR));
        assert!(
            matches!(done(&a), Some(Err(ProtocolError::Unconfirmed { .. }))),
            "{a:?}"
        );
        // ERROR before the last item went out is a real rejection.
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        up.on_message(1, &req_int(0));
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ERROR));
        assert!(
            matches!(done(&a), Some(Err(ProtocolError::Rejected { .. }))),
            "{a:?}"
        );
        // Silence after the last item: unconfirmed too.
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        up.on_message(1, &req_int(0));
        up.on_message(1, &req_int(1));
        let mut end = None;
        for _ in 0..10 {
            if let Some(r) = done(&up.on_timeout()) {
                end = Some(r);
                break;
            }
        }
        assert!(
            matches!(end, Some(Err(ProtocolError::Unconfirmed { .. }))),
            "{end:?}"
        );
    }

    #[test]
    fn a_vehicle_that_never_stops_asking_is_given_up_on() {
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        let mut end = None;
        for i in 0..10_000 {
            if let Some(r) = done(&up.on_message(1, &req_int(i % 2))) {
                end = Some(r);
                break;
            }
        }
        let e = end.expect("gave up").unwrap_err();
        assert!(matches!(e, ProtocolError::Runaway { count: 2, .. }), "{e}");
    }

    #[test]
    fn survives_invalid_sequence_and_reordered_requests() {
        let mut up = Upload::new(EP, items(3), T);
        up.start();
        up.on_message(1, &req_int(0));
        let a = up.on_message(
            1,
            &vehicle_ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE),
        );
        assert_eq!(a, vec![Action::Event(Event::InvalidSequence)]);
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(2))), Some(2));
        assert_eq!(sent_item_seq(&up.on_message(1, &req_int(1))), Some(1));
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(matches!(done(&a), Some(Ok(_))));
    }

    #[test]
    fn invalid_sequence_keeps_a_slow_re_requesting_vehicle_alive_within_a_bound() {
        let mut up = Upload::new(EP, items(3), T);
        up.start();
        up.on_message(1, &req_int(0));
        let inv = vehicle_ack(MavMissionResult::MAV_MISSION_INVALID_SEQUENCE);
        // Each timeout re-sends item 0, the vehicle answers INVALID_SEQUENCE:
        // far more timeouts than `retries` without failing...
        for _ in 0..3 * 4 {
            assert!(done(&up.on_timeout()).is_none());
            up.on_message(1, &inv);
        }
        // ...until the bound is used up; then the retries run out as on
        // any link the vehicle is heard on.
        for _ in 0..3 * usize::from(ALIVE_RETRY_FACTOR) {
            assert!(done(&up.on_timeout()).is_none());
            up.on_message(1, &inv);
        }
        assert!(matches!(
            done(&up.on_timeout()),
            Some(Err(ProtocolError::Timeout { .. }))
        ));
    }

    #[test]
    fn an_error_ack_ends_the_upload_with_its_name() {
        let mut up = Upload::new(EP, items(3), T);
        up.start();
        up.on_message(1, &req_int(0));
        let a = up.on_message(
            1,
            &vehicle_ack(MavMissionResult::MAV_MISSION_INVALID_PARAM5_X),
        );
        let e = done(&a).unwrap().unwrap_err();
        assert!(
            e.to_string().contains("MAV_MISSION_INVALID_PARAM5_X"),
            "{e}"
        );
        assert!(e.to_string().contains("latitude"), "{e}");
    }

    #[test]
    fn an_early_accepted_ack_and_strangers_are_ignored() {
        let mut up = Upload::new(EP, items(2), T);
        up.start();
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(done(&a).is_none());
        // Another system, and a request addressed to another GCS.
        assert!(up.on_message(2, &req_int(0)).is_empty());
        let other = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 0,
            target_system: 254,
            target_component: 190,
            mission_type: MISSION,
        });
        assert!(up.on_message(1, &other).is_empty());
        // A request for a fence item is not ours either.
        let fence = MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq: 0,
            target_system: 255,
            target_component: 190,
            mission_type: MavMissionType::MAV_MISSION_TYPE_FENCE,
        });
        assert!(up.on_message(1, &fence).is_empty());
        let a = up.on_message(1, &req_int(7));
        assert!(matches!(a[0], Action::Event(Event::Ignored(_))));
    }

    #[test]
    fn empty_upload_is_done_by_the_first_accept() {
        let mut up = Upload::new(EP, Vec::new(), T);
        up.start();
        let a = up.on_message(1, &vehicle_ack(MavMissionResult::MAV_MISSION_ACCEPTED));
        assert!(matches!(done(&a), Some(Ok(Uploaded { count: 0, .. }))));
    }
}
