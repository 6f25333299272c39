//! The mock vehicle's unit tests: each personality's answers message by
//! message, and whole transactions through it in virtual time ([`Sim`]).

use super::*;
use crate::link::error::ProtocolError;
use crate::link::gcs::clear::Clear;
use crate::link::gcs::download::Download;
use crate::link::gcs::transaction::{Action, Endpoints, Timing, Transaction};
use crate::link::gcs::upload::Upload;
use crate::link::gcs::verify::{compare, compare_list};
use crate::link::items::tests::sample;
use crate::link::items::to_wire;
use crate::link::sim::{Sim, SimError};
use crate::link::storage::List;
use mavlink::dialects::ardupilotmega::{MISSION_COUNT_DATA, MISSION_REQUEST_LIST_DATA};

const GCS: (u8, u8) = (255, 190);
const EP: Endpoints = Endpoints {
    own_system: 255,
    own_component: 190,
    target_system: 1,
    target_component: 1,
};
const T: Timing = Timing {
    timeout: Duration::from_millis(1500),
    retries: 5,
};
const BUDGET: Duration = Duration::from_secs(600);

fn count(n: u16) -> MavMessage {
    MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: n,
        target_system: 1,
        target_component: 1,
        mission_type: MISSION,
        opaque_id: 0,
    })
}

fn wire(p: Personality, n: usize) -> (RawMission, Vec<MISSION_ITEM_INT_DATA>) {
    let m = sample(p.firmware(), n);
    let w = to_wire(&m, p.firmware(), (1, 1)).unwrap();
    (m, w)
}

fn upload(sim: &mut Sim, peer: PeerId, items: Vec<MISSION_ITEM_INT_DATA>) -> Result<u32, SimError> {
    let mut up = Upload::new(EP, items, T);
    sim.run(peer, EP, &mut up, BUDGET)
        .result
        .map(|u| u.opaque_id)
}

fn download(sim: &mut Sim, p: Personality) -> RawMission {
    let mut d = Download::new(EP, T);
    let got = sim.run(0, EP, &mut d, BUDGET).result.expect("download");
    from_wire(&got.items, p.firmware())
}

#[allow(deprecated)]
fn is_legacy_request(m: &MavMessage) -> bool {
    matches!(m, MavMessage::MISSION_REQUEST(_))
}

#[test]
fn ardupilot_asks_with_legacy_request_px4_with_request_int() {
    let mut ap = MockVehicle::new(MockConfig::new(Personality::ArduPilot));
    let out = ap.on_message(Duration::ZERO, 0, GCS, &count(3));
    assert!(is_legacy_request(&out[0].msg));
    let mut px4 = MockVehicle::new(MockConfig::new(Personality::Px4));
    let out = px4.on_message(Duration::ZERO, 0, GCS, &count(3));
    assert!(matches!(out[0].msg, MavMessage::MISSION_REQUEST_INT(_)));
}

#[test]
fn both_personalities_store_and_return_what_was_uploaded() {
    for p in [Personality::ArduPilot, Personality::Px4] {
        let (m, w) = wire(p, 6);
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(p)));
        let opaque = upload(&mut sim, 0, w).expect("upload");
        assert_ne!(opaque, 0);
        assert!(compare(&m, &sim.vehicle.mission()).is_empty());
        let back = download(&mut sim, p);
        assert!(
            compare(&m, &back).is_empty(),
            "{p:?}: {:?}",
            compare(&m, &back)
        );
    }
}

#[test]
fn downloads_use_each_autopilots_frames() {
    let (_, w) = wire(Personality::Px4, 2);
    let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::Px4)));
    upload(&mut sim, 0, w).unwrap();
    let mut d = Download::new(EP, T);
    let got = sim.run(0, EP, &mut d, BUDGET).result.unwrap();
    let frames: Vec<u8> = got.items.iter().map(|i| i.frame as u8).collect();
    // takeoff (3 -> 6), waypoints 3 -> 6 and 0 -> 5, speed and RTL in MISSION.
    assert_eq!(frames, vec![6, 6, 5, 2, 2]);
    let (_, w) = wire(Personality::ArduPilot, 2);
    let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::ArduPilot)));
    let mut w = w;
    w[2].frame = <MavFrame as num_traits::FromPrimitive>::from_u8(6).unwrap(); // GLOBAL_RELATIVE_ALT_INT
    upload(&mut sim, 0, w).unwrap();
    let mut d = Download::new(EP, T);
    let got = sim.run(0, EP, &mut d, BUDGET).result.unwrap();
    assert_eq!(got.items[2].frame, MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT);
}

#[test]
fn ardupilot_truncates_at_count_px4_keeps_the_old_mission() {
    for p in [Personality::ArduPilot, Personality::Px4] {
        let (old, w) = wire(p, 6);
        let mut cfg = MockConfig::new(p);
        cfg.reject = Some((3, MavMissionResult::MAV_MISSION_NO_SPACE));
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(p)));
        upload(&mut sim, 0, w).unwrap();
        // Same store, now with a vehicle that refuses item 3.
        let store = sim.vehicle.stored_items().to_vec();
        let mut v = MockVehicle::new(cfg);
        v.store = store;
        let mut sim = Sim::new(v);
        let (_, w2) = wire(p, 2);
        let e = upload(&mut sim, 0, w2).unwrap_err();
        assert_eq!(
            e,
            SimError::Protocol(ProtocolError::Rejected {
                operation: "upload",
                result: MavMissionResult::MAV_MISSION_NO_SPACE
            })
        );
        let now = sim.vehicle.mission();
        match p {
            Personality::ArduPilot => {
                assert!(!compare(&old, &now).is_empty(), "partial mission expected")
            }
            Personality::Px4 => {
                assert!(compare(&old, &now).is_empty(), "PX4 keeps the old mission")
            }
        }
    }
}

#[test]
fn a_second_gcs_mid_upload_gets_denied_and_the_first_completes() {
    let (m, w) = wire(Personality::ArduPilot, 4);
    let mut v = MockVehicle::new(MockConfig::new(Personality::ArduPilot));
    let out = v.on_message(Duration::ZERO, 0, GCS, &count(w.len() as u16));
    assert!(is_legacy_request(&out[0].msg));
    // GCS B (another system on another peer) starts its own upload.
    let out = v.on_message(Duration::from_millis(10), 1, (254, 190), &count(2));
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].to, Dest::Peer(1));
    assert!(
        matches!(&out[0].msg, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_DENIED && a.target_system == 254)
    );
    assert_eq!(v.stats().denied, 1);
    // What GCS B's uploader makes of that ACK:
    let ep_b = Endpoints {
        own_system: 254,
        ..EP
    };
    let mut up_b = Upload::new(ep_b, w[..2].to_vec(), T);
    Transaction::start(&mut up_b);
    let acts = Transaction::on_message(&mut up_b, 1, &out[0].msg);
    let msg = acts
        .iter()
        .find_map(|a| match a {
            Action::Done(Err(e)) => Some(e.to_string()),
            _ => None,
        })
        .expect("B fails");
    assert!(
        msg.contains("MAV_MISSION_DENIED") && msg.contains("another ground station"),
        "{msg}"
    );
    // GCS A carries on.
    for (i, item) in w.iter().enumerate() {
        v.on_message(
            Duration::from_millis(20 + i as u64),
            0,
            GCS,
            &MavMessage::MISSION_ITEM_INT(item.clone()),
        );
    }
    assert_eq!(v.stats().uploads_accepted, 1);
    assert!(compare(&m, &v.mission()).is_empty());
}

#[test]
fn out_of_order_item_gets_non_terminal_invalid_sequence_from_ardupilot() {
    let (_, w) = wire(Personality::ArduPilot, 3);
    let mut v = MockVehicle::new(MockConfig::new(Personality::ArduPilot));
    v.on_message(Duration::ZERO, 0, GCS, &count(w.len() as u16));
    let out = v.on_message(
        Duration::ZERO,
        0,
        GCS,
        &MavMessage::MISSION_ITEM_INT(w[2].clone()),
    );
    assert!(
        matches!(&out[0].msg, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_INVALID_SEQUENCE)
    );
    assert!(v.is_receiving());
    let out = v.on_message(
        Duration::ZERO,
        0,
        GCS,
        &MavMessage::MISSION_ITEM_INT(w[0].clone()),
    );
    assert!(is_legacy_request(&out[0].msg));
}

#[test]
fn re_requests_on_silence_and_cancels_after_the_personalitys_timeout() {
    for (p, again, cancel) in [
        (Personality::ArduPilot, 1000, 8000),
        (Personality::Px4, 250, 5000),
    ] {
        let mut v = MockVehicle::new(MockConfig::new(p));
        v.on_tick(Duration::ZERO);
        v.on_message(Duration::ZERO, 0, GCS, &count(3));
        let quiet = v.on_tick(Duration::from_millis(again - 10));
        assert!(quiet.is_empty(), "{p:?}");
        let asked = v.on_tick(Duration::from_millis(again));
        assert!(
            asked.iter().any(|o| !matches!(
                o.msg,
                MavMessage::HEARTBEAT(_) | MavMessage::MISSION_CURRENT(_)
            )),
            "{p:?}"
        );
        let out = v.on_tick(Duration::from_millis(cancel));
        assert!(out.iter().any(|o| matches!(&o.msg, MavMessage::MISSION_ACK(a) if a.mavtype == MavMissionResult::MAV_MISSION_OPERATION_CANCELLED)), "{p:?}");
        assert!(!v.is_receiving());
    }
}

#[test]
fn px4_refuses_terrain_frames_ardupilot_checks_coordinates() {
    let (_, mut w) = wire(Personality::Px4, 2);
    w[1].frame = MavFrame::MAV_FRAME_GLOBAL_TERRAIN_ALT;
    let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::Px4)));
    let e = upload(&mut sim, 0, w).unwrap_err();
    assert!(matches!(
        e,
        SimError::Protocol(ProtocolError::Rejected {
            result: MavMissionResult::MAV_MISSION_UNSUPPORTED_FRAME,
            ..
        })
    ));
    let (_, mut w) = wire(Personality::ArduPilot, 2);
    w[2].x = 950_000_000;
    let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::ArduPilot)));
    let e = upload(&mut sim, 0, w).unwrap_err();
    assert!(matches!(
        e,
        SimError::Protocol(ProtocolError::Rejected {
            result: MavMissionResult::MAV_MISSION_INVALID_PARAM5_X,
            ..
        })
    ));
}

#[test]
fn clear_and_count_zero_empty_the_mission() {
    for p in [Personality::ArduPilot, Personality::Px4] {
        let (_, w) = wire(p, 3);
        let mut sim = Sim::new(MockVehicle::new(MockConfig::new(p)));
        upload(&mut sim, 0, w.clone()).unwrap();
        let mut c = Clear::new(EP, T);
        sim.run(0, EP, &mut c, BUDGET).result.unwrap();
        assert!(sim.vehicle.mission().items.is_empty());
        upload(&mut sim, 0, w).unwrap();
        upload(&mut sim, 0, Vec::new()).unwrap();
        assert!(sim.vehicle.mission().items.is_empty());
    }
}

#[test]
fn faults_are_reproducible_from_the_seed() {
    let run = |seed| {
        let mut cfg = MockConfig::new(Personality::Px4);
        cfg.faults = Faults {
            loss: 0.2,
            duplicate: 0.1,
            delay: Duration::from_millis(100),
        };
        cfg.seed = seed;
        let mut v = MockVehicle::new(cfg);
        let list = MavMessage::MISSION_REQUEST_LIST(MISSION_REQUEST_LIST_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MISSION,
        });
        (0..50)
            .flat_map(|i| v.on_message(Duration::from_millis(i), 0, GCS, &list))
            .map(|o| o.delay)
            .collect::<Vec<_>>()
    };
    assert_eq!(run(7), run(7));
    assert_ne!(run(7), run(8));
    assert!(run(7).len() < 55 && run(7).len() > 30);
}

#[test]
fn completes_through_loss_duplicates_and_reordering() {
    for p in [Personality::ArduPilot, Personality::Px4] {
        let (m, w) = wire(p, 10);
        let mut cfg = MockConfig::new(p);
        cfg.faults = Faults {
            loss: 0.2,
            duplicate: 0.1,
            delay: Duration::from_millis(300),
        };
        cfg.seed = 42;
        let mut sim = Sim::new(MockVehicle::new(cfg));
        match upload(&mut sim, 0, w) {
            Ok(_) => {}
            // The final ACK was lost: a download settles it.
            Err(SimError::Protocol(ProtocolError::Unconfirmed { .. })) => {
                assert!(compare(&m, &download(&mut sim, p)).is_empty());
            }
            Err(e) => panic!("{p:?}: {e:?}"),
        }
        assert!(compare(&m, &sim.vehicle.mission()).is_empty());
        assert!(sim.vehicle.stats().dropped > 0 && sim.vehicle.stats().duplicated > 0);
    }
}

/// Wire items of a fence or rally list (no home slot), typed.
fn list_wire(
    items: &[crate::mission::raw::RawItem],
    t: MavMissionType,
) -> Vec<MISSION_ITEM_INT_DATA> {
    let list = RawMission {
        firmware: crate::mission::raw::Firmware::Generic,
        home: None,
        items: items.to_vec(),
    };
    let mut w = to_wire(&list, crate::mission::raw::Firmware::Generic, (1, 1)).unwrap();
    for i in &mut w {
        i.mission_type = t;
    }
    w
}

#[test]
fn three_lists_are_kept_apart_through_a_lossy_link() {
    use crate::mission::fence::items::{fence_items, rally_items};
    use crate::mission::fence::raw::{RawCircle, RawFence, RawPolygon, RawRally};
    let fence = RawFence {
        polygons: vec![RawPolygon {
            inclusion: true,
            vertices: vec![
                [-35.0, 149.0],
                [-35.0, 149.01],
                [-34.99, 149.01],
                [-34.99, 149.0],
            ],
        }],
        circles: vec![RawCircle {
            inclusion: false,
            centre: [-34.995, 149.005],
            radius_m: 30.0,
        }],
        breach_return: None,
    };
    let rally = [RawRally {
        lat: -34.996,
        lon: 149.002,
        alt_rel: 40.0,
    }];
    for p in [Personality::ArduPilot, Personality::Px4] {
        let fw = p.firmware();
        let f_items = fence_items(&fence, fw).unwrap();
        let r_items = rally_items(&rally, fw).unwrap();
        let (m, w) = wire(p, 6);
        let mut cfg = MockConfig::new(p);
        cfg.faults = Faults {
            loss: 0.2,
            duplicate: 0.2,
            delay: Duration::ZERO,
        };
        cfg.seed = 9;
        let mut sim = Sim::new(MockVehicle::new(cfg));
        for (t, wire) in [
            (MISSION, w),
            (FENCE, list_wire(&f_items, FENCE)),
            (RALLY, list_wire(&r_items, RALLY)),
        ] {
            let mut up = Upload::new(EP, wire, T).of_type(t);
            match sim.run(0, EP, &mut up, BUDGET).result {
                Ok(_) | Err(SimError::Protocol(ProtocolError::Unconfirmed { .. })) => {}
                Err(e) => panic!("{p:?} {t:?}: {e:?}"),
            }
        }
        assert!(compare(&m, &sim.vehicle.mission()).is_empty(), "{p:?}");
        // Kept as the firmware stores fence and rally items.
        let fw = p.firmware();
        let f_diffs = compare_list(fw, List::Fence, &f_items, &sim.vehicle.fence_list());
        assert!(f_diffs.is_empty(), "{p:?}: {f_diffs:?}");
        let r_diffs = compare_list(fw, List::Rally, &r_items, &sim.vehicle.rally_list());
        assert!(r_diffs.is_empty(), "{p:?}: {r_diffs:?}");
        for (t, list, want) in [
            (FENCE, List::Fence, &f_items),
            (RALLY, List::Rally, &r_items),
        ] {
            let mut d = Download::new(EP, T).of_type(t);
            let got = sim.run(0, EP, &mut d, BUDGET).result.expect("download");
            assert!(got.items.iter().all(|i| i.mission_type == t));
            let back = from_wire(&got.items, crate::mission::raw::Firmware::Generic).items;
            // Through verify's tolerances (PX4 may give back 1e-7 degree less).
            let diffs = compare_list(fw, list, want, &back);
            assert!(diffs.is_empty(), "{p:?} {t:?}: {diffs:?}");
        }
        // Clearing the fence leaves the other two.
        let mut c = Clear::new(EP, T).of_type(FENCE);
        sim.run(0, EP, &mut c, BUDGET).result.expect("clear");
        assert!(sim.vehicle.fence_list().is_empty());
        assert!(compare_list(fw, List::Rally, &r_items, &sim.vehicle.rally_list()).is_empty());
        assert!(compare(&m, &sim.vehicle.mission()).is_empty());
    }
}

#[test]
fn fence_limits_of_each_personality() {
    let vertex = |n: f32| crate::mission::raw::RawItem {
        command: 5001,
        frame: 0,
        params: [n, 0.0, 0.0, 0.0],
        lat: -35.0,
        lon: 149.0,
        alt: 0.0,
        autocontinue: true,
    };
    // ArduPilot: a vertex count above 255 is INVALID_PARAM1.
    let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::ArduPilot)));
    let mut up = Upload::new(EP, list_wire(&[vertex(256.0); 3], FENCE), T).of_type(FENCE);
    let r = sim.run(0, EP, &mut up, BUDGET).result;
    assert!(
        matches!(
            r,
            Err(SimError::Protocol(ProtocolError::Rejected {
                result: MavMissionResult::MAV_MISSION_INVALID_PARAM1,
                ..
            }))
        ),
        "{r:?}"
    );
    // PX4: more than 64 fence items is NO_SPACE.
    let mut sim = Sim::new(MockVehicle::new(MockConfig::new(Personality::Px4)));
    let mut up = Upload::new(EP, list_wire(&[vertex(65.0); 65], FENCE), T).of_type(FENCE);
    let r = sim.run(0, EP, &mut up, BUDGET).result;
    assert!(
        matches!(
            r,
            Err(SimError::Protocol(ProtocolError::Rejected {
                result: MavMissionResult::MAV_MISSION_NO_SPACE,
                ..
            }))
        ),
        "{r:?}"
    );
}
