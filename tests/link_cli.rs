//! The real `dhole` binary against `dhole mock-autopilot` on 127.0.0.1
//! (OS-assigned ports), each command under a time limit: upload + verify for
//! both personalities over UDP and TCP, a lossy link, a rejected item, no
//! vehicle, download, clear, signing, and serial over a socat pty pair.

use crate::common::link as link_common;
use crate::common::text;

use dhole::link::gcs::verify::{compare, compare_list};
use dhole::link::storage::List;
use dhole::mission::raw::{Firmware, RawMission};
use dhole::mission::{read_raw_mission, write_raw_mission};
use link_common::{mission, Mock};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const LIMIT: Duration = Duration::from_secs(30);

fn mock(args: &[&str]) -> Mock {
    link_common::mock(args)
}

/// Run `dhole ARGS` to completion within LIMIT.
fn dhole(args: &[&str]) -> Output {
    crate::common::output_within(crate::common::dhole().args(args), LIMIT)
}

fn code(o: &Output) -> i32 {
    o.status.code().unwrap_or(-1)
}

fn mission_file(dir: &Path, name: &str, m: &RawMission) -> PathBuf {
    let p = dir.join(name);
    write_raw_mission(&p, m).expect("write mission file");
    p
}

const FAST: [&str; 4] = ["--timeout-ms", "250", "--wait-ms", "3000"];

fn upload(file: &Path, connect: &str, extra: &[&str]) -> Output {
    let mut args = vec![
        "upload",
        file.to_str().unwrap(),
        "--connect",
        connect,
        "--verify",
    ];
    args.extend(FAST);
    args.extend(extra);
    dhole(&args)
}

#[test]
fn upload_and_verify_both_personalities_over_udp_and_tcp() {
    let dir = tempfile::tempdir().unwrap();
    for (fw, name) in [(Firmware::ArduPilot, "ardupilot"), (Firmware::Px4, "px4")] {
        let file = mission_file(dir.path(), &format!("{name}.plan"), &mission(fw, 12));
        for listen in ["udpin:127.0.0.1:0", "tcpin:127.0.0.1:0"] {
            let m = mock(&["--listen", listen, "--firmware", name]);
            let out = upload(&file, &m.connect, &[]);
            assert_eq!(code(&out), 0, "{name} {listen}: {}", text(&out));
            let t = text(&out);
            assert!(
                t.contains("verified: the vehicle holds the 14 items sent"),
                "{t}"
            );
            assert!(t.contains("opaque_id"), "{t}");
            assert!(
                t.contains(&format!("MAV_AUTOPILOT {}", fw.mav_autopilot())),
                "{t}"
            );
        }
    }
}

#[test]
fn twenty_percent_loss_and_ten_percent_duplicates_still_complete() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["ardupilot", "px4"] {
        let fw = if name == "px4" {
            Firmware::Px4
        } else {
            Firmware::ArduPilot
        };
        let file = mission_file(dir.path(), &format!("{name}.waypoints"), &mission(fw, 15));
        let m = mock(&[
            "--listen",
            "udpin:127.0.0.1:0",
            "--firmware",
            name,
            "--loss",
            "0.2",
            "--duplicate",
            "0.1",
            "--delay-ms",
            "40",
            "--seed",
            "11",
        ]);
        let out = upload(&file, &m.connect, &["--retries", "12"]);
        assert_eq!(code(&out), 0, "{name}: {}", text(&out));
        assert!(text(&out).contains("verified"), "{}", text(&out));
    }
}

#[test]
fn a_rejected_item_gives_the_result_name_exit_1_and_the_partial_warning() {
    let dir = tempfile::tempdir().unwrap();
    let file = mission_file(dir.path(), "m.plan", &mission(Firmware::ArduPilot, 5));
    let m = mock(&[
        "--listen",
        "udpin:127.0.0.1:0",
        "--reject-seq",
        "3",
        "--result",
        "MAV_MISSION_INVALID_PARAM5_X",
    ]);
    let out = upload(&file, &m.connect, &[]);
    assert_eq!(code(&out), 1, "{}", text(&out));
    let t = text(&out);
    assert!(t.contains("MAV_MISSION_INVALID_PARAM5_X"), "{t}");
    assert!(t.contains("partial"), "{t}");
}

#[test]
fn no_vehicle_exits_3_within_the_wait() {
    let dir = tempfile::tempdir().unwrap();
    let file = mission_file(dir.path(), "m.plan", &mission(Firmware::Px4, 2));
    // A port nobody answers on: bind one, note it, keep it silent.
    let silent = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = format!("udpout:{}", silent.local_addr().unwrap());
    let t0 = Instant::now();
    let out = dhole(&[
        "upload",
        file.to_str().unwrap(),
        "--connect",
        &addr,
        "--wait-ms",
        "700",
    ]);
    assert_eq!(code(&out), 3, "{}", text(&out));
    assert!(text(&out).contains("no vehicle"), "{}", text(&out));
    assert!(t0.elapsed() < Duration::from_secs(5), "{:?}", t0.elapsed());
    // TCP with no listener: refused at once, also exit 3.
    let closed = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = closed.local_addr().unwrap().port();
    drop(closed);
    let out = dhole(&[
        "clear",
        "--connect",
        &format!("tcpout:127.0.0.1:{port}"),
        "--wait-ms",
        "700",
    ]);
    assert_eq!(code(&out), 3, "{}", text(&out));
}

#[test]
fn bad_addresses_and_files_exit_2() {
    let out = dhole(&["clear", "--connect", "udp:127.0.0.1:1"]);
    assert_eq!(code(&out), 2, "{}", text(&out));
    let out = dhole(&[
        "upload",
        "/nonexistent/m.plan",
        "--connect",
        "udpout:127.0.0.1:9",
    ]);
    assert_eq!(code(&out), 2, "{}", text(&out));
    let out = dhole(&["download", "--connect", "udpout:127.0.0.1:9", "-o", "x.txt"]);
    assert_eq!(code(&out), 2, "{}", text(&out));
    let out = dhole(&[
        "mock-autopilot",
        "--listen",
        "udpin:127.0.0.1:0",
        "--loss",
        "1.5",
    ]);
    assert_eq!(code(&out), 2, "{}", text(&out));
}

#[test]
fn download_returns_what_was_uploaded_and_clear_empties_it() {
    let dir = tempfile::tempdir().unwrap();
    for (fw, name) in [(Firmware::ArduPilot, "ardupilot"), (Firmware::Px4, "px4")] {
        let sent = mission(fw, 7);
        let file = mission_file(dir.path(), &format!("{name}-up.plan"), &sent);
        let store = dir.path().join(format!("{name}-store.plan"));
        let m = mock(&[
            "--listen",
            "tcpin:127.0.0.1:0",
            "--firmware",
            name,
            "--store",
            store.to_str().unwrap(),
        ]);
        let out = upload(&file, &m.connect, &[]);
        assert_eq!(code(&out), 0, "{}", text(&out));
        for ext in ["plan", "waypoints"] {
            let back = dir.path().join(format!("{name}-back.{ext}"));
            let mut args = vec![
                "download",
                "--connect",
                &m.connect,
                "-o",
                back.to_str().unwrap(),
            ];
            args.extend(FAST);
            let out = dhole(&args);
            assert_eq!(code(&out), 0, "{}", text(&out));
            let got = read_raw_mission(&back).expect("downloaded file reads back");
            assert_eq!(got.items.len(), sent.items.len());
            // A .waypoints file does not say which firmware it came from:
            // the items are compared as the vehicle under test stores them.
            let diff = compare_list(fw, List::Mission, &sent.items, &got.items);
            assert!(diff.is_empty(), "{name} {ext}: {diff:?}");
            assert_eq!(
                got.items.iter().map(|i| i.command).collect::<Vec<_>>(),
                sent.items.iter().map(|i| i.command).collect::<Vec<_>>()
            );
        }
        let stored = read_raw_mission(&store).expect("--store file");
        assert!(compare(&sent, &stored).is_empty());
        let mut args = vec!["clear", "--connect", &m.connect];
        args.extend(FAST);
        let out = dhole(&args);
        assert_eq!(code(&out), 0, "{}", text(&out));
        assert!(read_raw_mission(&store)
            .expect("store after clear")
            .items
            .is_empty());
        let back = dir.path().join(format!("{name}-empty.plan"));
        let mut args = vec![
            "download",
            "--connect",
            &m.connect,
            "-o",
            back.to_str().unwrap(),
        ];
        args.extend(FAST);
        assert_eq!(code(&dhole(&args)), 0);
        assert!(read_raw_mission(&back).unwrap().items.is_empty());
    }
}

#[test]
fn signing_required_unsigned_upload_leaves_the_store_alone_signed_one_changes_it() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("mission.key");
    std::fs::write(
        &key,
        "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff\n",
    )
    .unwrap();
    let store = dir.path().join("store.plan");
    let first = mission(Firmware::ArduPilot, 3);
    let file = mission_file(dir.path(), "first.plan", &first);
    let m = mock(&[
        "--listen",
        "tcpin:127.0.0.1:0",
        "--signing-key",
        key.to_str().unwrap(),
        "--require-signing",
        "--store",
        store.to_str().unwrap(),
    ]);
    let k = key.to_str().unwrap();
    let out = upload(&file, &m.connect, &["--signing-key", k]);
    assert_eq!(code(&out), 0, "{}", text(&out));
    let before = std::fs::read(&store).expect("store written");
    // Unsigned: the vehicle ignores us; the mission stays as it was.
    let second = mission_file(dir.path(), "second.plan", &mission(Firmware::ArduPilot, 9));
    let out = upload(&second, &m.connect, &["--retries", "2"]);
    assert_eq!(code(&out), 3, "{}", text(&out));
    assert_eq!(
        std::fs::read(&store).unwrap(),
        before,
        "unsigned upload changed the stored mission"
    );
    // A key file in the wrong format is bad input.
    let bad = dir.path().join("bad.key");
    std::fs::write(&bad, "not a key").unwrap();
    let out = upload(
        &second,
        &m.connect,
        &["--signing-key", bad.to_str().unwrap()],
    );
    assert_eq!(code(&out), 2, "{}", text(&out));
    // Signed: accepted.
    let out = upload(&second, &m.connect, &["--signing-key", k]);
    assert_eq!(code(&out), 0, "{}", text(&out));
    assert_eq!(read_raw_mission(&store).unwrap().items.len(), 11);
}

#[test]
fn serial_over_a_socat_pty_pair() {
    if Command::new("socat")
        .arg("-V")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_err()
    {
        link_common::tool_missing(
            "serial_over_a_socat_pty_pair: socat is not installed (apt-get install socat)",
        );
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("vehicle"), dir.path().join("gcs"));
    let mut socat = Command::new("socat")
        .arg(format!("pty,raw,echo=0,link={}", a.display()))
        .arg(format!("pty,raw,echo=0,link={}", b.display()))
        .stderr(Stdio::null())
        .spawn()
        .expect("socat");
    let t0 = Instant::now();
    while !(a.exists() && b.exists()) {
        assert!(t0.elapsed() < Duration::from_secs(5), "socat made no ptys");
        std::thread::sleep(Duration::from_millis(20));
    }
    let file = mission_file(dir.path(), "m.plan", &mission(Firmware::Px4, 6));
    let result = std::panic::catch_unwind(|| {
        let m = mock(&[
            "--listen",
            &format!("serial:{}:57600", a.display()),
            "--firmware",
            "px4",
        ]);
        let out = upload(&file, &format!("serial:{}:57600", b.display()), &[]);
        assert_eq!(code(&out), 0, "{}", text(&out));
        assert!(text(&out).contains("verified"), "{}", text(&out));
        drop(m);
    });
    let _ = socat.kill();
    let _ = socat.wait();
    if let Err(e) = result {
        std::panic::resume_unwind(e);
    }
}

#[test]
fn a_second_ground_station_mid_upload_is_told_denied() {
    use dhole::link::wire::encode;
    use dhole::link::MavMessage;
    use mavlink::dialects::ardupilotmega::{MavMissionType, MISSION_COUNT_DATA};
    let dir = tempfile::tempdir().unwrap();
    let file = mission_file(dir.path(), "m.plan", &mission(Firmware::ArduPilot, 3));
    let m = mock(&["--listen", "udpin:127.0.0.1:0"]);
    // Ground station A (system 250) starts an upload and says no more.
    let a = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let count = MavMessage::MISSION_COUNT(MISSION_COUNT_DATA {
        count: 10,
        target_system: 1,
        target_component: 1,
        mission_type: MavMissionType::MAV_MISSION_TYPE_MISSION,
        opaque_id: 0,
    });
    let header = mavlink::MavHeader {
        system_id: 250,
        component_id: 190,
        sequence: 0,
    };
    a.send_to(
        &encode(header, &count, None).unwrap(),
        m.connect.trim_start_matches("udpout:"),
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let out = upload(&file, &m.connect, &["--busy-retries", "0"]);
    assert_eq!(code(&out), 1, "{}", text(&out));
    let t = text(&out);
    assert!(
        t.contains("MAV_MISSION_DENIED") && t.contains("another ground station"),
        "{t}"
    );
    // With the default retries dhole waits, asks again, and gets through
    // once ArduPilot has cancelled A's stalled upload (8 s after A's
    // last message).
    a.send_to(
        &encode(header, &count, None).unwrap(),
        m.connect.trim_start_matches("udpout:"),
    )
    .unwrap();
    std::thread::sleep(Duration::from_millis(100));
    let out = upload(&file, &m.connect, &[]);
    let t = text(&out);
    assert_eq!(code(&out), 0, "{t}");
    assert!(
        t.contains("the vehicle is busy (MAV_MISSION_DENIED)"),
        "{t}"
    );
    assert!(t.contains("verified"), "{t}");
}

#[test]
fn gcs_listening_on_udpin_finds_a_vehicle_sending_to_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = mission_file(dir.path(), "m.plan", &mission(Firmware::Px4, 4));
    // Pick a free port, then let the vehicle send to it (as PX4 SITL sends to 14540).
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let _m = mock(&[
        "--listen",
        &format!("udpout:127.0.0.1:{port}"),
        "--firmware",
        "px4",
    ]);
    let out = upload(&file, &format!("udpin:127.0.0.1:{port}"), &[]);
    assert_eq!(code(&out), 0, "{}", text(&out));
    assert!(text(&out).contains("verified"), "{}", text(&out));
}

/// The user's path: plan the paper's mission, upload plan.json with
/// --verify to both personalities (clean and lossy), download, compare.
#[test]
fn planned_mission_uploads_verifies_and_downloads_for_both_personalities() {
    let dir = tempfile::tempdir().unwrap();
    let mission = concat!(env!("CARGO_MANIFEST_DIR"), "/missions/paper.toml");
    let out = dhole(&[
        "plan",
        mission,
        "--out",
        dir.path().to_str().unwrap(),
        "--quiet",
        "--no-render",
    ]);
    // Exit 1 only means the plan breaks a vehicle limit; it is still written.
    assert!(matches!(code(&out), 0 | 1), "{}", text(&out));
    let plan = dir.path().join("plan.json");
    let planned = read_raw_mission(&plan).expect("plan.json holds a mission");
    assert!(planned.items.len() >= 3);
    for name in ["ardupilot", "px4"] {
        for faults in [
            &[][..],
            &[
                "--loss",
                "0.15",
                "--duplicate",
                "0.1",
                "--delay-ms",
                "30",
                "--seed",
                "5",
            ][..],
        ] {
            let m = mock(
                &[
                    &["--listen", "udpin:127.0.0.1:0", "--firmware", name][..],
                    faults,
                ]
                .concat(),
            );
            let out = upload(&plan, &m.connect, &["--retries", "10"]);
            assert_eq!(code(&out), 0, "{name} {faults:?}: {}", text(&out));
            let back = dir.path().join(format!("{name}.plan"));
            let mut args = vec![
                "download",
                "--connect",
                &m.connect,
                "-o",
                back.to_str().unwrap(),
                "--retries",
                "10",
            ];
            args.extend(FAST);
            let out = dhole(&args);
            assert_eq!(code(&out), 0, "{}", text(&out));
            let got = read_raw_mission(&back).unwrap();
            assert!(
                compare(&planned, &got).is_empty(),
                "{name}: {:?}",
                compare(&planned, &got)
            );
        }
    }
}

#[test]
fn a_lost_final_ack_is_settled_by_download() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["ardupilot", "px4"] {
        let fw = if name == "px4" {
            Firmware::Px4
        } else {
            Firmware::ArduPilot
        };
        let file = mission_file(dir.path(), &format!("{name}.plan"), &mission(fw, 4));
        let m = mock(&[
            "--listen",
            "udpin:127.0.0.1:0",
            "--firmware",
            name,
            "--lose-final-ack",
        ]);
        // No --verify: the lost verdict alone makes dhole download and compare.
        let mut args = vec![
            "upload",
            file.to_str().unwrap(),
            "--connect",
            &m.connect,
            "--retries",
            "2",
        ];
        args.extend(FAST);
        let out = dhole(&args);
        assert_eq!(code(&out), 0, "{name}: {}", text(&out));
        let t = text(&out);
        match name {
            // ArduPilot answers the repeated last item with MAV_MISSION_ERROR.
            "ardupilot" => assert!(
                t.contains("confirmed by download") && t.contains("MAV_MISSION_ERROR"),
                "{t}"
            ),
            // PX4 re-sends its ACK for a repeated last item.
            _ => assert!(
                t.contains("uploaded 6 items") && !t.contains("confirmed by download"),
                "{t}"
            ),
        }
    }
}

/// `text` with row `row` (0 = home) field `field` (0-based) of a
/// .waypoints file replaced by `value`.
fn with_field(text: &str, row: usize, field: usize, value: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let mut f: Vec<String> = lines[row + 1].split('\t').map(str::to_string).collect();
    f[field] = value.to_string();
    lines[row + 1] = f.join("\t");
    lines.join("\n") + "\n"
}

#[test]
fn nan_or_null_positions_are_refused_before_the_link_and_the_vehicle_keeps_its_mission() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store.plan");
    let m = mock(&[
        "--listen",
        "udpin:127.0.0.1:0",
        "--store",
        store.to_str().unwrap(),
    ]);
    let good = mission_file(
        dir.path(),
        "good.waypoints",
        &mission(Firmware::ArduPilot, 3),
    );
    assert_eq!(code(&upload(&good, &m.connect, &[])), 0);
    let before = std::fs::read(&store).expect("store written");
    let wpl = std::fs::read_to_string(&good).unwrap();
    let plan_file = mission_file(dir.path(), "good.plan", &mission(Firmware::ArduPilot, 3));
    let plan = std::fs::read_to_string(&plan_file).unwrap();
    let mut cases: Vec<(String, String, &str)> = Vec::new();
    // .waypoints: item 2 (row 2) latitude, longitude, altitude as nan.
    for (field, name) in [(8, "LATITUDE"), (9, "LONGITUDE"), (10, "ALTITUDE")] {
        cases.push((
            format!("nan-{field}.waypoints"),
            with_field(&wpl, 2, field, "nan"),
            name,
        ));
    }
    // .plan: the second item's latitude, longitude, altitude as null.
    let doc: serde_json::Value = serde_json::from_str(&plan).unwrap();
    for (k, name) in [(4, "latitude"), (5, "longitude"), (6, "altitude")] {
        let mut d = doc.clone();
        d["mission"]["items"][1]["params"][k] = serde_json::Value::Null;
        cases.push((format!("null-{k}.plan"), d.to_string(), name));
    }
    for (name, body, field) in cases {
        let path = dir.path().join(&name);
        std::fs::write(&path, body).unwrap();
        let out = upload(&path, &m.connect, &[]);
        let t = text(&out);
        assert_eq!(code(&out), 2, "{name}: {t}");
        assert!(
            t.contains(&name) && t.contains("item 2") && t.contains(field) && t.contains("NaN"),
            "{name}: {t}"
        );
        assert!(!t.contains("vehicle:"), "{name}: a link was opened: {t}");
        assert_eq!(
            std::fs::read(&store).unwrap(),
            before,
            "{name} changed the vehicle"
        );
    }
}

#[test]
fn verify_fails_on_a_vehicle_that_stores_another_param1_or_param2() {
    let dir = tempfile::tempdir().unwrap();
    let file = mission_file(dir.path(), "m.plan", &mission(Firmware::ArduPilot, 3));
    for (alter, field) in [("1=30", "param1"), ("2=50", "param2")] {
        for fw in ["ardupilot", "px4"] {
            let m = mock(&[
                "--listen",
                "udpin:127.0.0.1:0",
                "--firmware",
                fw,
                "--alter-param",
                alter,
            ]);
            let out = upload(&file, &m.connect, &[]);
            let t = text(&out);
            assert_eq!(code(&out), 1, "{fw} {alter}: {t}");
            // The first waypoint is item 2, as `dhole check` numbers it.
            assert!(
                t.contains(&format!("mismatch: item 2: {field} is")),
                "{fw} {alter}: {t}"
            );
            assert!(t.contains("verify failed"), "{t}");
        }
    }
}

#[test]
fn a_huge_signing_key_file_is_refused_by_size() {
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("huge.key");
    std::fs::write(&key, vec![b'0'; 10_000]).unwrap();
    let file = mission_file(dir.path(), "m.plan", &mission(Firmware::ArduPilot, 1));
    let out = upload(
        &file,
        "udpout:127.0.0.1:9",
        &["--signing-key", key.to_str().unwrap()],
    );
    let t = text(&out);
    assert_eq!(code(&out), 2, "{t}");
    assert!(
        t.contains("huge.key") && t.contains("larger than 1024 bytes"),
        "{t}"
    );
}

#[test]
fn a_signing_mock_keeps_its_timestamps_beside_its_store() {
    use dhole::link::signing::SignerState;
    let dir = tempfile::tempdir().unwrap();
    let key = dir.path().join("k.key");
    std::fs::write(&key, "ab".repeat(32)).unwrap();
    let store = dir.path().join("store.plan");
    let file = mission_file(dir.path(), "m.plan", &mission(Firmware::Px4, 2));
    let k = key.to_str().unwrap();
    let state_file = dir.path().join("store.plan.signing");
    for round in 0..2 {
        let m = mock(&[
            "--listen",
            "udpin:127.0.0.1:0",
            "--firmware",
            "px4",
            "--signing-key",
            k,
            "--require-signing",
            "--store",
            store.to_str().unwrap(),
        ]);
        let out = upload(&file, &m.connect, &["--signing-key", k]);
        assert_eq!(code(&out), 0, "round {round}: {}", text(&out));
        std::thread::sleep(Duration::from_millis(200));
        drop(m);
        let state = SignerState::load(&state_file).expect("state file reads");
        assert!(
            state.streams.contains_key(&(0, 255, 190)),
            "round {round}: our stream is kept: {state:?}"
        );
        assert!(state.own > 0);
    }
}
