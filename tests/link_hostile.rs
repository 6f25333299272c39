//! The link against a hostile or broken vehicle, in-process over
//! 127.0.0.1 (OS-assigned ports): a vehicle that announces more items
//! than a mission holds is refused at once, one that answers slowly
//! enough to keep every per-item retry alive still meets the download's
//! overall deadline, and the mock's signing state reaches its file before
//! the ACK that accepts an upload (so a replay after a restart is
//! refused).

use crate::common::link as link_common;

use dhole::link::address::Address;
use dhole::link::error::ProtocolError;
use dhole::link::gcs::driver::{DriverError, GcsConfig, Session};
use dhole::link::gcs::transaction::Timing;
use dhole::link::signing::{clock_10us, SignerState, SigningKey};
use dhole::link::vehicle::mock::{MockConfig, MockVehicle, Personality};
use dhole::link::vehicle::mock_runner::{serve, ServeOptions};
use dhole::link::wire::{decode_datagram, encode};
use dhole::link::MavMessage;
use dhole::mission::raw::Firmware;
use link_common::mission;
use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavFrame, MavModeFlag, MavState, MavType, HEARTBEAT_DATA, MISSION_COUNT_DATA,
    MISSION_ITEM_INT_DATA,
};
use mavlink::MavHeader;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::net::UdpSocket;

const LIMIT: Duration = Duration::from_secs(60);

/// A vehicle that announces `count` items and sends item N only on the
/// `every`-th request for it. Returns its address and how many item
/// requests it got.
async fn stingy_vehicle(count: u16, every: u32) -> (String, Arc<AtomicU32>) {
    let sock = UdpSocket::bind("127.0.0.1:0").await.unwrap();
    let addr = sock.local_addr().unwrap().to_string();
    let requests = Arc::new(AtomicU32::new(0));
    let seen = requests.clone();
    tokio::spawn(async move {
        let mut asks: HashMap<u16, u32> = HashMap::new();
        let mut seq = 0u8;
        let mut buf = vec![0u8; 2048];
        loop {
            let Ok((n, peer)) = sock.recv_from(&mut buf).await else {
                return;
            };
            let mut out = vec![MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_QUADROTOR,
                autopilot: MavAutopilot::MAV_AUTOPILOT_GENERIC,
                base_mode: MavModeFlag::empty(),
                system_status: MavState::MAV_STATE_STANDBY,
                mavlink_version: 3,
            })];
            for (_, msg) in decode_datagram(&buf[..n], None) {
                match msg {
                    MavMessage::MISSION_REQUEST_LIST(r) => {
                        out.push(MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
                            count,
                            target_system: 255,
                            target_component: 190,
                            mission_type: r.mission_type,
                            opaque_id: 0,
                        }))
                    }
                    MavMessage::MISSION_REQUEST_INT(r) => {
                        seen.fetch_add(1, Ordering::SeqCst);
                        let k = asks.entry(r.seq).or_insert(0);
                        *k += 1;
                        if (*k).is_multiple_of(every) {
                            out.push(MavMessage::MISSION_ITEM_INT(MISSION_ITEM_INT_DATA {
                                seq: r.seq,
                                target_system: 255,
                                target_component: 190,
                                command:
                                    mavlink::dialects::ardupilotmega::MavCmd::MAV_CMD_NAV_WAYPOINT,
                                frame: MavFrame::MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                x: 473_977_420 + i32::from(r.seq),
                                y: 85_455_940,
                                z: 20.0,
                                autocontinue: 1,
                                mission_type: r.mission_type,
                                ..Default::default()
                            }));
                        }
                    }
                    _ => {}
                }
            }
            for m in out {
                let h = MavHeader {
                    system_id: 1,
                    component_id: 1,
                    sequence: seq,
                };
                seq = seq.wrapping_add(1);
                let bytes = encode(h, &m, None).unwrap();
                let _ = sock.send_to(&bytes, peer).await;
            }
        }
    });
    (addr, requests)
}

fn gcs(addr: &str, timeout_ms: u64) -> GcsConfig {
    let mut c = GcsConfig::new(format!("udpout:{addr}").parse::<Address>().unwrap());
    c.timing = Timing {
        timeout: Duration::from_millis(timeout_ms),
        retries: 5,
    };
    c.wait = Duration::from_secs(5);
    c
}

#[tokio::test]
async fn a_count_above_the_item_limit_is_refused_before_any_item_is_asked_for() {
    tokio::time::timeout(LIMIT, async {
        let (addr, requests) = stingy_vehicle(65_535, 1).await;
        let mut s = Session::open(&gcs(&addr, 200)).await.expect("vehicle");
        let t0 = std::time::Instant::now();
        let e = s.download(&mut |_| {}).await.unwrap_err();
        assert!(
            matches!(
                e,
                DriverError::Protocol(ProtocolError::TooManyItems {
                    count: 65_535,
                    limit: 65_534
                })
            ),
            "{e}"
        );
        assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());
        assert_eq!(requests.load(Ordering::SeqCst), 0);
    })
    .await
    .expect("test exceeded its time limit");
}

#[tokio::test]
async fn a_download_kept_alive_item_by_item_still_meets_its_deadline() {
    tokio::time::timeout(LIMIT, async {
        // 30 items, each sent on the sixth request: 5 timeouts per item,
        // 150 in all, past the deadline of 40 + 2 x 30 = 100 timeouts,
        // while no single item runs out of retries.
        let (addr, _) = stingy_vehicle(30, 6).await;
        let mut s = Session::open(&gcs(&addr, 20)).await.expect("vehicle");
        let t0 = std::time::Instant::now();
        let e = s.download(&mut |_| {}).await.unwrap_err();
        match &e {
            DriverError::Protocol(ProtocolError::Deadline {
                count: 30, done, ..
            }) => assert!(*done < 30, "{e}"),
            other => panic!("expected the deadline, got {other}"),
        }
        assert!(e.to_string().contains("deadline of 2 s"), "{e}");
        let took = t0.elapsed();
        assert!(
            took >= Duration::from_secs(2) && took < Duration::from_secs(10),
            "{took:?}"
        );
        // The same vehicle answering every other request downloads (2
        // timeouts per item would be 60 + 40 in all, within the 100).
        let (addr, _) = stingy_vehicle(30, 2).await;
        let mut s = Session::open(&gcs(&addr, 20)).await.expect("vehicle");
        let (got, _) = s.download(&mut |_| {}).await.expect("download");
        assert_eq!(got.items.len(), 30);
    })
    .await
    .expect("test exceeded its time limit");
}

const KEY: [u8; 32] = [0x5a; 32];

#[tokio::test]
async fn the_signing_state_is_saved_before_an_upload_is_acknowledged() {
    tokio::time::timeout(LIMIT, async {
        let saved: Arc<Mutex<Option<SignerState>>> = Arc::new(Mutex::new(None));
        let keep = saved.clone();
        let addr: Address = "udpin:127.0.0.1:0".parse().unwrap();
        let server = serve(
            &addr,
            MockVehicle::new(MockConfig::new(Personality::ArduPilot)),
            ServeOptions {
                require_signing: true,
                signing: Some(SigningKey(KEY)),
                signing_state: Some(SignerState::default()),
                on_signing_state: Some(Box::new(move |st: &SignerState| {
                    *keep.lock().unwrap() = Some(st.clone());
                })),
                ..Default::default()
            },
        )
        .await
        .unwrap();
        let Address::UdpIn(a) = server.address().clone() else {
            panic!()
        };
        let mut c = GcsConfig::new(Address::UdpOut(a));
        c.signing = Some(SigningKey(KEY));
        let mut s = Session::open(&c).await.expect("vehicle");
        // Five uploads in a row: the mock's 50 ms save tick could land
        // between an upload's frames and its ACK once by luck, not five
        // times.
        for n in 1..=5 {
            let t0 = clock_10us();
            s.upload(&mission(Firmware::ArduPilot, n), &mut |_| {})
                .await
                .expect("signed upload");
            let state = saved.lock().unwrap().clone().expect("a saved state");
            let ours = state
                .streams
                .iter()
                .filter(|((_, sys, _), _)| *sys == 255)
                .map(|(_, t)| *t)
                .max();
            assert!(
                ours.is_some_and(|t| t >= t0),
                "upload {n}: the saved stream is {ours:?}, the upload began at {t0}"
            );
        }
    })
    .await
    .expect("test exceeded its time limit");
}
