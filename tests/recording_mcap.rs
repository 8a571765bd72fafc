//! Recordings (docs/recording.md): `simulate --record` and `run --record`
//! write MCAP files that an independent reader (the Python `mcap` package)
//! reads, with every sample equal to the CSV of the same run bit for bit;
//! a 10 kHz run loses no sample; a killed recorder leaves a file readable
//! up to its last complete chunk. No wall-clock timing is asserted.

use halfcar_sim::recording::read_states;
use halfcar_suite::procs::*;
use halfcar_suite::{halfcar_json, temp_dir};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// `examples/python/read_recording.py FILE [--csv CSV]` → its JSON report.
fn py_read(file: &Path, csv: Option<&Path>) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/python/read_recording.py");
    let mut cmd = Command::new("python3");
    cmd.arg(script).arg(file);
    if let Some(c) = csv {
        cmd.arg("--csv").arg(c);
    }
    let out = cmd.output().expect("run python3");
    assert!(
        out.status.success(),
        "read_recording.py failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON from read_recording.py")
}

/// The CSV's rows as numbers.
fn csv_rows(path: &Path) -> Vec<Vec<f64>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    r.records()
        .map(|rec| rec.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect()
}

fn simulate_with_recording(tag: &str, extra: &[&str]) -> (PathBuf, PathBuf, serde_json::Value) {
    let dir = temp_dir(tag);
    let mcap = dir.join("run.mcap");
    let out = dir.join("out");
    let mut args = vec![
        "simulate",
        "--duration",
        "1.5",
        "--no-plots",
        "--json",
        "--out",
        out.to_str().unwrap(),
        "--record",
        mcap.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let summary = halfcar_json(&args);
    (mcap, out.join("simulate.csv"), summary)
}

#[test]
fn simulate_recording_reads_back_equal_to_its_csv() {
    let (mcap, csv, summary) = simulate_with_recording("rec-sim-rust", &["--record-every", "3"]);
    let rows = csv_rows(&csv);
    let mut i = 0;
    let (n, truncated) = read_states(&mcap, |m| {
        let row = &rows[i];
        assert_eq!(m.state.seq(), i as u64 + 1);
        assert_eq!(row.len(), m.state.row.len());
        for (a, b) in row.iter().zip(&m.state.row) {
            assert_eq!(a.to_bits(), b.to_bits(), "row {i}");
        }
        i += 1;
        Ok(true)
    })
    .unwrap();
    assert_eq!(truncated, None);
    assert_eq!(n as usize, rows.len());
    assert_eq!(summary["recording"]["states"], rows.len());
}

#[test]
#[cfg_attr(
    not(has_py_mcap),
    ignore = "needs python3 with the mcap package: bash .ci/setup.d/40-recording.sh"
)]
fn python_reads_the_simulate_recording_bit_for_bit_with_its_metadata() {
    let (mcap, csv, _) = simulate_with_recording("rec-sim-py", &["--dt", "0.0005"]);
    let r = py_read(&mcap, Some(&csv));
    assert_eq!(r["csv_equal"], true, "{r}");
    assert_eq!(r["states"], 3001, "{}", r["states"]);
    assert_eq!(r["gaps"], 0);
    assert_eq!(r["error"], serde_json::Value::Null);
    assert_eq!(r["indexed_messages"], 3001);
    let meta = &r["metadata"];
    assert_eq!(meta["dt_s"], "0.0005");
    assert_eq!(meta["integrator"], "rk4");
    assert_eq!(meta["plant"], "nonlinear");
    assert_eq!(meta["scenario"], "standing-start");
    assert_eq!(meta["halfcar_version"], env!("CARGO_PKG_VERSION"));
    let params: serde_json::Value =
        serde_json::from_str(meta["parameters"].as_str().unwrap()).unwrap();
    assert!(params.as_object().unwrap().len() > 20, "{params}");
    let columns: serde_json::Value =
        serde_json::from_str(meta["columns"].as_str().unwrap()).unwrap();
    assert_eq!(columns[2]["name"], "speed");
    assert_eq!(columns[2]["unit"], "m/s");
}

fn model(dog: &Watchdog, prefix: &str, extra: &[&str]) -> Proc {
    Proc::model(dog, prefix, &[&["--json", "--quiet"], extra].concat())
}

#[test]
#[cfg_attr(
    not(has_py_mcap),
    ignore = "needs python3 with the mcap package: bash .ci/setup.d/40-recording.sh"
)]
fn a_10_khz_run_records_every_sample_bit_for_bit() {
    let dog = Watchdog::new("record_10khz", Duration::from_secs(120));
    let dir = temp_dir("rec-10k");
    let (mcap, csv) = (dir.join("run.mcap"), dir.join("run.csv"));
    let prefix = unique_prefix("rec10k");
    let run = model(
        &dog,
        &prefix,
        &[
            "--rate",
            "10000",
            "--duration",
            "2",
            "--record",
            mcap.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ],
    );
    let summary = run.json(Duration::from_secs(60));
    let rec = &summary["recording"];
    println!("10 kHz recording: {rec}");
    assert_eq!(rec["dropped"], 0, "{summary}");
    assert_eq!(rec["missed"], 0, "{summary}");
    assert_eq!(summary["log_dropped"], 0, "{summary}");
    assert_eq!(rec["states"], summary["samples_published"], "{summary}");
    let r = py_read(&mcap, Some(&csv));
    assert_eq!(r["error"], serde_json::Value::Null, "{}", r["error"]);
    assert_eq!(r["gaps"], 0, "sequence numbers are contiguous");
    assert_eq!(r["seq_first"], 1);
    assert_eq!(r["seq_last"], summary["samples_published"]);
    assert_eq!(r["csv_equal"], true, "{}", r["first_difference"]);
    assert_eq!(r["metadata"]["rate_hz"], "10000.0");
    assert_eq!(r["metadata"]["service_prefix"], prefix.as_str());
}

#[test]
#[cfg_attr(
    not(has_py_mcap),
    ignore = "needs python3 with the mcap package: bash .ci/setup.d/40-recording.sh"
)]
fn a_killed_recording_is_readable_up_to_its_last_chunk() {
    let dog = Watchdog::new("record_killed", Duration::from_secs(120));
    let dir = temp_dir("rec-kill");
    let mcap = dir.join("killed.mcap");
    let prefix = unique_prefix("reckill");
    let run = model(
        &dog,
        &prefix,
        &["--rate", "2000", "--record", mcap.to_str().unwrap()],
    );
    // About two chunks' worth on disk (a chunk closes every 0.5 s or 1 MiB).
    wait_until("the recording to grow", Duration::from_secs(60), || {
        let len = std::fs::metadata(&mcap).map(|m| m.len()).unwrap_or(0);
        (len > 1_200_000).then_some(())
    });
    run.signal(9);
    let _ = run.finish(PATIENCE);
    let r = py_read(&mcap, None);
    let n = r["states"].as_u64().unwrap();
    assert!(n > 1000, "{r}");
    assert_eq!(r["seq_first"], 1);
    assert_eq!(r["seq_last"], n, "consecutive from the first sample");
    assert_eq!(r["gaps"], 0);
    assert_eq!(r["time_nondecreasing"], true);
    assert!(r["last"]["speed"].as_f64().unwrap() > 0.0, "{r}");
    // No footer: the stream ended early (or exactly after a chunk).
    assert!(
        r.get("indexed_messages").is_none() || !r["error"].is_null(),
        "{r}"
    );
    println!(
        "killed recording: {n} samples readable, end: {}",
        r["error"]
    );
}

#[test]
fn a_recording_with_signals_holds_the_active_set_the_true_outputs_and_their_events() {
    use halfcar_core::Outputs;
    use halfcar_hil::ipc::payload::FLAG_SIGNAL_ACTIVE;
    let dog = Watchdog::new("record_signals", Duration::from_secs(120));
    let dir = temp_dir("rec-signals");
    let mcap = dir.join("signals.mcap");
    let prefix = unique_prefix("recsig");
    // A pitch-rate gyro reading 0.02 rad/s high from t = 0.5 s on (slot 0).
    let signals =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/tests/pitch-gyro-offset-brake.toml");
    let run = model(
        &dog,
        &prefix,
        &[
            "--duration",
            "1",
            "--signals",
            signals.to_str().unwrap(),
            "--record",
            mcap.to_str().unwrap(),
        ],
    );
    let summary = run.json(Duration::from_secs(60));
    assert_eq!(summary["recording"]["dropped"], 0, "{summary}");
    let pitch_rate = Outputs::channel_index("pitch_rate").unwrap();
    let (mut clean, mut faulted) = (0, 0);
    let (n, end) = read_states(&mcap, |m| {
        let s = &m.state;
        let (seen, truth) = (s.row[pitch_rate], s.outputs_true[pitch_rate]);
        let t = s.time();
        let signals_active = s.get("signals_active").unwrap();
        let flags = s.get("flags").unwrap() as u32;
        // Away from the switch-on instant by two periods either way.
        if t < 0.498 {
            assert_eq!(
                (signals_active, flags & FLAG_SIGNAL_ACTIVE),
                (0, 0),
                "t {t}"
            );
            assert_eq!(seen.to_bits(), truth.to_bits(), "t {t}: no fault yet");
            clean += 1;
        } else if t > 0.502 {
            assert_eq!(signals_active, 1, "t {t}: slot 0 active");
            assert_ne!(flags & FLAG_SIGNAL_ACTIVE, 0, "t {t}");
            assert!(
                (seen - truth - 0.02).abs() < 1e-12,
                "t {t}: the recorded gyro reads {seen}, the truth is {truth}"
            );
            faulted += 1;
        }
        Ok(true)
    })
    .unwrap();
    assert!(end.is_none(), "{end:?}");
    assert!(
        clean > 100 && faulted > 100,
        "{n} samples: {clean} clean, {faulted} faulted"
    );
    // One signal_on event for slot 0, at the switch-on.
    let bytes = std::fs::read(&mcap).unwrap();
    let events: Vec<serde_json::Value> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/halfcar/event")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    let on: Vec<_> = events.iter().filter(|e| e["kind"] == "signal_on").collect();
    assert_eq!(on.len(), 1, "{events:?}");
    assert_eq!(on[0]["signal"], 0);
    let t_on = on[0]["time"].as_f64().unwrap();
    assert!((0.499..0.502).contains(&t_on), "switched on at {t_on} s");
    println!("{n} samples ({clean} before the fault, {faulted} with it), events {events:?}");
}
