//! Reading named parameters from the vehicle, as a [`Transaction`]:
//! PARAM_REQUEST_READ by name (param_index -1) until each name has its
//! PARAM_VALUE, the vehicle says it has no such parameter (PARAM_ERROR),
//! or it has been asked [`Timing::retries`] + 1 times without an answer
//! while the vehicle answers others.
//!
//! At most [`WINDOW`] names are outstanding at once: ArduPilot queues
//! parameter requests in a small buffer (GCS_Param.cpp) and drops what does
//! not fit, so a burst of twenty would lose some. A vehicle that answers
//! none of the first window's names after every retry is taken as not
//! answering parameter reads at all (a timeout); one that answers some is
//! taken as lacking the others (older firmware does not have every name),
//! which the caller reports.

use super::transaction::{Action, Endpoints, Event, Retries, Timing, Transaction};
use crate::link::error::ProtocolError;
use crate::link::MavMessage;
use crate::mission::vehicle_params::ParamSet;
use mavlink::dialects::ardupilotmega::PARAM_REQUEST_READ_DATA;
use std::collections::VecDeque;

/// Names asked for at once.
pub(crate) const WINDOW: usize = 8;

/// What the vehicle answered.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamsRead {
    /// The values, each with origin "vehicle".
    pub values: ParamSet,
    /// Names the vehicle has no value for (PARAM_ERROR, or no answer
    /// after every retry while it answered others).
    pub missing: Vec<String>,
}

/// One name being asked for.
#[derive(Debug, Clone)]
struct Asking {
    name: String,
    /// Requests sent for it so far.
    asked: u8,
}

/// PARAM_REQUEST_READ for each name until each is answered or given up.
#[derive(Debug, Clone)]
pub(crate) struct ParamRead {
    ep: Endpoints,
    waiting: VecDeque<String>,
    asking: Vec<Asking>,
    got: ParamSet,
    missing: Vec<String>,
    retries: Retries,
    finished: bool,
}

impl ParamRead {
    /// Read `names` (as the firmware spells them, at most 16 characters).
    pub fn new(ep: Endpoints, timing: Timing, names: &[&str]) -> Self {
        let mut seen = std::collections::BTreeSet::new();
        ParamRead {
            ep,
            waiting: names
                .iter()
                .filter(|n| seen.insert(n.to_string()))
                .map(|n| n.to_string())
                .collect(),
            asking: Vec::new(),
            got: ParamSet::new(),
            missing: Vec::new(),
            retries: Retries::new(timing),
            finished: false,
        }
    }

    fn request(&self, name: &str) -> MavMessage {
        MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: self.ep.target_system,
            target_component: self.ep.target_component,
            param_id: name.into(),
        })
    }

    /// Fill the window from the waiting names: their first requests.
    fn fill(&mut self) -> Vec<Action<ParamsRead>> {
        let mut out = Vec::new();
        while self.asking.len() < WINDOW {
            let Some(name) = self.waiting.pop_front() else {
                break;
            };
            out.push(Action::Send(self.request(&name)));
            self.asking.push(Asking { name, asked: 1 });
        }
        out
    }

    /// Done when nothing is outstanding; else the window refilled and the
    /// timer re-armed.
    fn next(&mut self) -> Vec<Action<ParamsRead>> {
        let mut out = self.fill();
        if self.asking.is_empty() {
            self.finished = true;
            out.push(Action::Done(Ok(ParamsRead {
                values: std::mem::take(&mut self.got),
                missing: std::mem::take(&mut self.missing),
            })));
        } else {
            out.push(Action::StartTimer(self.retries.timing.timeout));
        }
        out
    }

    fn total(&self) -> u16 {
        (self.got.len() + self.missing.len() + self.asking.len() + self.waiting.len()) as u16
    }

    fn progress(&self) -> Action<ParamsRead> {
        Action::Event(Event::Progress {
            done: (self.got.len() + self.missing.len()) as u16,
            total: self.total(),
        })
    }
}

/// The name in a PARAM_VALUE / PARAM_ERROR id (NUL-terminated, or all 16
/// bytes); None when it is not text.
fn name_of(id: &mavlink::types::CharArray<16>) -> Option<&str> {
    id.to_str().ok()
}

impl Transaction for ParamRead {
    type Output = ParamsRead;

    fn start(&mut self) -> Vec<Action<ParamsRead>> {
        self.next()
    }

    fn on_message(&mut self, from: u8, msg: &MavMessage) -> Vec<Action<ParamsRead>> {
        self.retries.hear(from, &self.ep);
        if self.finished || from != self.ep.target_system {
            return Vec::new();
        }
        let (name, value) = match msg {
            MavMessage::PARAM_VALUE(m) => (name_of(&m.param_id), Some(m.param_value)),
            MavMessage::PARAM_ERROR(m)
                if (m.target_system == self.ep.own_system || m.target_system == 0) =>
            {
                (name_of(&m.param_id), None)
            }
            _ => return Vec::new(),
        };
        let Some(name) = name else {
            return Vec::new();
        };
        // A value for a name not asked about (another ground station's
        // read, a parameter stream) is ignored.
        let Some(k) = self.asking.iter().position(|a| a.name == name) else {
            return Vec::new();
        };
        let asked = self.asking.remove(k);
        match value {
            // PARAM_VALUE carries a float32: its shortest decimal form is
            // the value the vehicle was given (70 cm/s as 0.7, not
            // 0.699999988).
            Some(v) if v.is_finite() => {
                let v = v.to_string().parse().unwrap_or(f64::from(v));
                self.got.insert(&asked.name, v, "vehicle")
            }
            _ => self.missing.push(asked.name),
        }
        self.retries.progress();
        let mut out = vec![self.progress()];
        out.extend(self.next());
        out
    }

    fn on_timeout(&mut self) -> Vec<Action<ParamsRead>> {
        if self.finished {
            return Vec::new();
        }
        let limit = self.retries.timing.retries.saturating_add(1);
        if self.got.is_empty() && self.missing.is_empty() {
            // Nothing answered yet: the vehicle may not read parameters at all.
            let Some(attempt) = self.retries.next() else {
                self.finished = true;
                let first = self.asking.first().map_or("", |a| a.name.as_str());
                return vec![self.retries.timeout(format!(
                    "PARAM_VALUE for {first} (or any of {} parameters asked by name)",
                    self.total()
                ))];
            };
            let mut out: Vec<_> = self
                .asking
                .iter()
                .map(|a| Action::Send(self.request(&a.name)))
                .collect();
            for a in &mut self.asking {
                a.asked = a.asked.saturating_add(1);
            }
            out.push(Action::StartTimer(self.retries.timing.timeout));
            out.push(Action::Event(Event::Retry {
                waiting_for: "PARAM_VALUE".into(),
                attempt,
                of: self.retries.timing.retries,
            }));
            return out;
        }
        // The vehicle answers: a name asked `limit` times is one it lacks.
        let (gone, keep): (Vec<Asking>, Vec<Asking>) = std::mem::take(&mut self.asking)
            .into_iter()
            .partition(|a| a.asked >= limit);
        self.missing.extend(gone.into_iter().map(|a| a.name));
        self.asking = keep;
        let mut out: Vec<_> = self
            .asking
            .iter()
            .map(|a| Action::Send(self.request(&a.name)))
            .collect();
        for a in &mut self.asking {
            a.asked = a.asked.saturating_add(1);
        }
        out.extend(self.next());
        out
    }

    fn deadline(&self) -> Option<(std::time::Duration, ProtocolError)> {
        // Every name asked `retries + 1` times in windows, plus slack.
        let rounds = u32::from(self.retries.timing.retries) + 2;
        let windows = (self.total() as usize).div_ceil(WINDOW).max(1) as u32;
        let limit = self.retries.timing.timeout * rounds * windows;
        Some((
            limit,
            ProtocolError::Timeout {
                waiting_for: "every PARAM_VALUE asked for".into(),
                attempts: self.retries.attempts(),
                timeout_ms: self.retries.timing.timeout.as_millis() as u64,
            },
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::gcs::transaction::tests::{done, sent, EP, T};
    use mavlink::dialects::ardupilotmega::{MavParamType, PARAM_ERROR_DATA, PARAM_VALUE_DATA};

    fn value(name: &str, v: f32) -> MavMessage {
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: v,
            param_count: 1000,
            param_index: 7,
            param_id: name.into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })
    }

    fn asked(actions: &[Action<ParamsRead>]) -> Vec<String> {
        sent(actions)
            .iter()
            .filter_map(|m| match m {
                MavMessage::PARAM_REQUEST_READ(r) => {
                    assert_eq!((r.param_index, r.target_system), (-1, 1));
                    Some(r.param_id.to_str().unwrap().to_string())
                }
                _ => None,
            })
            .collect()
    }

    #[test]
    fn names_are_asked_in_a_window_and_answers_collected() {
        let names: Vec<String> = (0..10).map(|i| format!("P{i}")).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let mut r = ParamRead::new(EP, T, &refs);
        let first = asked(&r.start());
        assert_eq!(first.len(), WINDOW);
        // Answers out of order; each frees a slot for the next name.
        let a = r.on_message(1, &value("P3", 3.0));
        assert_eq!(asked(&a), vec!["P8".to_string()]);
        // Another system's value and an unasked name change nothing.
        assert!(r.on_message(9, &value("P0", 0.0)).is_empty());
        assert!(r.on_message(1, &value("OTHER", 1.0)).is_empty());
        let mut last = Vec::new();
        for n in &names {
            if n != "P3" {
                last = r.on_message(1, &value(n, 1.5));
            }
        }
        let got = done(&last).unwrap().unwrap();
        assert_eq!(got.values.len(), 10);
        assert_eq!(got.values.get("P3"), Some(3.0));
        assert_eq!(got.values.origin("P3"), Some("vehicle"));
        assert!(got.missing.is_empty());
    }

    #[test]
    fn a_name_the_vehicle_lacks_is_given_up_after_the_retries() {
        let mut r = ParamRead::new(EP, T, &["A", "B", "C"]);
        r.start();
        r.on_message(1, &value("A", 1.0));
        // PARAM_ERROR: gone at once.
        r.on_message(
            1,
            &MavMessage::PARAM_ERROR(PARAM_ERROR_DATA {
                param_index: -1,
                target_system: 255,
                target_component: 190,
                param_id: "B".into(),
                ..Default::default()
            }),
        );
        // C never answered: asked retries + 1 times in all, then missing.
        let mut asks = 1;
        let got = loop {
            let a = r.on_timeout();
            if let Some(d) = done(&a) {
                break d.unwrap();
            }
            assert_eq!(asked(&a), vec!["C".to_string()]);
            asks += 1;
        };
        assert_eq!(asks, usize::from(T.retries) + 1);
        assert_eq!(got.missing, vec!["B".to_string(), "C".to_string()]);
        assert_eq!(got.values.get("A"), Some(1.0));
    }

    #[test]
    fn a_vehicle_that_answers_nothing_times_out() {
        let mut r = ParamRead::new(EP, T, &["A", "B"]);
        r.start();
        let e = loop {
            if let Some(d) = done(&r.on_timeout()) {
                break d.unwrap_err();
            }
        };
        assert!(
            matches!(e, ProtocolError::Timeout { attempts, .. } if attempts == T.retries + 1),
            "{e}"
        );
        assert!(e.to_string().contains("PARAM_VALUE"), "{e}");
    }
}
