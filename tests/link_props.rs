//! Property tests for the receive paths: arbitrary message sequences into
//! the ground-station machines and the mock vehicle, arbitrary bytes into
//! the frame decoder. Nothing panics, every transaction still ends within
//! its retry budget, and an upload never reports success unless every item
//! went out at least once.

use dhole::link::gcs::clear::Clear;
use dhole::link::gcs::download::Download;
use dhole::link::gcs::transaction::{Action, Endpoints, Timing, Transaction};
use dhole::link::gcs::upload::Upload;
use dhole::link::vehicle::mock::{MockConfig, MockVehicle, Personality};
use dhole::link::wire::decode_datagram;
use dhole::link::MavMessage;
use mavlink::dialects::ardupilotmega::{
    MavCmd, MavMissionResult, MavMissionType, MISSION_ACK_DATA, MISSION_CLEAR_ALL_DATA,
    MISSION_COUNT_DATA, MISSION_ITEM_INT_DATA, MISSION_REQUEST_INT_DATA, MISSION_REQUEST_LIST_DATA,
};
use num_traits::FromPrimitive;
use proptest::prelude::*;
use std::collections::HashSet;
use std::time::Duration;

const EP: Endpoints = Endpoints {
    own_system: 255,
    own_component: 190,
    target_system: 1,
    target_component: 1,
};
const T: Timing = Timing {
    timeout: Duration::from_millis(100),
    retries: 3,
};

/// One input: a message (with mostly-plausible addressing) or a timeout.
#[derive(Debug, Clone)]
enum Input {
    Timeout,
    Msg { from: u8, msg: Box<MavMessage> },
}

fn target() -> impl Strategy<Value = (u8, u8)> {
    prop_oneof![Just((255u8, 190u8)), Just((0, 0)), any::<(u8, u8)>()]
}

fn mission_type() -> impl Strategy<Value = MavMissionType> {
    prop_oneof![
        Just(MavMissionType::MAV_MISSION_TYPE_MISSION),
        Just(MavMissionType::MAV_MISSION_TYPE_FENCE)
    ]
}

fn message() -> impl Strategy<Value = MavMessage> {
    prop_oneof![
        (0u16..12, target(), mission_type()).prop_map(|(seq, (ts, tc), mt)| {
            MavMessage::MISSION_REQUEST_INT(MISSION_REQUEST_INT_DATA {
                seq,
                target_system: ts,
                target_component: tc,
                mission_type: mt,
            })
        }),
        (0u32..=15, target(), any::<u32>()).prop_map(|(r, (ts, tc), opaque_id)| {
            MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                target_system: ts,
                target_component: tc,
                mavtype: MavMissionResult::from_u32(r)
                    .unwrap_or(MavMissionResult::MAV_MISSION_ACCEPTED),
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                opaque_id,
            })
        }),
        (prop_oneof![0u16..12, Just(65_535u16)], target()).prop_map(|(count, (ts, tc))| {
            MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                count,
                target_system: ts,
                target_component: tc,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
                opaque_id: 0,
            })
        }),
        (
            0u16..12,
            target(),
            any::<i32>(),
            any::<i32>(),
            any::<f32>(),
            0u8..12
        )
            .prop_map(|(seq, (ts, tc), x, y, z, f)| {
                MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                    seq,
                    target_system: ts,
                    target_component: tc,
                    x,
                    y,
                    z,
                    frame: <mavlink::dialects::ardupilotmega::MavFrame as FromPrimitive>::from_u8(
                        f,
                    )
                    .unwrap_or_default(),
                    command: MavCmd::MAV_CMD_NAV_WAYPOINT,
                    param4: f32::NAN,
                    ..Default::default()
                })
            }),
        target().prop_map(
            |(ts, tc)| MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
                target_system: ts,
                target_component: tc,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION
            })
        ),
        target().prop_map(
            |(ts, tc)| MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
                target_system: ts,
                target_component: tc,
                mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION
            })
        ),
    ]
}

fn input() -> impl Strategy<Value = Input> {
    prop_oneof![
        1 => Just(Input::Timeout),
        6 => (prop_oneof![Just(1u8), any::<u8>()], message()).prop_map(|(from, msg)| Input::Msg { from, msg: Box::new(msg) }),
    ]
}

fn items(n: u16) -> Vec<MISSION_ITEM_INT_DATA> {
    (0..n)
        .map(|seq| MISSION_ITEM_INT_DATA {
            seq,
            ..Default::default()
        })
        .collect()
}

/// Feed inputs, then only timeouts; the machine must finish.
fn drive<T: Transaction>(tx: &mut T, inputs: &[Input]) -> (Option<bool>, HashSet<u16>) {
    let mut sent = HashSet::new();
    let mut finished = None;
    let mut note = |acts: Vec<Action<T::Output>>, finished: &mut Option<bool>| {
        for a in acts {
            match a {
                Action::Send(MavMessage::MISSION_ITEM_INT(i)) => {
                    sent.insert(i.seq);
                }
                Action::Done(r) => {
                    assert!(finished.is_none(), "Done twice");
                    *finished = Some(r.is_ok());
                }
                _ => {}
            }
        }
    };
    let a = tx.start();
    note(a, &mut finished);
    for i in inputs {
        let a = match i {
            Input::Timeout => tx.on_timeout(),
            Input::Msg { from, msg } => tx.on_message(*from, msg),
        };
        note(a, &mut finished);
    }
    for _ in 0..=u32::from(T.retries) + 1 {
        let a = tx.on_timeout();
        note(a, &mut finished);
    }
    (finished, sent)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn upload_ends_and_succeeds_only_after_sending_everything(n in 0u16..8, inputs in prop::collection::vec(input(), 0..60)) {
        let mut up = Upload::new(EP, items(n), T);
        let (finished, sent) = drive(&mut up, &inputs);
        prop_assert!(finished.is_some(), "the upload never ended");
        if finished == Some(true) {
            prop_assert_eq!(sent.len(), usize::from(n), "success without sending every item");
        }
    }

    #[test]
    fn download_and_clear_end(inputs in prop::collection::vec(input(), 0..60)) {
        let mut d = Download::new(EP, T);
        prop_assert!(drive(&mut d, &inputs).0.is_some());
        let mut c = Clear::new(EP, T);
        prop_assert!(drive(&mut c, &inputs).0.is_some());
    }

    #[test]
    fn mock_vehicle_survives_anything(ap in any::<bool>(), inputs in prop::collection::vec(input(), 0..80)) {
        let p = if ap { Personality::ArduPilot } else { Personality::Px4 };
        let mut v = MockVehicle::new(MockConfig::new(p));
        let mut now = Duration::ZERO;
        for i in &inputs {
            now += Duration::from_millis(300);
            match i {
                Input::Timeout => { v.on_tick(now); }
                Input::Msg { from, msg } => { v.on_message(now, u32::from(*from % 3), (*from, 190), msg); }
            }
        }
        // Whatever happened, the stored mission is a well-formed list.
        let stored = v.stored_items();
        prop_assert!(stored.iter().enumerate().all(|(i, it)| usize::from(it.seq) == i));
        if p == Personality::ArduPilot {
            prop_assert!(!stored.is_empty(), "ArduPilot always keeps home at seq 0");
        }
    }

    #[test]
    fn decoder_takes_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        let _ = decode_datagram(&bytes, None);
    }
}
