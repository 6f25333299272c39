//! Download of a list (the mission, fence or rally points) from the
//! vehicle, as a [`Transaction`]: MISSION_REQUEST_LIST, MISSION_COUNT,
//! MISSION_REQUEST_INT per item in order, final MISSION_ACK from us.
//!
//! Items are taken strictly in seq order: a duplicate or an overtaking item
//! is ignored and the timer asks again. The legacy float MISSION_ITEM is
//! taken too, in MISSION_ITEM_INT form. An error ACK may be a stale answer
//! to an earlier transfer, so it ends the download only when it keeps
//! coming.

use super::transaction::{for_us, Action, Endpoints, Event, Retries, Timing, Transaction, MISSION};
use crate::link::error::{result_name, ProtocolError};
use crate::link::MavMessage;
use mavlink::dialects::ardupilotmega::{
    MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_ITEM_INT_DATA,
    MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
};

/// A download may take in all this many answer timeouts ...
pub(crate) const DEADLINE_BASE_TIMEOUTS: u32 = 40;
/// ... plus this many per item the vehicle announced: with MAVLink's
/// 1.5 s timeout, 60 s plus 3 s per item. Each item is still bounded by
/// the retries; this bounds a vehicle that answers just slowly enough to
/// keep them from running out.
pub(crate) const DEADLINE_TIMEOUTS_PER_ITEM: u32 = 2;

/// Our MISSION_ACK to the vehicle.
fn ack(ep: &Endpoints, result: MavMissionResult, mission_type: MavMissionType) -> MavMessage {
    MavMessage::MISSION_ACK(MISSION_ACK_DATA {
        target_system: ep.target_system,
        target_component: ep.target_component,
        mavtype: result,
        mission_type,
        opaque_id: 0,
    })
}

/// What a download yields.
#[derive(Debug, Clone, PartialEq)]
pub struct Downloaded {
    /// The items in seq order (home included on ArduPilot).
    pub items: Vec<MISSION_ITEM_INT_DATA>,
    /// The vehicle's opaque_id from MISSION_COUNT (0 = not reported).
    pub opaque_id: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DownPhase {
    Listing,
    Receiving { count: u16 },
    Finished,
}

/// Download of the vehicle's mission.
#[derive(Debug, Clone)]
pub struct Download {
    ep: Endpoints,
    /// Which list: mission, fence or rally points.
    mission_type: MavMissionType,
    retries: Retries,
    phase: DownPhase,
    items: Vec<MISSION_ITEM_INT_DATA>,
    opaque_id: u32,
}

impl Download {
    /// The same transaction on the list of `mission_type` (fence or
    /// rally points; the mission by default).
    pub(crate) fn of_type(mut self, mission_type: MavMissionType) -> Self {
        self.mission_type = mission_type;
        self
    }

    /// Items received so far (the next one asked for has this seq).
    pub fn received(&self) -> usize {
        self.items.len()
    }

    /// A download from the vehicle in `ep`.
    pub fn new(ep: Endpoints, timing: Timing) -> Self {
        Download {
            ep,
            mission_type: MISSION,
            retries: Retries::new(timing),
            phase: DownPhase::Listing,
            items: Vec::new(),
            opaque_id: 0,
        }
    }

    fn list_msg(&self) -> MavMessage {
        MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            mission_type: self.mission_type,
        })
    }

    fn request_msg(&self, seq: u16) -> MavMessage {
        MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
            seq,
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            mission_type: self.mission_type,
        })
    }

    fn on_item(&mut self, count: u16, m: MISSION_ITEM_INT_DATA) -> Vec<Action<Downloaded>> {
        let next = self.items.len() as u16;
        if m.seq != next {
            // A duplicate of an item we have, or one overtaking the one we
            // asked for: the timer asks again if need be.
            return vec![Action::Event(Event::Ignored(format!(
                "MISSION_ITEM_INT {} while waiting for {next}",
                m.seq
            )))];
        }
        self.items.push(m);
        self.retries.progress();
        let done = next + 1;
        let mut out = vec![Action::Event(Event::Progress { done, total: count })];
        if done == count {
            out.extend(self.finish());
        } else {
            out.push(Action::Send(self.request_msg(done)));
            out.push(Action::StartTimer(self.retries.timing.timeout));
        }
        out
    }

    fn finish(&mut self) -> Vec<Action<Downloaded>> {
        self.phase = DownPhase::Finished;
        vec![
            Action::Send(ack(
                &self.ep,
                MavMissionResult::MAV_MISSION_ACCEPTED,
                self.mission_type,
            )),
            Action::Done(Ok(Downloaded {
                items: std::mem::take(&mut self.items),
                opaque_id: self.opaque_id,
            })),
        ]
    }
}

impl Transaction for Download {
    type Output = Downloaded;

    fn start(&mut self) -> Vec<Action<Downloaded>> {
        vec![
            Action::Send(self.list_msg()),
            Action::StartTimer(self.retries.timing.timeout),
        ]
    }

    #[allow(deprecated)] // older vehicles still send MISSION_ITEM
    fn on_message(&mut self, from: u8, msg: &MavMessage) -> Vec<Action<Downloaded>> {
        self.retries.hear(from, &self.ep);
        match (self.phase, msg) {
            (DownPhase::Listing, MavMessage::MISSION_COUNT(m))
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                self.opaque_id = m.opaque_id;
                self.retries.progress();
                if m.count == 0 {
                    return self.finish();
                }
                if usize::from(m.count) > crate::mission::MAX_ITEMS {
                    self.phase = DownPhase::Finished;
                    return vec![Action::Done(Err(ProtocolError::TooManyItems {
                        count: m.count,
                        limit: crate::mission::MAX_ITEMS,
                    }))];
                }
                self.phase = DownPhase::Receiving { count: m.count };
                vec![
                    Action::Send(self.request_msg(0)),
                    Action::StartTimer(self.retries.timing.timeout),
                    Action::Event(Event::Progress {
                        done: 0,
                        total: m.count,
                    }),
                ]
            }
            (DownPhase::Receiving { count }, MavMessage::MISSION_ITEM_INT(m))
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                self.on_item(count, m.clone())
            }
            // Older vehicles answer MISSION_REQUEST_INT with the float
            // MISSION_ITEM; take it, in MISSION_ITEM_INT form.
            (DownPhase::Receiving { count }, MavMessage::MISSION_ITEM(m))
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type =>
            {
                let global = matches!(m.frame as u8, 0 | 3 | 5 | 6 | 10 | 11);
                let scale = |v: f32| {
                    if global {
                        crate::link::items::deg_to_e7(f64::from(v))
                    } else {
                        v as i32
                    }
                };
                let item = MISSION_ITEM_INT_DATA {
                    param1: m.param1,
                    param2: m.param2,
                    param3: m.param3,
                    param4: m.param4,
                    x: scale(m.x),
                    y: scale(m.y),
                    z: m.z,
                    seq: m.seq,
                    command: m.command,
                    target_system: m.target_system,
                    target_component: m.target_component,
                    frame: m.frame,
                    current: m.current,
                    autocontinue: m.autocontinue,
                    mission_type: m.mission_type,
                };
                self.on_item(count, item)
            }
            (DownPhase::Listing | DownPhase::Receiving { .. }, MavMessage::MISSION_ACK(m))
                if for_us(&self.ep, from, m.target_system, m.target_component)
                    && m.mission_type == self.mission_type
                    && m.mavtype != MavMissionResult::MAV_MISSION_ACCEPTED
                    && m.mavtype != MavMissionResult::MAV_MISSION_INVALID_SEQUENCE =>
            {
                // An error ACK may be a stale answer to an earlier transfer
                // (ArduPilot's ERROR for a late duplicate item): ask again,
                // and believe it when it keeps coming.
                let Some(attempt) = self.retries.next() else {
                    self.phase = DownPhase::Finished;
                    return vec![Action::Done(Err(ProtocolError::Rejected {
                        operation: "download",
                        result: m.mavtype,
                    }))];
                };
                let resend = match self.phase {
                    DownPhase::Receiving { .. } => self.request_msg(self.items.len() as u16),
                    _ => self.list_msg(),
                };
                vec![
                    Action::Send(resend),
                    Action::StartTimer(self.retries.timing.timeout),
                    Action::Event(Event::Retry {
                        waiting_for: format!("answer other than {}", result_name(m.mavtype)),
                        attempt,
                        of: self.retries.timing.retries,
                    }),
                ]
            }
            _ => Vec::new(),
        }
    }

    fn deadline(&self) -> Option<(std::time::Duration, ProtocolError)> {
        let DownPhase::Receiving { count } = self.phase else {
            return None;
        };
        let timeouts = DEADLINE_BASE_TIMEOUTS + DEADLINE_TIMEOUTS_PER_ITEM * u32::from(count);
        let d = self.retries.timing.timeout * timeouts;
        Some((
            d,
            ProtocolError::Deadline {
                operation: "download",
                count,
                done: self.items.len(),
                seconds: d.as_secs_f64(),
            },
        ))
    }

    fn on_timeout(&mut self) -> Vec<Action<Downloaded>> {
        let (waiting_for, resend) = match self.phase {
            DownPhase::Finished => return Vec::new(),
            DownPhase::Listing => (
                "MISSION_COUNT after MISSION_REQUEST_LIST".to_string(),
                self.list_msg(),
            ),
            DownPhase::Receiving { .. } => {
                let next = self.items.len() as u16;
                (format!("MISSION_ITEM_INT {next}"), self.request_msg(next))
            }
        };
        let Some(attempt) = self.retries.next_after_timeout() else {
            self.phase = DownPhase::Finished;
            return vec![self.retries.timeout(waiting_for)];
        };
        vec![
            Action::Send(resend),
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
    use crate::link::gcs::transaction::tests::{done, items, sent, vehicle_ack, EP, T};
    use crate::link::gcs::transaction::ALIVE_RETRY_FACTOR;
    use mavlink::dialects::ardupilotmega::{MavCmd, MISSION_COUNT_DATA};

    fn count_msg(n: u16) -> MavMessage {
        MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: n,
            target_system: 255,
            target_component: 190,
            mission_type: MISSION,
            opaque_id: 9,
        })
    }

    fn item_msg(seq: u16) -> MavMessage {
        let mut it = items(seq + 1).pop().unwrap();
        it.target_system = 255;
        it.target_component = 190;
        MavMessage::MISSION_ITEM_INT(it)
    }

    fn requested(a: &[Action<Downloaded>]) -> Option<u16> {
        sent(a).iter().find_map(|m| match m {
            MavMessage::MISSION_REQUEST_INT(r) => Some(r.seq),
            _ => None,
        })
    }

    #[test]
    fn downloads_in_order_through_duplicates_and_loss() {
        let mut d = Download::new(EP, T);
        let a = d.start();
        assert!(matches!(sent(&a)[0], MavMessage::MISSION_REQUEST_LIST(_)));
        // The COUNT is lost: REQUEST_LIST goes again.
        assert!(matches!(
            sent(&d.on_timeout())[0],
            MavMessage::MISSION_REQUEST_LIST(_)
        ));
        assert_eq!(requested(&d.on_message(1, &count_msg(3))), Some(0));
        assert!(d
            .on_message(1, &count_msg(3))
            .iter()
            .all(|a| !matches!(a, Action::Send(_))));
        assert_eq!(requested(&d.on_message(1, &item_msg(0))), Some(1));
        // A duplicate of 0 and an overtaking 2 are ignored; the timer asks for 1 again.
        assert_eq!(requested(&d.on_message(1, &item_msg(0))), None);
        assert_eq!(requested(&d.on_message(1, &item_msg(2))), None);
        assert_eq!(requested(&d.on_timeout()), Some(1));
        assert_eq!(requested(&d.on_message(1, &item_msg(1))), Some(2));
        let a = d.on_message(1, &item_msg(2));
        assert!(
            matches!(&sent(&a)[0], MavMessage::MISSION_ACK(m) if m.mavtype == MavMissionResult::MAV_MISSION_ACCEPTED)
        );
        let got = done(&a).unwrap().unwrap();
        assert_eq!(got.opaque_id, 9);
        assert_eq!(
            got.items.iter().map(|i| i.seq).collect::<Vec<_>>(),
            vec![0, 1, 2]
        );
    }

    #[test]
    #[allow(deprecated)]
    fn download_takes_a_legacy_mission_item_too() {
        use mavlink::dialects::ardupilotmega::{MavFrame, MISSION_ITEM_DATA};
        let mut d = Download::new(EP, T);
        d.start();
        d.on_message(1, &count_msg(1));
        let legacy = MavMessage::MISSION_ITEM(MISSION_ITEM_DATA {
            seq: 0,
            command: MavCmd::MAV_CMD_NAV_WAYPOINT,
            frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
            x: 47.5,
            y: -8.25,
            z: 30.0,
            target_system: 255,
            target_component: 190,
            ..Default::default()
        });
        let got = done(&d.on_message(1, &legacy)).unwrap().unwrap();
        assert_eq!(
            (got.items[0].x, got.items[0].y, got.items[0].z),
            (475_000_000, -82_500_000, 30.0)
        );
    }

    #[test]
    fn a_count_above_the_item_limit_ends_the_download_at_once() {
        let mut d = Download::new(EP, T);
        d.start();
        let a = d.on_message(1, &count_msg(u16::MAX));
        assert_eq!(requested(&a), None);
        let e = done(&a).unwrap().unwrap_err();
        assert_eq!(
            e.to_string(),
            "the vehicle reports 65535 items in its list; at most 65534 are read"
        );
        // The largest count allowed is asked for as usual.
        let mut d = Download::new(EP, T);
        d.start();
        assert_eq!(requested(&d.on_message(1, &count_msg(65_534))), Some(0));
    }

    #[test]
    fn the_deadline_scales_with_the_count() {
        let mut d = Download::new(EP, T);
        d.start();
        assert!(d.deadline().is_none(), "no deadline before the count");
        d.on_message(1, &count_msg(10));
        let (limit, e) = d.deadline().unwrap();
        assert_eq!(
            limit,
            T.timeout * (DEADLINE_BASE_TIMEOUTS + 10 * DEADLINE_TIMEOUTS_PER_ITEM)
        );
        assert!(e.to_string().contains("download of 10 items"), "{e}");
    }

    #[test]
    fn download_of_an_empty_mission_and_timeout() {
        let mut d = Download::new(EP, T);
        d.start();
        let a = d.on_message(1, &count_msg(0));
        assert_eq!(done(&a).unwrap().unwrap().items.len(), 0);
        let mut d = Download::new(EP, T);
        d.start();
        d.on_message(1, &count_msg(2));
        for _ in 0..3 {
            assert_eq!(requested(&d.on_timeout()), Some(0));
        }
        let e = done(&d.on_timeout()).unwrap().unwrap_err();
        assert!(e.to_string().contains("MISSION_ITEM_INT 0"), "{e}");
    }

    #[test]
    fn a_stale_error_ack_does_not_end_a_download_a_repeated_one_does() {
        let mut d = Download::new(EP, T);
        d.start();
        let err = vehicle_ack(MavMissionResult::MAV_MISSION_ERROR);
        assert!(matches!(
            sent(&d.on_message(1, &err))[0],
            MavMessage::MISSION_REQUEST_LIST(_)
        ));
        assert_eq!(requested(&d.on_message(1, &count_msg(1))), Some(0));
        let got = done(&d.on_message(1, &item_msg(0))).unwrap().unwrap();
        assert_eq!(got.items.len(), 1);
        let mut d = Download::new(EP, T);
        d.start();
        let mut end = None;
        for _ in 0..5 {
            if let Some(r) = done(&d.on_message(1, &err)) {
                end = Some(r);
                break;
            }
        }
        assert!(matches!(
            end,
            Some(Err(ProtocolError::Rejected {
                operation: "download",
                ..
            }))
        ));
    }

    #[test]
    fn a_silent_link_gives_up_after_retries_a_heard_one_after_four_times_as_many() {
        let heartbeat = MavMessage::HEARTBEAT(Default::default());
        for heard in [false, true] {
            let mut d = Download::new(EP, T);
            d.start();
            let mut timeouts = 0;
            loop {
                if heard {
                    d.on_message(1, &heartbeat);
                }
                timeouts += 1;
                if done(&d.on_timeout()).is_some() {
                    break;
                }
            }
            let want = if heard {
                3 * usize::from(ALIVE_RETRY_FACTOR) + 1
            } else {
                3 + 1
            };
            assert_eq!(timeouts, want, "heard {heard}");
        }
        // Messages from another system do not count.
        let mut d = Download::new(EP, T);
        d.start();
        let mut timeouts = 0;
        loop {
            d.on_message(7, &heartbeat);
            timeouts += 1;
            if done(&d.on_timeout()).is_some() {
                break;
            }
        }
        assert_eq!(timeouts, 4);
    }
}
