//! `halfcar replay` publishes a recording as a model would (a subscriber
//! receives every recorded sample, bit for bit) and refuses to start while
//! a model publishes on the same prefix; `halfcar record` records a running
//! model from outside without missing a sample. No wall-clock timing is
//! asserted; waits are bounded hang guards.

use halfcar_hil::ipc::payload::StateSample;
use halfcar_hil::ipc::services::{self, Names, StateSubscriber};
use halfcar_suite::procs::*;
use halfcar_suite::{halfcar_json, temp_dir};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn subscriber(prefix: &str) -> (services::IpcNode, StateSubscriber) {
    let names = Names::new(prefix).unwrap();
    let node = services::node("halfcar-test").unwrap();
    let sub = services::state_service(&node, &names)
        .unwrap()
        .subscriber_builder()
        .create()
        .unwrap();
    (node, sub)
}

/// A short offline run recorded: (mcap, csv).
fn recorded_simulation(tag: &str) -> (PathBuf, PathBuf) {
    let dir = temp_dir(tag);
    let mcap = dir.join("sim.mcap");
    let out = dir.join("out");
    halfcar_json(&[
        "simulate",
        "--duration",
        "0.4",
        "--no-plots",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--record",
        mcap.to_str().unwrap(),
    ]);
    (mcap, out.join("simulate.csv"))
}

fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records()
        .map(|rec| rec.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect()
}

#[test]
fn a_replay_publishes_every_recorded_sample_bit_for_bit() {
    let dog = Watchdog::new("replay_every_sample", Duration::from_secs(120));
    let (mcap, csv) = recorded_simulation("replay-all");
    let rows = csv_rows(&csv);
    let prefix = unique_prefix("replay");
    let (_node, sub) = subscriber(&prefix);
    let replay = Proc::halfcar(
        &dog,
        "replay",
        &[
            "replay",
            mcap.to_str().unwrap(),
            "--speed",
            "2",
            "--service-prefix",
            &prefix,
            "--json",
            "--quiet",
        ],
    );
    let mut got: Vec<StateSample> = Vec::new();
    let start = Instant::now();
    while got.len() < rows.len() && start.elapsed() < Duration::from_secs(60) {
        while let Ok(Some(s)) = sub.receive() {
            got.push(*s);
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    let summary = replay.json(PATIENCE);
    assert_eq!(summary["published"], rows.len(), "{summary}");
    assert_eq!(got.len(), rows.len(), "every sample arrived");
    for (i, (s, row)) in got.iter().zip(&rows).enumerate() {
        assert_eq!(s.seq, i as u64 + 1);
        let back = s.row();
        for (a, b) in back.iter().zip(row) {
            assert_eq!(a.to_bits(), b.to_bits(), "sample {i}");
        }
    }
}

#[test]
fn a_replay_refuses_a_prefix_a_model_publishes_on() {
    let dog = Watchdog::new("replay_refuses", Duration::from_secs(120));
    let (mcap, _) = recorded_simulation("replay-refuse");
    let prefix = unique_prefix("replayown");
    let model = Proc::model(&dog, &prefix, &["--json", "--quiet"]);
    let (_node, sub) = subscriber(&prefix);
    wait_until("the model's first sample", PATIENCE, || {
        sub.receive().ok().flatten().map(|_| ())
    });
    let replay = Proc::halfcar(
        &dog,
        "replay",
        &[
            "replay",
            mcap.to_str().unwrap(),
            "--service-prefix",
            &prefix,
        ],
    );
    let (ok, _, err) = replay.finish(PATIENCE);
    assert!(!ok, "the replay must not start beside a model");
    assert!(err.contains("already has a publisher"), "{err}");
    model.signal(15);
    let _ = model.finish(PATIENCE);
}

#[test]
fn record_records_a_running_model_from_outside() {
    let dog = Watchdog::new("record_outside", Duration::from_secs(120));
    let dir = temp_dir("record-outside");
    let mcap = dir.join("outside.mcap");
    let prefix = unique_prefix("recout");
    let recorder = Proc::halfcar(
        &dog,
        "record",
        &[
            "record",
            mcap.to_str().unwrap(),
            "--service-prefix",
            &prefix,
            "--idle-stop",
            "1",
            "--json",
        ],
    );
    recorder.wait_for_stderr("recording:", PATIENCE);
    let model = Proc::model(&dog, &prefix, &["--duration", "1", "--json", "--quiet"]);
    let m = model.json(Duration::from_secs(30));
    let r = recorder.json(Duration::from_secs(30));
    let rec = &r["recording"];
    assert_eq!(rec["missed"], 0, "{r}");
    assert_eq!(rec["dropped"], 0, "{r}");
    assert_eq!(rec["seq_last"], m["samples_published"], "{r} vs {m}");
    let (first, last) = (
        rec["seq_first"].as_u64().unwrap(),
        rec["seq_last"].as_u64().unwrap(),
    );
    assert_eq!(rec["states"].as_u64().unwrap(), last - first + 1);
    // What it wrote is a recording like any other.
    let mut n = 0;
    let (count, truncated) = halfcar_sim::recording::read_states(&mcap, |s| {
        n += 1;
        assert_eq!(s.state.seq(), first + n - 1);
        Ok(true)
    })
    .unwrap();
    assert_eq!((count, truncated), (last - first + 1, None));
}
