//! Soak test of the mission protocol: hundreds of upload + verify runs
//! through the mock vehicle in virtual time, across loss 0-30 %, 10 %
//! duplication, delay and the reordering it causes, for both personalities.
//! Every run must either succeed and verify, or fail with a protocol error
//! within the retry budget; a run that reports success while the vehicle
//! holds something else fails the test. Prints the counts and the 95th
//! percentile upload time (virtual time: protocol waits, not CPU).
//!
//! `cargo test --test tests link_soak::` runs 240 uploads; the `#[ignore]` variant
//! (`cargo test --test tests link_soak:: -- --ignored`) runs 4000. Failed runs are
//! printed with their error; `SOAK_DEBUG=N` prints run N's protocol events.

use dhole::link::error::ProtocolError;
use dhole::link::gcs::download::Download;
use dhole::link::gcs::transaction::{Endpoints, Timing};
use dhole::link::gcs::upload::Upload;
use dhole::link::gcs::verify::compare;
use dhole::link::items::{from_wire, to_wire};
use dhole::link::sim::{Sim, SimError};
use dhole::link::vehicle::mock::{Faults, MockConfig, MockVehicle, Personality};
use dhole::mission::raw::{RawHome, RawItem, RawMission};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::time::Duration;

const EP: Endpoints = Endpoints {
    own_system: 255,
    own_component: 190,
    target_system: 1,
    target_component: 1,
};
const FAST: Timing = Timing {
    timeout: Duration::from_millis(250),
    retries: 5,
};
const TIMING: Timing = Timing {
    timeout: Duration::from_millis(1500),
    retries: 5,
};

fn random_mission(rng: &mut Pcg64, p: Personality) -> RawMission {
    let n = rng.random_range(1..40);
    let mut items = vec![RawItem {
        command: 22,
        frame: 3,
        params: [0.0, 0.0, 0.0, f32::NAN],
        lat: 47.39,
        lon: 8.54,
        alt: 20.0,
        autocontinue: true,
    }];
    for _ in 0..n {
        items.push(RawItem {
            command: 16,
            frame: if rng.random_bool(0.5) { 3 } else { 0 },
            params: [0.0, 2.0, 0.0, f32::NAN],
            lat: rng.random_range(-89.0..89.0),
            lon: rng.random_range(-179.0..179.0),
            alt: rng.random_range(5.0..500.0),
            autocontinue: true,
        });
    }
    items.push(RawItem {
        command: 20,
        frame: 2,
        params: [0.0; 4],
        lat: 0.0,
        lon: 0.0,
        alt: 0.0,
        autocontinue: true,
    });
    RawMission {
        firmware: p.firmware(),
        home: Some(RawHome {
            lat: 47.39,
            lon: 8.54,
            alt_amsl: 400.0,
        }),
        items,
    }
}

#[derive(Debug, Default)]
struct Counts {
    verified: u32,
    /// Of `verified`: the final ACK was lost, the download proved the upload.
    confirmed_by_download: u32,
    upload_failed: u32,
    verify_failed: u32,
    false_success: u32,
    stalled: u32,
}

fn soak(runs: u32) {
    let mut counts = Counts::default();
    let mut times = Vec::new();
    let mut rng = Pcg64::seed_from_u64(2026);
    // Per loss level: (runs, verified).
    let mut by_loss = std::collections::BTreeMap::<u32, (u32, u32)>::new();
    for run in 0..runs {
        let p = if run % 2 == 0 {
            Personality::ArduPilot
        } else {
            Personality::Px4
        };
        let loss = f64::from(run % 7) * 0.05; // 0, 5, ..., 30 %
        let mut cfg = MockConfig::new(p);
        cfg.faults = Faults {
            loss,
            duplicate: 0.10,
            delay: Duration::from_millis(u64::from(run % 4) * 100),
        };
        cfg.seed = u64::from(run);
        let mut sim = Sim::new(MockVehicle::new(cfg));
        let level = by_loss.entry(run % 7 * 5).or_default();
        level.0 += 1;
        let mission = random_mission(&mut rng, p);
        let wire = to_wire(&mission, p.firmware(), (1, 1)).expect("valid mission");
        let n = wire.len() as u32;
        // Without progress the uploader gives up after (retries + 1)
        // timeouts; every item resets that, and so do at most 4 * retries
        // INVALID_SEQUENCE answers, so this bounds any run.
        // Every third run with a short timeout (as `--timeout-ms 250`), far
        // below ArduPilot's 1 s re-request: INVALID_SEQUENCE keeps it going.
        let timing = if run % 3 == 0 { FAST } else { TIMING };
        let r = u32::from(timing.retries);
        let budget = timing.timeout * (r + 1) * (4 * r + 1) * (n + 2);
        let mut up = Upload::new(EP, wire, timing);
        sim.tracing = std::env::var("SOAK_DEBUG").ok().as_deref() == Some(&run.to_string());
        let out = sim.run(0, EP, &mut up, budget);
        if std::env::var("SOAK_DEBUG").ok().as_deref() == Some(&run.to_string()) {
            for e in &out.events {
                println!("soak-debug: {e:?}");
            }
            for t in &sim.trace {
                println!("soak-trace: {t}");
            }
            println!(
                "soak-debug: stats {:?} receiving {}",
                sim.vehicle.stats(),
                sim.vehicle.is_receiving()
            );
        }
        let unconfirmed = matches!(
            out.result,
            Err(SimError::Protocol(ProtocolError::Unconfirmed { .. }))
        );
        match out.result {
            Err(SimError::Stalled(_)) => counts.stalled += 1,
            Err(SimError::Protocol(e)) if !unconfirmed => {
                counts.upload_failed += 1;
                println!("soak: run {run} ({p:?}, loss {loss:.2}): upload failed: {e}");
            }
            // Success, or every item sent and the verdict lost: as the CLI
            // does, the download decides.
            _ => {
                times.push(out.elapsed);
                // Ground truth: what the vehicle really holds.
                if !unconfirmed && !compare(&mission, &sim.vehicle.mission()).is_empty() {
                    counts.false_success += 1;
                    continue;
                }
                let mut d = Download::new(EP, timing);
                let got = sim.run(0, EP, &mut d, budget);
                match got.result {
                    Ok(dl) if compare(&mission, &from_wire(&dl.items, p.firmware())).is_empty() => {
                        // The download must tell the truth, too.
                        if !compare(&mission, &sim.vehicle.mission()).is_empty() {
                            counts.false_success += 1;
                            continue;
                        }
                        counts.verified += 1;
                        counts.confirmed_by_download += u32::from(unconfirmed);
                        if let Some(l) = by_loss.get_mut(&(run % 7 * 5)) {
                            l.1 += 1;
                        }
                    }
                    // A mismatch is reported as one: a failure, not a false success.
                    Ok(_) if unconfirmed => counts.upload_failed += 1,
                    Ok(_) => counts.false_success += 1,
                    Err(SimError::Stalled(_)) => counts.stalled += 1,
                    Err(SimError::Protocol(e)) => {
                        counts.verify_failed += 1;
                        println!(
                            "soak: run {run} ({p:?}, loss {loss:.2}): verify download failed: {e}"
                        );
                    }
                    // SimError is non-exhaustive: a failure of a kind not
                    // named above still counts, as a failed verify.
                    Err(e) => {
                        counts.verify_failed += 1;
                        println!("soak: run {run} ({p:?}, loss {loss:.2}): download failed: {e:?}");
                    }
                }
            }
        }
    }
    times.sort();
    let p95 = times
        .get((times.len() * 95 / 100).min(times.len().saturating_sub(1)))
        .copied()
        .unwrap_or_default();
    let p50 = times.get(times.len() / 2).copied().unwrap_or_default();
    println!("soak: {runs} uploads: {counts:?}; upload time p50 {p50:?}, p95 {p95:?} (virtual)");
    for (loss, (n, ok)) in &by_loss {
        println!("soak:   loss {loss:2} %: {ok}/{n} uploaded and verified");
    }
    assert_eq!(
        counts.false_success, 0,
        "a success whose stored mission differs"
    );
    assert_eq!(
        counts.stalled, 0,
        "a run that neither finished nor failed within its budget"
    );
    assert_eq!(
        counts.verified + counts.upload_failed + counts.verify_failed,
        runs
    );
    // A clean link never fails; with five retries even 30 % loss each way
    // rarely defeats a run.
    assert_eq!(
        by_loss.get(&0).map(|l| l.0),
        by_loss.get(&0).map(|l| l.1),
        "failure on a loss-free link"
    );
    assert!(counts.verified >= runs * 9 / 10, "{counts:?}");
}

#[test]
fn soak_240_uploads_with_verify() {
    soak(240);
}

#[test]
#[ignore = "long: 4000 uploads"]
fn soak_4000_uploads_with_verify() {
    soak(4000);
}
