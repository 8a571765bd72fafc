//! `halfcar record`: record a running model (or a replay) from outside, as
//! one more subscriber of its state and inputs, to an MCAP file
//! (docs/recording.md). Also the pieces `run --record` shares with it.

use super::common::print_json;
use anyhow::{anyhow, bail, Result};
use halfcar_hil::ipc::services::{self, Names};
use halfcar_hil::recording::{LiveRecording, LiveSummary, RECORD_NODE};
use halfcar_hil::rt::clock::now_ns;
use halfcar_hil::rt::signals;
use halfcar_sim::recording::GIT_COMMIT;
use halfcar_sim::{Setup, Sources};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// The MCAP file to write (replaced if it exists).
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
    /// Prefix of the iceoryx2 service names (as given to `halfcar run`).
    #[arg(long, default_value = services::DEFAULT_PREFIX)]
    pub service_prefix: String,
    /// Stop after this long [s] (default: until Ctrl-C or SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Stop when no sample came for this long [s], once samples came (the model ended).
    #[arg(long)]
    pub idle_stop: Option<f64>,
    /// Do not record the client inputs.
    #[arg(long)]
    pub no_inputs: bool,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No status line.
    #[arg(long)]
    pub quiet: bool,
}

/// A recording of a served model with the run's metadata, client inputs included.
pub(crate) fn live_recording(
    path: &Path,
    command: &str,
    setup: &Setup,
    sources: &Sources,
    prefix: &str,
    extra: &[(&str, String)],
) -> Result<LiveRecording> {
    let mut extra = extra.to_vec();
    extra.push(("service_prefix", prefix.to_string()));
    let metadata = halfcar_sim::recording::run_metadata(command, setup, sources, &extra)?;
    LiveRecording::create(path, &metadata, Some(Names::new(prefix)?))
}

/// The recording part of a summary.
pub(crate) fn summary_json(r: &LiveSummary) -> serde_json::Value {
    json!({
        "file": r.written.path,
        "states": r.written.states,
        "inputs": r.written.inputs,
        "events": r.written.events,
        "dropped": r.dropped,
        "missed": r.missed,
        "seq_first": r.seq_range.map(|s| s.0),
        "seq_last": r.seq_range.map(|s| s.1),
        "chunks": r.written.chunks,
        "bytes": r.written.bytes,
    })
}

/// One line for a text summary.
pub(crate) fn summary_line(r: &LiveSummary) -> String {
    format!(
        "recording       {}: {} samples, {} inputs, {} events, {} dropped, {} missed, {} bytes",
        r.written.path.display(),
        r.written.states,
        r.written.inputs,
        r.written.events,
        r.dropped,
        r.missed,
        r.written.bytes
    )
}

fn seconds(v: Option<f64>, what: &str) -> Result<Option<u64>> {
    match v {
        Some(s) if !(s.is_finite() && s > 0.0) => {
            bail!("{what} must be a positive number of seconds")
        }
        Some(s) => Ok(Some((s * 1e9) as u64)),
        None => Ok(None),
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let names = Names::new(&args.service_prefix)?;
    let duration = seconds(args.duration, "--duration")?;
    let idle = seconds(args.idle_stop, "--idle-stop")?;
    signals::install();
    let node = services::node(RECORD_NODE)?;
    let sub = services::state_service(&node, &names)?
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("cannot subscribe to {}: {e:?}", names.state))?;
    let mut metadata = BTreeMap::new();
    for (k, v) in [
        ("halfcar_version", env!("CARGO_PKG_VERSION").to_string()),
        ("git_commit", GIT_COMMIT.to_string()),
        ("command", "record".to_string()),
        ("service_prefix", args.service_prefix.clone()),
        ("columns", halfcar_sim::recording::columns_json()),
        (
            "state_struct",
            halfcar_sim::recording::layout::state_struct(),
        ),
    ] {
        metadata.insert(k.to_string(), v);
    }
    let inputs = (!args.no_inputs).then(|| names.clone());
    let mut rec = LiveRecording::create(&args.file, &metadata, inputs)?;
    let start = now_ns();
    let (mut last_sample, mut last_status, mut seen) = (start, start, 0u64);
    let mut latest_time = f64::NAN;
    loop {
        let now = now_ns();
        if signals::stop_requested() || duration.is_some_and(|d| now - start >= d) {
            break;
        }
        if idle.is_some_and(|d| seen > 0 && now - last_sample >= d) {
            break;
        }
        while let Ok(Some(s)) = sub.receive() {
            rec.sample(&s)?;
            seen += 1;
            last_sample = now_ns();
            latest_time = s.time;
        }
        rec.tick()?;
        if !args.quiet && now - last_status >= 500_000_000 {
            last_status = now;
            eprintln!(
                "recording: {seen} samples, t {latest_time:.3} s, {} dropped",
                rec.dropped()
            );
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let summary = rec.finish()?;
    if args.json {
        print_json(&json!({ "recording": summary_json(&summary) }))?;
    } else {
        println!("{}", summary_line(&summary));
    }
    Ok(ExitCode::SUCCESS)
}
