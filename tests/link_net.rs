//! The tokio driver against the mock runner over real 127.0.0.1 sockets
//! (OS-assigned ports), in-process: both personalities over UDP and TCP,
//! MAVLink 2 signing (unsigned and replayed frames change nothing), and a
//! second ground station refused mid-upload.

use crate::common::link as link_common;

use dhole::link::address::Address;
use dhole::link::error::ProtocolError;
use dhole::link::gcs::driver::{DriverError, GcsConfig, Session};
use dhole::link::gcs::transaction::Timing;
use dhole::link::gcs::verify::compare;
use dhole::link::signing::{Signer, SignerState, SigningKey};
use dhole::link::vehicle::mock::{MockConfig, MockVehicle, Personality};
use dhole::link::vehicle::mock_runner::{serve, MockServer, ServeOptions};
use dhole::link::wire::encode;
use dhole::link::MavMessage;
use dhole::mission::raw::Firmware;
use link_common::mission;
use mavlink::dialects::ardupilotmega::{
    MavMissionResult, MavMissionType, MISSION_CLEAR_ALL_DATA, MISSION_COUNT_DATA,
};
use mavlink::MavHeader;
use std::future::Future;
use std::time::Duration;

const LIMIT: Duration = Duration::from_secs(30);

async fn within<T>(f: impl Future<Output = T>) -> T {
    tokio::time::timeout(LIMIT, f)
        .await
        .expect("test exceeded its time limit")
}

async fn mock(listen: &str, p: Personality, signing: Option<SigningKey>) -> MockServer {
    let addr: Address = listen.parse().unwrap();
    serve(
        &addr,
        MockVehicle::new(MockConfig::new(p)),
        ServeOptions {
            require_signing: signing.is_some(),
            signing,
            ..Default::default()
        },
    )
    .await
    .unwrap()
}

/// The GCS-side address for a mock bound at `server`.
fn gcs_address(server: &MockServer) -> Address {
    match server.address() {
        Address::UdpIn(a) => Address::UdpOut(a.clone()),
        Address::TcpIn(a) => Address::TcpOut(a.clone()),
        other => other.clone(),
    }
}

fn config(server: &MockServer) -> GcsConfig {
    let mut c = GcsConfig::new(gcs_address(server));
    c.timing = Timing {
        timeout: Duration::from_millis(200),
        retries: 5,
    };
    c.wait = Duration::from_secs(3);
    c
}

#[tokio::test]
async fn upload_verify_download_clear_over_udp_and_tcp_for_both_personalities() {
    within(async {
        for p in [Personality::ArduPilot, Personality::Px4] {
            for listen in ["udpin:127.0.0.1:0", "tcpin:127.0.0.1:0"] {
                let server = mock(listen, p, None).await;
                let mut s = Session::open(&config(&server))
                    .await
                    .expect("vehicle found");
                assert_eq!(
                    s.vehicle().firmware,
                    p.firmware(),
                    "firmware from HEARTBEAT.autopilot"
                );
                let m = mission(p.firmware(), 8);
                let up = s.upload(&m, &mut |_| {}).await.expect("upload");
                assert_ne!(up.opaque_id, 0);
                let (back, opaque) = s.download(&mut |_| {}).await.expect("download");
                assert_eq!(opaque, up.opaque_id);
                assert!(
                    compare(&m, &back).is_empty(),
                    "{p:?} {listen}: {:?}",
                    compare(&m, &back)
                );
                assert!(compare(&m, &server.mission()).is_empty());
                s.clear(&mut |_| {}).await.expect("clear");
                assert!(server.mission().items.is_empty());
            }
        }
    })
    .await;
}

#[tokio::test]
async fn target_system_picks_the_vehicle_and_a_missing_one_times_out() {
    within(async {
        let server = mock("udpin:127.0.0.1:0", Personality::Px4, None).await;
        let mut c = config(&server);
        c.target_system = Some(7);
        c.wait = Duration::from_millis(600);
        let t0 = std::time::Instant::now();
        match Session::open(&c).await {
            Err(e @ DriverError::NoVehicle { .. }) => {
                assert!(e.to_string().contains("system 7"), "{e}")
            }
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("system 7 does not exist"),
        }
        assert!(t0.elapsed() < Duration::from_secs(2));
        c.target_system = Some(1);
        assert!(Session::open(&c).await.is_ok());
    })
    .await;
}

const KEY: [u8; 32] = [0x5a; 32];

#[tokio::test]
async fn signing_required_unsigned_upload_changes_nothing_signed_one_does() {
    within(async {
        let server = mock(
            "tcpin:127.0.0.1:0",
            Personality::ArduPilot,
            Some(SigningKey(KEY)),
        )
        .await;
        // Unsigned: the vehicle is heard (its frames are signed, we skip the
        // check without a key) but our COUNT is dropped unread.
        let mut s = Session::open(&config(&server))
            .await
            .expect("vehicle heard");
        let before = server.mission();
        let e = s
            .upload(&mission(Firmware::ArduPilot, 3), &mut |_| {})
            .await
            .unwrap_err();
        assert!(
            matches!(e, DriverError::Protocol(ProtocolError::Timeout { .. })),
            "{e}"
        );
        assert_eq!(
            server.mission(),
            before,
            "an unsigned upload must not change the mission"
        );
        drop(s);
        // A wrong key fares no better.
        let mut c = config(&server);
        c.signing = Some(SigningKey([0x11; 32]));
        let e = Session::open(&c)
            .await
            .err()
            .expect("nothing signed with our key is heard");
        assert!(matches!(e, DriverError::NoVehicle { .. }), "{e}");
        assert_eq!(server.mission(), before);
        // The right key.
        c.signing = Some(SigningKey(KEY));
        let mut s = Session::open(&c).await.expect("vehicle");
        let m = mission(Firmware::ArduPilot, 3);
        s.upload(&m, &mut |_| {}).await.expect("signed upload");
        assert!(compare(&m, &server.mission()).is_empty());
    })
    .await;
}

#[tokio::test]
async fn a_replayed_signed_frame_is_rejected() {
    within(async {
        let server = mock("udpin:127.0.0.1:0", Personality::Px4, Some(SigningKey(KEY))).await;
        let Address::UdpIn(vehicle) = server.address().clone() else {
            panic!()
        };
        let sock = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
        // A legitimately signed MISSION_CLEAR_ALL, recorded by an attacker.
        let signer = Signer::new(&SigningKey(KEY), 0, false, SignerState::default());
        let clear = MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        });
        let header = MavHeader {
            system_id: 255,
            component_id: 190,
            sequence: 0,
        };
        let recorded = encode(header, &clear, Some(&signer)).unwrap();
        tokio::time::sleep(Duration::from_millis(5)).await;
        // Upload a mission with the key (same system, component and link id:
        // the same signing stream, with newer timestamps).
        let mut c = config(&server);
        c.signing = Some(SigningKey(KEY));
        let mut s = Session::open(&c).await.expect("vehicle");
        let m = mission(Firmware::Px4, 4);
        s.upload(&m, &mut |_| {}).await.expect("signed upload");
        // Replay the old frame: its timestamp is older than the stream's.
        sock.send_to(&recorded, vehicle.as_str()).await.unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
        assert!(
            compare(&m, &server.mission()).is_empty(),
            "replayed clear must be ignored"
        );
        // The same message freshly signed from the same socket does work:
        // only the replay was refused.
        let fresh = encode(header, &clear, Some(&signer)).unwrap();
        sock.send_to(&fresh, vehicle.as_str()).await.unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
        assert!(
            server.mission().items.is_empty(),
            "a fresh signed clear is obeyed"
        );
        drop(s);
    })
    .await;
}

/// A signed MISSION_CLEAR_ALL from our GCS's stream (link 0, 255/190),
/// stamped `ahead_10us` past the clock.
fn signed_clear(ahead_10us: u64) -> Vec<u8> {
    let state = SignerState {
        own: dhole::link::signing::clock_10us() + ahead_10us,
        ..Default::default()
    };
    let signer = Signer::new(&SigningKey(KEY), 0, false, state);
    let clear = MavMessage::MISSION_CLEAR_ALL(MISSION_CLEAR_ALL_DATA {
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
    });
    let header = MavHeader {
        system_id: 255,
        component_id: 190,
        sequence: 0,
    };
    encode(header, &clear, Some(&signer)).unwrap()
}

#[tokio::test]
async fn a_frame_from_the_future_neither_acts_nor_locks_the_link() {
    within(async {
        let server = mock(
            "udpin:127.0.0.1:0",
            Personality::ArduPilot,
            Some(SigningKey(KEY)),
        )
        .await;
        let Address::UdpIn(vehicle) = server.address().clone() else {
            panic!()
        };
        let mut c = config(&server);
        c.signing = Some(SigningKey(KEY));
        let m = mission(Firmware::ArduPilot, 3);
        Session::open(&c)
            .await
            .expect("vehicle")
            .upload(&m, &mut |_| {})
            .await
            .expect("signed upload");
        // A correctly signed frame stamped a year ahead, on our stream.
        let year = 365 * 24 * 3600 * 100_000;
        let sock = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
        sock.send_to(&signed_clear(year), vehicle.as_str())
            .await
            .unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
        assert!(
            compare(&m, &server.mission()).is_empty(),
            "a frame from the future is not obeyed"
        );
        // The next upload, with timestamps from our clock, still works.
        let m2 = mission(Firmware::ArduPilot, 5);
        Session::open(&c)
            .await
            .expect("vehicle after the future frame")
            .upload(&m2, &mut |_| {})
            .await
            .expect("upload after the future frame");
        assert!(compare(&m2, &server.mission()).is_empty());
    })
    .await;
}

#[tokio::test]
async fn a_replay_to_a_restarted_mock_is_rejected() {
    within(async {
        let dir = tempfile::tempdir().unwrap();
        let state_file = dir.path().join("vehicle.signing");
        let start = |state: SignerState| {
            let path = state_file.clone();
            let addr: Address = "udpin:127.0.0.1:0".parse().unwrap();
            async move {
                serve(
                    &addr,
                    MockVehicle::new(MockConfig::new(Personality::Px4)),
                    ServeOptions {
                        require_signing: true,
                        signing: Some(SigningKey(KEY)),
                        signing_state: Some(state),
                        on_signing_state: Some(Box::new(move |st: &SignerState| {
                            st.save(&path).unwrap()
                        })),
                        ..Default::default()
                    },
                )
                .await
                .unwrap()
            }
        };
        let first = start(SignerState::default()).await;
        let Address::UdpIn(vehicle) = first.address().clone() else {
            panic!()
        };
        let mut c = config(&first);
        c.signing = Some(SigningKey(KEY));
        let m = mission(Firmware::Px4, 3);
        Session::open(&c)
            .await
            .expect("vehicle")
            .upload(&m, &mut |_| {})
            .await
            .expect("signed upload");
        // A signed clear the vehicle obeys; an attacker records it.
        let recorded = signed_clear(0);
        let sock = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
        sock.send_to(&recorded, vehicle.as_str()).await.unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
        assert!(first.mission().items.is_empty(), "the clear was obeyed");
        drop(first);
        // Restarted from its state file, the vehicle gets a new mission...
        let state = SignerState::load(&state_file).unwrap();
        assert!(!state.streams.is_empty(), "the streams were persisted");
        let second = start(state).await;
        let Address::UdpIn(vehicle) = second.address().clone() else {
            panic!()
        };
        let mut c = config(&second);
        c.signing = Some(SigningKey(KEY));
        Session::open(&c)
            .await
            .expect("vehicle after restart")
            .upload(&m, &mut |_| {})
            .await
            .expect("signed upload after restart");
        // ...and the recorded clear, replayed, changes nothing.
        sock.send_to(&recorded, vehicle.as_str()).await.unwrap();
        tokio::time::sleep(Duration::from_millis(300)).await;
        assert!(
            compare(&m, &second.mission()).is_empty(),
            "a replay after a restart must be refused"
        );
    })
    .await;
}

#[tokio::test]
async fn second_gcs_mid_upload_is_denied_by_ardupilot() {
    within(async {
        let server = mock("udpin:127.0.0.1:0", Personality::ArduPilot, None).await;
        let a = Session::open(&config(&server)).await.expect("GCS A");
        // GCS A announces a mission and then goes quiet mid-transfer.
        a.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 5,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }))
        .await
        .unwrap();
        tokio::time::sleep(Duration::from_millis(100)).await;
        let mut c = config(&server);
        c.own_system = 254;
        c.busy_retries = 0;
        let mut b = Session::open(&c).await.expect("GCS B");
        let e = b
            .upload(&mission(Firmware::ArduPilot, 2), &mut |_| {})
            .await
            .unwrap_err();
        match &e {
            DriverError::Protocol(ProtocolError::Rejected {
                result: MavMissionResult::MAV_MISSION_DENIED,
                ..
            }) => {}
            other => panic!("expected DENIED, got {other}"),
        }
        assert!(e.to_string().contains("another ground station"), "{e}");
        assert_eq!(server.stats().denied, 1);
    })
    .await;
}

#[tokio::test]
async fn a_busy_vehicle_is_asked_again_until_it_takes_the_upload() {
    within(async {
        let server = mock("udpin:127.0.0.1:0", Personality::ArduPilot, None).await;
        let a = Session::open(&config(&server)).await.expect("GCS A");
        // GCS A starts an upload and goes quiet: ArduPilot denies others
        // until it cancels A's upload, 8 s after A's last message.
        a.send(&MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
            count: 5,
            target_system: 1,
            target_component: 1,
            mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
            opaque_id: 0,
        }))
        .await
        .unwrap();
        tokio::time::sleep(Duration::from_millis(100)).await;
        let mut c = config(&server);
        c.own_system = 254;
        let mut b = Session::open(&c).await.expect("GCS B");
        let m = mission(Firmware::ArduPilot, 2);
        let mut busy = 0;
        b.upload(&m, &mut |e| {
            if matches!(e, dhole::link::gcs::transaction::Event::Busy { .. }) {
                busy += 1;
            }
        })
        .await
        .expect("taken once A's upload is cancelled");
        assert!(busy >= 1 && server.stats().denied >= 1, "{busy}");
        assert!(compare(&m, &server.mission()).is_empty());
    })
    .await;
}

/// A vehicle that only understands MAVLink 1 (as pymavlink does without
/// MAVLINK20=1): the ground station must switch to MAVLink 1 to be heard.
#[tokio::test]
async fn a_mavlink1_only_vehicle_is_answered_in_mavlink1() {
    use mavlink::dialects::ardupilotmega::{
        MavAutopilot, MavModeFlag, MavState, MavType, HEARTBEAT_DATA, MISSION_ACK_DATA,
    };
    use mavlink::{MavlinkReader, MavlinkVersion};
    within(async {
        let vehicle = tokio::net::UdpSocket::bind("127.0.0.1:0").await.unwrap();
        let port = vehicle.local_addr().unwrap().port();
        let mut c = GcsConfig::new(format!("udpout:127.0.0.1:{port}").parse().unwrap());
        c.timing = Timing {
            timeout: Duration::from_millis(200),
            retries: 5,
        };
        c.wait = Duration::from_secs(3);
        let gcs = tokio::spawn(async move {
            let mut s = Session::open(&c).await?;
            s.clear(&mut |_| {}).await
        });
        let v1 = |msg: &MavMessage| {
            let mut out = Vec::new();
            mavlink::write_versioned_msg(
                &mut out,
                MavlinkVersion::V1,
                MavHeader {
                    system_id: 1,
                    component_id: 1,
                    sequence: 0,
                },
                msg,
            )
            .unwrap();
            out
        };
        let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_STANDBY,
            mavlink_version: 3,
        });
        let mut buf = vec![0u8; 2048];
        let mut cleared = false;
        while !cleared {
            let (n, from) = vehicle.recv_from(&mut buf).await.unwrap();
            vehicle.send_to(&v1(&hb), from).await.unwrap();
            // Only MAVLink 1 frames are understood here.
            let mut reader = MavlinkReader::new(&buf[..n]);
            while let Ok((_, msg)) = reader.read_message::<MavMessage>(MavlinkVersion::V1) {
                if let MavMessage::MISSION_CLEAR_ALL(_) = msg {
                    let ack = MavMessage::MISSION_ACK(MISSION_ACK_DATA {
                        target_system: 255,
                        target_component: 190,
                        mavtype: MavMissionResult::MAV_MISSION_ACCEPTED,
                        ..Default::default()
                    });
                    vehicle.send_to(&v1(&ack), from).await.unwrap();
                    cleared = true;
                }
            }
        }
        gcs.await.unwrap().expect("clear over MAVLink 1");
    })
    .await;
}
