//! The vehicle's side of a parameter read: PARAM_REQUEST_READ answered
//! with PARAM_VALUE. The mock holds the parameters dhole reads before an
//! upload (`vehicle_params::parameter_names`) at its firmware's defaults,
//! in the firmware's own units, with [`super::MockConfig::params`] over
//! them. A name it does not hold gets no answer, as ArduPilot gives none
//! (GCS_Param.cpp drops a request for a name it cannot find).

use super::{Dest, MockVehicle, Outgoing, PeerId};
use crate::link::MavMessage;
use crate::mission::vehicle_params::{default_value, parameter_names};
use mavlink::dialects::ardupilotmega::{MavParamType, PARAM_REQUEST_READ_DATA, PARAM_VALUE_DATA};

impl MockVehicle {
    /// The parameters the vehicle holds, in index order: every name dhole
    /// reads, then overrides of other names.
    fn parameters(&self) -> Vec<(String, f32)> {
        let firmware = self.cfg.personality.firmware();
        let mut out: Vec<(String, f32)> = parameter_names(firmware)
            .into_iter()
            .map(|n| {
                (
                    n.to_string(),
                    default_value(firmware, n).unwrap_or(0.0) as f32,
                )
            })
            .collect();
        for (name, v) in &self.cfg.params {
            match out.iter_mut().find(|(n, _)| n == name) {
                Some(slot) => slot.1 = *v,
                None => out.push((name.clone(), *v)),
            }
        }
        out
    }

    pub(super) fn on_param_request(
        &mut self,
        out: &mut Vec<Outgoing>,
        peer: PeerId,
        m: &PARAM_REQUEST_READ_DATA,
    ) {
        let params = self.parameters();
        let found = if m.param_index >= 0 {
            params
                .get(m.param_index as usize)
                .map(|p| (m.param_index as usize, p))
        } else {
            let Ok(name) = m.param_id.to_str() else {
                return;
            };
            params.iter().enumerate().find(|(_, (n, _))| n == name)
        };
        let Some((index, (name, value))) = found else {
            return;
        };
        let msg = MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: *value,
            param_count: params.len() as u16,
            param_index: index as u16,
            param_id: name.as_str().into(),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        });
        self.send(out, Dest::Peer(peer), msg);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Faults, MockConfig, Personality};
    use super::*;
    use crate::link::gcs::params::ParamRead;
    use crate::link::gcs::transaction::{Endpoints, Timing};
    use crate::link::sim::Sim;
    use crate::mission::vehicle_params::FlightParams;
    use std::time::Duration;

    const EP: Endpoints = Endpoints {
        own_system: 255,
        own_component: 190,
        target_system: 1,
        target_component: 1,
    };

    fn read(cfg: MockConfig, names: &[&str]) -> crate::link::gcs::params::ParamsRead {
        let mut sim = Sim::new(MockVehicle::new(cfg));
        let timing = Timing {
            timeout: Duration::from_millis(300),
            retries: 5,
        };
        let mut r = ParamRead::new(EP, timing, names);
        sim.run(0, EP, &mut r, Duration::from_secs(120))
            .result
            .expect("read")
    }

    #[test]
    fn defaults_and_overrides_come_back_through_a_lossy_link() {
        for p in [Personality::ArduPilot, Personality::Px4] {
            let firmware = p.firmware();
            let mut cfg = MockConfig::new(p);
            cfg.faults = Faults {
                loss: 0.2,
                duplicate: 0.1,
                delay: Duration::from_millis(80),
            };
            cfg.seed = 3;
            let names = parameter_names(firmware);
            let (name, value) = (names[1], 1.25_f32);
            cfg.params.push((name.to_string(), value));
            let got = read(cfg, &names);
            assert!(got.missing.is_empty(), "{p:?}: {:?}", got.missing);
            assert_eq!(got.values.len(), names.len(), "{p:?}");
            assert_eq!(got.values.get(name), Some(f64::from(value)), "{p:?}");
            // Everything else at the firmware's defaults: the model reads
            // back exactly its defaults but for the override.
            let mut back = got.values.clone();
            back.insert(name, default_value(firmware, name).unwrap(), "x");
            // (A vehicle answers TERRAIN_SPACING, which the defaults leave
            // to the mission file.)
            let terrain_spacing = back.get("TERRAIN_SPACING").map(|s| s as u16);
            assert_eq!(
                FlightParams::from_params(firmware, &back).unwrap(),
                FlightParams {
                    terrain_spacing,
                    ..FlightParams::defaults(firmware)
                },
                "{p:?}"
            );
        }
    }

    #[test]
    fn a_name_the_vehicle_does_not_hold_is_reported_missing() {
        let got = read(
            MockConfig::new(Personality::ArduPilot),
            &["WPNAV_SPEED", "NO_SUCH_PARAM"],
        );
        assert_eq!(got.values.get("WPNAV_SPEED"), Some(1000.0));
        assert_eq!(got.missing, vec!["NO_SUCH_PARAM".to_string()]);
    }
}
