//! Faults with real processes: clients and the model killed with SIGKILL,
//! stale and bad inputs. No wall-clock timing is asserted; every wait is a
//! bounded hang guard and a watchdog aborts a stuck test.

use halfcar_hil::ipc::payload::{InputSample, StateSample, FLAG_CLIENT_INPUT, FLAG_FAIL_SAFE};
use halfcar_hil::ipc::services::{self, Names, StateSubscriber};
use halfcar_suite::procs::*;
use std::time::Duration;

fn model(dog: &Watchdog, prefix: &str, extra: &[&str]) -> Proc {
    Proc::model(dog, prefix, &[&["--json"], extra].concat())
}

/// Wait for the next sample newer than `after_seq` that satisfies `pred`.
fn next_state(
    sub: &StateSubscriber,
    what: &str,
    pred: impl Fn(&StateSample) -> bool,
) -> StateSample {
    wait_until(what, PATIENCE, || {
        let mut found = None;
        while let Ok(Some(s)) = sub.receive() {
            if pred(&s) {
                found = Some(*s);
            }
        }
        found
    })
}

#[test]
fn killed_client_does_not_disturb_the_model_and_a_new_client_joins() {
    let dog = Watchdog::new("killed_client", Duration::from_secs(60));
    let prefix = unique_prefix("kill-client");
    let m = model(&dog, &prefix, &[]);
    let victim = Proc::halfcar(
        &dog,
        "client",
        &[
            "client",
            "--service-prefix",
            &prefix,
            "monitor",
            "--wait",
            "event",
        ],
    );
    victim.wait_for_stderr("seq ", PATIENCE);
    victim.signal(9);
    let (ok, _, _) = victim.finish(PATIENCE);
    assert!(!ok, "SIGKILL ends the client");

    // The model goes on publishing: a fresh subscriber sees new samples.
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-observer").unwrap();
    let sub = services::state_service(&node, &names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let first = next_state(&sub, "a sample after the kill", |_| true);
    next_state(&sub, "publishing to go on", |s| s.seq >= first.seq + 200);

    // A new client (busy-polling this time) joins and gets a gap-free stream.
    let fresh = Proc::halfcar(
        &dog,
        "new client",
        &[
            "client",
            "--service-prefix",
            &prefix,
            "--json",
            "monitor",
            "--wait",
            "poll",
            "--count",
            "300",
            "--quiet",
        ],
    );
    let summary = fresh.json(PATIENCE);
    assert_eq!(summary["received"], 300);
    assert_eq!(summary["model_lost_events"], 0);

    m.signal(15);
    let report = m.json(PATIENCE);
    assert_eq!(
        report["publish_failures"], 0,
        "a dead subscriber never made publishing fail"
    );
    assert!(report["samples_published"].as_u64().unwrap() > first.seq + 200);
}

#[test]
fn killed_model_is_noticed_cleaned_up_and_restarted() {
    let dog = Watchdog::new("killed_model", Duration::from_secs(60));
    let prefix = unique_prefix("kill-model");
    let first = model(&dog, &prefix, &[]);
    let client = Proc::halfcar(
        &dog,
        "client",
        &[
            "client",
            "--service-prefix",
            &prefix,
            "--json",
            "monitor",
            "--lost-after-ms",
            "300",
            "--quiet",
            "--duration",
            "30",
        ],
    );
    // Make sure the client is receiving before the model dies.
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-observer").unwrap();
    let sub = services::state_service(&node, &names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    next_state(&sub, "the first model to publish", |s| s.seq > 100);
    std::thread::sleep(Duration::from_millis(200));

    first.signal(9);
    let _ = first.finish(PATIENCE);
    client.wait_for_stderr("model lost", PATIENCE);

    // The restarted model cleans up what the dead one left and runs again
    // (any process that creates a node may do the cleaning: here, the new
    // model, or a parallel test).
    let second = model(&dog, &prefix, &[]);
    client.wait_for_stderr("model back", PATIENCE);
    assert_eq!(
        services::count_dead_nodes(Some(services::MODEL_NODE)),
        0,
        "stale model resources were removed"
    );
    // Its sequence restarts from 1 (old samples of the first model are drained here).
    next_state(&sub, "the second model's first samples", |s| s.seq < 50);
    let s = next_state(&sub, "the second model to publish", |s| s.seq > 100);
    assert!(s.time > 0.0);

    second.signal(15);
    let report = second.json(PATIENCE);
    assert!(
        report["samples_published"].as_u64().unwrap() > 100,
        "{report}"
    );
    client.signal(15);
    let summary = client.json(PATIENCE);
    assert!(summary["model_lost_events"].as_u64().unwrap() >= 1);
    assert!(summary["model_back_events"].as_u64().unwrap() >= 1);
}

#[test]
fn stale_input_goes_fail_safe_and_recovers_and_bad_input_is_counted() {
    let dog = Watchdog::new("stale_input", Duration::from_secs(60));
    let prefix = unique_prefix("stale");
    let m = model(&dog, &prefix, &["--input-timeout", "100"]);
    let names = Names::new(&prefix).unwrap();
    let node = services::node("test-driver").unwrap();
    let sub = services::state_service(&node, &names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    let publisher = services::input_service(&node, &names)
        .unwrap()
        .publisher_builder()
        .create()
        .unwrap();

    // Without a client the scenario drives (300 N·m rear).
    let s = next_state(&sub, "a scenario-driven sample", |s| s.seq > 10);
    assert_eq!(s.flags & (FLAG_CLIENT_INPUT | FLAG_FAIL_SAFE), 0);
    assert_eq!(s.input[1], 300.0);

    let mut seq = 0;
    let mut send = |t_r: f64| {
        seq += 1;
        publisher
            .send_copy(InputSample {
                seq,
                torque: [0.0, t_r],
                ..Default::default()
            })
            .unwrap();
        seq
    };
    // A client takes over.
    let good = send(120.0);
    let s = next_state(&sub, "the client input in use", |s| s.input_seq == good);
    assert_eq!(s.flags & FLAG_CLIENT_INPUT, FLAG_CLIENT_INPUT);
    assert_eq!(s.input[1], 120.0);

    // Bad inputs are rejected and counted; the last valid one stays.
    for bad in [f64::NAN, f64::INFINITY, -1e7] {
        send(bad);
    }
    let s = next_state(&sub, "three rejections", |s| s.inputs_rejected >= 3);
    assert_eq!(s.inputs_rejected, 3);
    assert_eq!(s.input[1], 120.0);
    assert_eq!(s.input_seq, good);

    // Silence: fail-safe with zero torque, flagged.
    let s = next_state(&sub, "the fail-safe", |s| s.flags & FLAG_FAIL_SAFE != 0);
    assert_eq!(s.input[0..2], [0.0, 0.0]);
    assert_eq!(s.fail_safe_entries, 1);

    // Inputs resume: back to the client's torque.
    let again = send(80.0);
    let s = next_state(&sub, "recovery", |s| s.input_seq == again);
    assert_eq!(s.flags & FLAG_FAIL_SAFE, 0);
    assert_eq!(s.input[1], 80.0);

    m.signal(15);
    let report = m.json(PATIENCE);
    assert_eq!(report["inputs_rejected"], 3);
    assert_eq!(report["inputs_accepted"], 2);
    assert!(report["fail_safe_entries"].as_u64().unwrap() >= 1);
}
