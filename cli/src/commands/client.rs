//! `halfcar client`: the other end of `halfcar run`.
//! - `monitor`: subscribe to the state (busy-poll or wait on the wake-up
//!   event), print a status line or log a CSV, measure state-to-client
//!   latency, notice when the model goes silent or dies and when it is back;
//! - `drive`: publish a scripted, piecewise-constant torque profile;
//! - `lock-step`: drive a `run --lock-step` model step by step with the
//!   scenario's inputs and record the states (bit-identical to `simulate`);
//! - `fault`: add, remove, clear, switch and list the overrides and faults
//!   of a running model (the control service) and print its acknowledgement.

use super::common::{parse_list, ModelArgs};
use anyhow::{anyhow, bail, Result};
use halfcar_core::State;
use halfcar_hil::ipc::control::{self, ControlRequest, ControlResponse, Reason, SignalSpec};
use halfcar_hil::ipc::payload::{
    InputSample, StateSample, StepRequest, FLAG_FAIL_SAFE, MAX_STEPS_PER_REQUEST,
};
use halfcar_hil::ipc::services::{self, Names};
use halfcar_hil::rt::clock::now_ns;
use halfcar_hil::rt::stats::Latency;
use halfcar_hil::rt::{sched, signals};
use halfcar_sim::record::CsvRows;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Prefix of the iceoryx2 service names (as given to `halfcar run`).
    #[arg(long, global = true, default_value = services::DEFAULT_PREFIX)]
    pub service_prefix: String,
    /// Pin this client's loop (monitor, drive, lock-step) to a CPU, from
    /// when its files are open (their writer threads stay unpinned).
    #[arg(long, global = true)]
    pub cpu: Option<usize>,
    /// Run this client's loop (monitor, drive, lock-step) under SCHED_FIFO
    /// at this priority (1–99), from when its files are open (their writer
    /// threads stay under the normal scheduler); warns and goes on if
    /// refused. With `--cpu`, nothing else runs on that CPU while the loop
    /// spins: on a 2-CPU machine with the model's loop on the other, the
    /// model's slow thread then gets only the kernel's real-time throttling
    /// share (docs/ipc.md).
    #[arg(long, global = true, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub priority: Option<i32>,
    /// Print the summary as JSON on stdout.
    #[arg(long, global = true)]
    pub json: bool,
    /// Reach a model on another host through its Zenoh bridge
    /// (`halfcar bridge serve`) at this endpoint, e.g. `tcp/192.168.10.2:7447`:
    /// runs `halfcar-bridge mirror` for the duration of the client.
    #[arg(long, global = true, value_name = "ENDPOINT")]
    pub zenoh: Option<String>,
    #[command(subcommand)]
    pub mode: Mode,
}

#[derive(clap::Subcommand, Debug, Clone)]
pub enum Mode {
    /// Subscribe to the state: status lines, CSV, latency.
    Monitor(MonitorArgs),
    /// Publish a scripted torque profile on the input service.
    Drive(DriveArgs),
    /// Drive a `run --lock-step` model with the scenario's inputs.
    LockStep(LockStepArgs),
    /// Set and clear overrides and faults on a running model (docs/testing.md, docs/ipc.md).
    Fault(FaultArgs),
}

#[derive(clap::Args, Debug, Clone)]
pub struct FaultArgs {
    #[command(subcommand)]
    pub action: FaultAction,
    /// Give up when the model does not answer within this long [ms].
    #[arg(long, global = true, default_value_t = 2000.0)]
    pub timeout_ms: f64,
}

#[derive(clap::Subcommand, Debug, Clone)]
pub enum FaultAction {
    /// Add an override or fault; prints the slot it got.
    Add(FaultAdd),
    /// Remove the signal in SLOT.
    Remove {
        /// Slot, as `add` or `list` printed it (0 to 63).
        slot: u32,
    },
    /// Remove every signal.
    Clear,
    /// Switch the manual signal in SLOT on or off.
    Switch {
        /// Slot (0 to 63).
        slot: u32,
        /// `on` or `off`.
        #[arg(value_parser = ["on", "off"])]
        state: String,
    },
    /// List the signals, the active ones marked.
    List,
}

/// One signal, with the keys of a test file's `[[fault]]` (docs/testing.md).
#[derive(clap::Args, Debug, Clone)]
pub struct FaultAdd {
    /// What it acts on: a sensor (any output channel but `time` and `step`:
    /// `wheel_speed_R` [rad/s], `pitch_rate` [rad/s], `accel_x` [m/s²],
    /// `travel_F` [m], `normal_force_R` [N], …; units of docs/model.md) or
    /// an input `u.T_F`, `u.T_R` [N·m], `u.eta_F`, `u.eta_R` [m],
    /// `u.eta_dot_F`, `u.eta_dot_R` [m/s].
    #[arg(long)]
    pub signal: String,
    /// Overrides: `replace` (y = value), `add` (x + value), `multiply`
    /// (value · x). Faults: `stuck` (y = value), `stuck-last` (the value at
    /// activation), `offset` (x + value), `gain` (value · x), `noise`
    /// (x + std-dev · n, seeded), `dropout` (--to hold|zero|nan), `delay`
    /// (--steps n), `quantize` (--step q), `rate-limit` (--rate r [unit/s]).
    /// Values are in the signal's unit.
    #[arg(long, value_parser = control::EFFECTS)]
    pub kind: String,
    /// replace, add, multiply, stuck, offset, gain: the value.
    #[arg(long, allow_negative_numbers = true)]
    pub value: Option<f64>,
    /// noise: standard deviation σ ≥ 0 [the signal's unit].
    #[arg(long)]
    pub std_dev: Option<f64>,
    /// noise: the generator's seed (required for noise).
    #[arg(long)]
    pub seed: Option<u64>,
    /// dropout: what the signal reads (`nan`: sensors only).
    #[arg(long, value_parser = ["hold", "zero", "nan"])]
    pub to: Option<String>,
    /// delay: samples, 1 to 511.
    #[arg(long)]
    pub steps: Option<u32>,
    /// quantize: the step q > 0 [the signal's unit].
    #[arg(long)]
    pub step: Option<f64>,
    /// rate-limit: r > 0 [the signal's unit per second].
    #[arg(long)]
    pub rate: Option<f64>,
    /// Active from this model time [s] (default: now, the model's time).
    #[arg(long, allow_negative_numbers = true)]
    pub start: Option<f64>,
    /// Active until this model time [s], excluded (default: forever).
    #[arg(long)]
    pub end: Option<f64>,
    /// Switched by `fault switch` instead of a time window.
    #[arg(long, conflicts_with_all = ["start", "end"])]
    pub manual: bool,
    /// With --manual: on at once.
    #[arg(long, requires = "manual")]
    pub on: bool,
}

/// How the monitor waits for samples.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum WaitMode {
    /// Spin on `receive()` (lowest latency, one CPU busy).
    Poll,
    /// Sleep on the wake-up event.
    Event,
}

#[derive(clap::Args, Debug, Clone)]
pub struct MonitorArgs {
    #[arg(long, value_enum, default_value_t = WaitMode::Event)]
    pub wait: WaitMode,
    /// Stop after this long [s] (default: until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Stop after this many samples.
    #[arg(long)]
    pub count: Option<u64>,
    /// Log every received sample to this CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Report the model lost after this long without a sample [ms].
    #[arg(long, default_value_t = 500.0)]
    pub lost_after_ms: f64,
    /// No status line.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(clap::Args, Debug, Clone)]
pub struct DriveArgs {
    /// Piecewise-constant torques: `t0:T_F,T_R;t1:T_F,T_R;…` (time since the
    /// client started [s], torques [N·m]).
    #[arg(long, default_value = "0:0,300")]
    pub profile: String,
    /// Publish rate [Hz].
    #[arg(long, default_value_t = 200.0)]
    pub rate: f64,
    /// Stop after this long [s] (default: until Ctrl-C).
    #[arg(long)]
    pub duration: Option<f64>,
}

#[derive(clap::Args, Debug, Clone)]
pub struct LockStepArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Model steps to take in total.
    #[arg(long, default_value_t = 1000)]
    pub steps: u64,
    /// Steps per request (the scenario input is held across a batch), 1 to 10000.
    #[arg(long, default_value_t = 1)]
    pub batch: u32,
    /// Record the initial state and the state after every request to this CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Give up when a response takes longer than this [ms].
    #[arg(long, default_value_t = 5000.0)]
    pub timeout_ms: f64,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let mut names = Names::new(&args.service_prefix)?;
    signals::install();
    // Kept alive until the client is done.
    let _mirror = match &args.zenoh {
        Some(endpoint) => {
            let mirror = super::bridge::Mirror::start(endpoint, &names.prefix)?;
            names = Names::new(&mirror.local_prefix)?;
            Some(mirror)
        }
        None => None,
    };
    // The CPU and the priority are taken once the files are open, so that
    // their writer threads get neither.
    let rt = || {
        if let Some(cpu) = args.cpu {
            if let Err(w) = sched::pin_to_cpu(cpu) {
                eprintln!("halfcar: warning: {w}");
            }
        }
        if let Some(p) = args.priority {
            if let Err(w) = sched::set_fifo(p) {
                eprintln!("halfcar: warning: {w}");
            }
        }
    };
    let summary = match &args.mode {
        Mode::Monitor(m) => monitor(&names, m, rt)?,
        Mode::Drive(d) => drive(&names, d, rt)?,
        Mode::LockStep(l) => lock_step(&names, l, rt)?,
        Mode::Fault(f) => return fault(&names, f, args.json),
    };
    if args.json {
        println!("{summary}");
    } else {
        print!("{}", human(&summary));
    }
    Ok(ExitCode::SUCCESS)
}

/// The summary as `key  value` lines (nested objects flattened with `.`,
/// empty values left out), for people; `--json` gives the same as JSON.
fn human(summary: &serde_json::Value) -> String {
    fn walk(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, String)>) {
        match v {
            serde_json::Value::Object(map) => {
                for (k, v) in map {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            serde_json::Value::Null => {}
            serde_json::Value::String(s) => out.push((prefix.to_string(), s.clone())),
            other => out.push((prefix.to_string(), other.to_string())),
        }
    }
    let mut rows = Vec::new();
    walk("", summary, &mut rows);
    let width = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    rows.iter()
        .map(|(k, v)| format!("{k:width$}  {v}\n"))
        .collect()
}

fn deadline(duration: Option<f64>) -> Result<Option<u64>> {
    match duration {
        Some(d) if d.is_finite() && d >= 0.0 => Ok(Some(now_ns() + (d * 1e9) as u64)),
        Some(d) => bail!("--duration must be a finite number of seconds >= 0, not {d}"),
        None => Ok(None),
    }
}

/// `realtime` is called once the files are open, before the loop.
fn monitor(names: &Names, a: &MonitorArgs, realtime: impl FnOnce()) -> Result<serde_json::Value> {
    let end = deadline(a.duration)?;
    if !(a.lost_after_ms.is_finite() && a.lost_after_ms > 0.0) {
        bail!("--lost-after-ms must be > 0, not {}", a.lost_after_ms);
    }
    let lost_after = (a.lost_after_ms * 1e6) as u64;
    let node = services::node("halfcar-client")?;
    let state = services::state_service(&node, names)?;
    let sub = state
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow!("cannot subscribe to {}: {e:?}", names.state))?;
    let listener = match a.wait {
        WaitMode::Event => Some(
            services::wakeup_service(&node, names)?
                .listener_builder()
                .create()
                .map_err(|e| anyhow!("cannot listen on {}: {e:?}", names.wakeup))?,
        ),
        WaitMode::Poll => None,
    };
    let mut csv = match &a.csv {
        Some(p) => Some(CsvRows::create(p)?),
        None => None,
    };
    realtime();
    let mut latency = Latency::new();
    let (mut received, mut gaps, mut missed) = (0u64, 0u64, 0u64);
    let (mut lost_events, mut back_events) = (0u64, 0u64);
    let mut last_seq: Option<u64> = None;
    let mut last_rx = now_ns();
    let mut last_status = now_ns();
    let mut lost = false;
    let mut latest: Option<StateSample> = None;
    let mut fail_safe_seen = false;
    'outer: loop {
        if signals::stop_requested() {
            break;
        }
        if let Some(l) = &listener {
            let _ = l.timed_wait(|_| {}, Duration::from_millis(50));
        }
        let mut got = false;
        while let Ok(Some(sample)) = sub.receive() {
            let rx = now_ns();
            let s: StateSample = *sample;
            drop(sample);
            got = true;
            latency.record(rx.saturating_sub(s.monotonic_ns));
            received += 1;
            match last_seq {
                // A restarted model counts from 1 again.
                Some(prev) if s.seq > prev + 1 => {
                    gaps += 1;
                    missed += s.seq - prev - 1;
                }
                _ => {}
            }
            last_seq = Some(s.seq);
            fail_safe_seen |= s.flags & FLAG_FAIL_SAFE != 0;
            if let Some(c) = csv.as_mut() {
                c.push(&s.row())?;
            }
            latest = Some(s);
            if a.count.is_some_and(|n| received >= n) {
                break 'outer;
            }
        }
        let now = now_ns();
        if got {
            last_rx = now;
            if lost {
                lost = false;
                back_events += 1;
                eprintln!("model back");
            }
        } else if !lost && now - last_rx > lost_after {
            lost = true;
            lost_events += 1;
            let silent_ms = (now - last_rx) as f64 / 1e6;
            let models = services::model_pids(&state);
            let dead = services::count_dead_nodes(Some(services::MODEL_NODE));
            let why = match (latest.is_some(), dead, models.as_slice()) {
                (_, n @ 1.., _) => format!(
                    "model lost: it died ({n} dead model node(s), no state for {silent_ms:.0} ms)"
                ),
                (false, 0, []) => format!(
                    "no model on prefix `{}` (start `halfcar run --service-prefix {}`)",
                    names.prefix, names.prefix
                ),
                (true, 0, []) => {
                    format!("model lost: it stopped (no state for {silent_ms:.0} ms)")
                }
                (_, 0, pids) => format!(
                    "model lost: pid {pids:?} is there but published nothing for {silent_ms:.0} ms"
                ),
            };
            eprintln!("{why}");
        }
        if !a.quiet && now - last_status >= 500_000_000 {
            last_status = now;
            if let Some(s) = &latest {
                eprintln!(
                    "seq {} t {:.3} s v {:.3} m/s flags {:#x} rejected {}",
                    s.seq,
                    s.time,
                    s.channel("speed").unwrap_or(f64::NAN),
                    s.flags,
                    s.inputs_rejected
                );
            }
        }
        if end.is_some_and(|e| now >= e) {
            break;
        }
        if !got && listener.is_none() {
            std::hint::spin_loop();
        }
    }
    if let Some(c) = csv.take() {
        c.finish()?;
    }
    let last = latest.as_ref();
    Ok(json!({
        "mode": "monitor",
        "wait": format!("{:?}", a.wait).to_lowercase(),
        "received": received,
        "seq_gaps": gaps,
        "samples_missed": missed,
        "model_lost_events": lost_events,
        "model_back_events": back_events,
        "lost_at_end": lost,
        "fail_safe_seen": fail_safe_seen,
        "latency": latency.summary(),
        "last_seq": last.map(|s| s.seq),
        "last_time_s": last.map(|s| s.time),
        "last_flags": last.map(|s| s.flags),
        "last_inputs_accepted": last.map(|s| s.inputs_accepted),
        "last_inputs_rejected": last.map(|s| s.inputs_rejected),
        "last_fail_safe_entries": last.map(|s| s.fail_safe_entries),
        "last_overruns": last.map(|s| s.overruns),
    }))
}

/// Parse `t:T_F,T_R;…` into time-sorted breakpoints.
pub fn parse_profile(text: &str) -> Result<Vec<(f64, [f64; 2])>> {
    let mut points = Vec::new();
    for part in text.split(';').map(str::trim).filter(|p| !p.is_empty()) {
        let (t, torques) = part
            .split_once(':')
            .ok_or_else(|| anyhow!("profile entry `{part}` must look like `t:T_F,T_R`"))?;
        let t = super::common::parse_number(t)?;
        let torques = parse_list::<2>(torques, "profile torques")?;
        if let Some((prev, _)) = points.last() {
            if t <= *prev {
                bail!("profile times must increase (`{part}`)");
            }
        }
        points.push((t, torques));
    }
    if points.is_empty() {
        bail!("the torque profile is empty");
    }
    Ok(points)
}

/// `realtime` is called before the loop.
fn drive(names: &Names, a: &DriveArgs, realtime: impl FnOnce()) -> Result<serde_json::Value> {
    let profile = parse_profile(&a.profile)?;
    if !(a.rate.is_finite() && a.rate > 0.0 && a.rate <= 100_000.0) {
        bail!("--rate must be between 0 and 100000 Hz, not {}", a.rate);
    }
    let end = deadline(a.duration)?;
    let node = services::node("halfcar-drive")?;
    let publisher = services::input_service(&node, names)?
        .publisher_builder()
        .create()
        .map_err(|e| anyhow!("cannot publish on {}: {e:?}", names.input))?;
    let period = (1e9 / a.rate) as u64;
    realtime();
    let start = now_ns();
    let mut next = start;
    let mut seq = 0u64;
    while !signals::stop_requested() && end.is_none_or(|e| next < e) {
        let t = (next - start) as f64 * 1e-9;
        let torque = profile
            .iter()
            .rev()
            .find(|(t0, _)| *t0 <= t)
            .map_or([0.0; 2], |(_, tq)| *tq);
        seq += 1;
        let sample = InputSample {
            seq,
            torque,
            ..Default::default()
        };
        publisher
            .send_copy(sample)
            .map_err(|e| anyhow!("cannot send input: {e:?}"))?;
        next += period;
        halfcar_hil::rt::clock::sleep_until(next);
    }
    Ok(json!({ "mode": "drive", "sent": seq }))
}

/// `realtime` is called once the files are open, before the steps.
fn lock_step(
    names: &Names,
    a: &LockStepArgs,
    realtime: impl FnOnce(),
) -> Result<serde_json::Value> {
    if a.batch == 0 || a.batch > MAX_STEPS_PER_REQUEST {
        bail!(
            "--batch must be between 1 and {MAX_STEPS_PER_REQUEST} steps per request, not {}",
            a.batch
        );
    }
    if !(a.timeout_ms.is_finite() && a.timeout_ms > 0.0) {
        bail!("--timeout-ms must be > 0, not {}", a.timeout_ms);
    }
    let timeout = (a.timeout_ms * 1e6) as u64;
    let setup = a.model.load()?;
    let (model, scenario) = (setup.model, setup.scenario);
    let node = services::node("halfcar-lockstep")?;
    let client = services::step_service(&node, names)?
        .client_builder()
        .create()
        .map_err(|e| anyhow!("cannot create a client of {}: {e:?}", names.step))?;
    // The answer to `req`, sent at `sent` [ns, `now_ns`], or `None` after
    // `timeout` [ns] or a stop signal; the whole sample as well if `whole`.
    // The clock is read once every `POLLS_PER_CLOCK` empty polls: the
    // round trip is ~2.5 µs, and each read would delay seeing the answer.
    const POLLS_PER_CLOCK: u32 = 32;
    let call = |req: StepRequest,
                sent: u64,
                timeout: u64,
                whole: bool|
     -> Result<Option<(Answer, Option<StateSample>)>> {
        let pending = client
            .send_copy(req)
            .map_err(|e| anyhow!("cannot send a step request: {e:?}"))?;
        loop {
            for _ in 0..POLLS_PER_CLOCK {
                if let Ok(Some(resp)) = pending.receive() {
                    return Ok(Some((Answer::of(&resp), whole.then(|| *resp))));
                }
                std::hint::spin_loop();
            }
            if now_ns() - sent > timeout || signals::stop_requested() {
                return Ok(None);
            }
        }
    };
    // Wait for the server: ask for the current state until one answers.
    let wait_end = now_ns() + timeout;
    let (mut last, first) = loop {
        if let Some(answered) = call(
            StepRequest::default(),
            now_ns(),
            50_000_000,
            a.csv.is_some(),
        )? {
            break answered;
        }
        if now_ns() > wait_end {
            bail!(
                "no model on prefix `{}`: nobody answers on {} (start `halfcar run --lock-step --service-prefix {}`)",
                names.prefix,
                names.step,
                names.prefix
            );
        }
    };
    let mut csv = match &a.csv {
        Some(p) => Some(CsvRows::create(p)?),
        None => None,
    };
    if let (Some(c), Some(s)) = (csv.as_mut(), first) {
        c.push(&s.row())?;
    }
    realtime();
    let mut rtt = Latency::new();
    let mut taken = 0u64;
    let mut seq = 0u64;
    let start = now_ns();
    while taken < a.steps {
        let steps = (a.steps - taken).min(a.batch as u64) as u32;
        let input = scenario.input(&model, last.time, &last.state);
        seq += 1;
        let t0 = now_ns();
        let (reply, whole) = call(
            StepRequest {
                input: InputSample::from_input(seq, &input),
                steps,
                reserved: 0,
            },
            t0,
            timeout,
            csv.is_some(),
        )?
        .ok_or_else(|| {
            anyhow!(
                "no response to step request {seq} within {} ms",
                a.timeout_ms
            )
        })?;
        rtt.record(now_ns() - t0);
        if reply.input_seq != seq {
            bail!(
                "response to request {} answered request {}",
                seq,
                reply.input_seq
            );
        }
        taken += reply.step.saturating_sub(last.step);
        if reply.step == last.step {
            bail!(
                "the model refused step request {seq} (flags {:#x})",
                reply.flags
            );
        }
        last = reply;
        if let (Some(c), Some(s)) = (csv.as_mut(), whole) {
            c.push(&s.row())?;
        }
    }
    let elapsed = (now_ns() - start) as f64 * 1e-9;
    if let Some(c) = csv.take() {
        c.finish()?;
    }
    Ok(json!({
        "mode": "lock-step",
        "steps": taken,
        "requests": seq,
        "batch": a.batch,
        "round_trip": rtt.summary(),
        "steps_per_second": taken as f64 / elapsed.max(1e-12),
        "final_time_s": last.time,
        "final_step": last.step,
    }))
}

/// What driving the model in lock-step uses of an answer. Read from the
/// response in place: each 64 bytes of it read cost a cache miss (the
/// server's core has just written them), and these fields are bytes 8–224
/// and 480–496 of the 792, 5 of its 13 cache lines; the whole sample is
/// read only for `--csv` (docs/performance.md, "Lock-step round trip").
struct Answer {
    step: u64,
    time: f64,
    state: State,
    flags: u32,
    input_seq: u64,
}

impl Answer {
    fn of(s: &StateSample) -> Answer {
        Answer {
            step: s.step,
            time: s.time,
            state: s.state(),
            flags: s.flags,
            input_seq: s.input_seq,
        }
    }
}

/// The wire form of `add`'s options; errors name the option and the value.
fn signal_spec(a: &FaultAdd, now: f64) -> Result<SignalSpec> {
    use halfcar_core::signals::Target;
    let target = Target::by_name(&a.signal).ok_or_else(|| {
        anyhow!(
            "--signal `{}`: no such sensor or input (an output channel of docs/model.md \
             other than time and step, or u.T_F, u.T_R, u.eta_F, u.eta_R, u.eta_dot_F, u.eta_dot_R)",
            a.signal
        )
    })?;
    let (target_kind, target_index) = match target {
        Target::Input(i) => (control::TARGET_INPUT, i as u32),
        Target::Output(i) => (control::TARGET_OUTPUT, i as u32),
    };
    let kind = a.kind.as_str();
    let given: [(&str, bool); 7] = [
        ("--value", a.value.is_some()),
        ("--std-dev", a.std_dev.is_some()),
        ("--seed", a.seed.is_some()),
        ("--to", a.to.is_some()),
        ("--steps", a.steps.is_some()),
        ("--step", a.step.is_some()),
        ("--rate", a.rate.is_some()),
    ];
    let uses: &[&str] = match kind {
        "replace" | "add" | "multiply" | "stuck" | "offset" | "gain" => &["--value"],
        "stuck-last" => &[],
        "noise" => &["--std-dev", "--seed"],
        "dropout" => &["--to"],
        "delay" => &["--steps"],
        "quantize" => &["--step"],
        _ => &["--rate"],
    };
    for (option, is_given) in given {
        if is_given && !uses.contains(&option) {
            bail!(
                "{option}: `{kind}` does not use it (it takes {})",
                or_none(uses)
            );
        }
        if !is_given && uses.contains(&option) && option != "--to" {
            bail!("{option}: `{kind}` needs it");
        }
    }
    let value = a.value.or(a.std_dev).or(a.step).or(a.rate).unwrap_or(0.0);
    let mode = match kind {
        "dropout" => match a.to.as_deref().unwrap_or("hold") {
            "hold" => 0,
            "zero" => 1,
            _ => 2,
        },
        "delay" => a.steps.unwrap_or(0),
        _ => 0,
    };
    let (activation, start, end) = if a.manual {
        (control::ACTIVATION_MANUAL, 0.0, 0.0)
    } else {
        (
            control::ACTIVATION_WINDOW,
            a.start.unwrap_or(now),
            a.end.unwrap_or(f64::INFINITY),
        )
    };
    let spec = SignalSpec {
        target_kind,
        target_index,
        effect: control::effect_code(kind).unwrap_or(0),
        activation,
        value,
        seed: a.seed.unwrap_or(0),
        mode,
        on: a.on as u32,
        start,
        end,
    };
    // The model checks again; checking here names the option.
    control::decode(&spec).map_err(|why| {
        let option = match why {
            Reason::BadValue => uses.first().copied().unwrap_or("--kind"),
            Reason::BadMode => uses.first().copied().unwrap_or("--kind"),
            Reason::BadWindow => "--start/--end",
            Reason::BadTarget => "--signal",
            _ => "--kind",
        };
        let shown = match option {
            "--value" => a.value.map(|v| v.to_string()),
            "--std-dev" => a.std_dev.map(|v| v.to_string()),
            "--step" => a.step.map(|v| v.to_string()),
            "--rate" => a.rate.map(|v| v.to_string()),
            "--steps" => a.steps.map(|v| v.to_string()),
            "--to" => a.to.clone(),
            "--start/--end" => Some(format!("{start}, {end}")),
            "--signal" => Some(a.signal.clone()),
            _ => Some(kind.to_string()),
        }
        .unwrap_or_default();
        anyhow!("{option} {shown}: {why}")
    })?;
    Ok(spec)
}

fn or_none(options: &[&str]) -> String {
    if options.is_empty() {
        "no parameter".into()
    } else {
        options.join(" and ")
    }
}

/// One request to the control service and its answer.
fn control_call(names: &Names, req: ControlRequest, timeout_ms: f64) -> Result<ControlResponse> {
    if !(timeout_ms.is_finite() && timeout_ms > 0.0) {
        bail!("--timeout-ms must be > 0, not {timeout_ms}");
    }
    let node = services::node("halfcar-fault")?;
    let service = services::control_service(&node, names)?;
    let client = service
        .client_builder()
        .create()
        .map_err(|e| anyhow!("cannot create a client of {}: {e:?}", names.control))?;
    let end = now_ns() + (timeout_ms * 1e6) as u64;
    let silent = || {
        anyhow!(
            "no model answered on {} within {timeout_ms} ms (is `halfcar run --service-prefix {}` running?)",
            names.control,
            names.prefix
        )
    };
    // A request sent before the model's server exists is lost: wait for it.
    while !services::has_control_server(&service) {
        if now_ns() > end || signals::stop_requested() {
            return Err(silent());
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let pending = client
        .send_copy(req)
        .map_err(|e| anyhow!("cannot send a control request: {e:?}"))?;
    loop {
        if let Ok(Some(resp)) = pending.receive() {
            return Ok(*resp);
        }
        if now_ns() > end || signals::stop_requested() {
            return Err(silent());
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// A signal in JSON (wire fields and a description; `active` in the last
/// sample, if known).
pub(crate) fn signal_json(slot: u32, spec: &SignalSpec, active: Option<bool>) -> serde_json::Value {
    let mut v = json!({
        "slot": slot,
        "signal": control::target_name(spec),
        "kind": control::effect_of_code(spec.effect).map_or("?", |e| e.name()),
        "value": spec.value,
        "seed": spec.seed,
        "mode": spec.mode,
        "manual": spec.activation == control::ACTIVATION_MANUAL,
        "on": spec.on == 1,
        "start": spec.start,
        "end": if spec.end.is_finite() { json!(spec.end) } else { json!("inf") },
        "text": control::describe(spec),
    });
    if let Some(active) = active {
        v["active"] = json!(active);
    }
    v
}

/// The status of an answer: `accepted` or the reason's name, and its text.
pub(crate) fn status_json(status: u32) -> (String, Option<String>) {
    match Reason::from_code(status) {
        None if status == 0 => ("accepted".into(), None),
        None => (format!("unknown status {status}"), None),
        Some(r) => (r.name().into(), Some(r.to_string())),
    }
}

fn fault(names: &Names, f: &FaultArgs, as_json: bool) -> Result<ExitCode> {
    let mut req = ControlRequest {
        seq: 1,
        ..Default::default()
    };
    match &f.action {
        FaultAction::Add(a) => {
            req.command = control::CMD_ADD;
            // "Now" for a window without --start: the model's time, from a list.
            let now = if a.start.is_none() && !a.manual {
                let list = ControlRequest {
                    command: control::CMD_LIST,
                    ..req
                };
                control_call(names, list, f.timeout_ms)?.time
            } else {
                0.0
            };
            req.signal = signal_spec(a, now)?;
        }
        FaultAction::Remove { slot } => {
            req.command = control::CMD_REMOVE;
            req.slot = *slot;
        }
        FaultAction::Clear => req.command = control::CMD_CLEAR,
        FaultAction::Switch { slot, state } => {
            req.command = control::CMD_SWITCH;
            req.slot = *slot;
            req.on = (state == "on") as u32;
        }
        FaultAction::List => req.command = control::CMD_LIST,
    }
    let r = control_call(names, req, f.timeout_ms)?;
    let (status, why) = status_json(r.status);
    let table: Vec<serde_json::Value> = (0..r.signals.len())
        .filter(|i| r.occupied & (1 << i) != 0)
        .map(|i| signal_json(i as u32, &r.signals[i], Some(r.active & (1 << i) != 0)))
        .collect();
    let slot = (r.slot != control::NO_SLOT).then_some(r.slot);
    if as_json {
        let summary = json!({
            "mode": "fault",
            "command": control::command_name(req.command),
            "status": status,
            "reason": why,
            "slot": slot,
            "time_s": r.time,
            "step": r.step,
            "active": r.active,
            "occupied": r.occupied,
            "changes": r.changes,
            "signals": table,
        });
        println!("{summary}");
    } else {
        let what = control::command_name(req.command);
        match (&why, slot) {
            (Some(why), _) => eprintln!("halfcar: {what} refused: {why}"),
            (None, Some(slot)) => println!(
                "{what} accepted: slot {slot}, acts from t = {} s (step {})",
                r.time,
                r.step + 1
            ),
            (None, None) => println!("{what} accepted at t = {} s (step {})", r.time, r.step),
        }
        if table.is_empty() {
            println!("no signals");
        }
        for s in &table {
            println!(
                "slot {:2}  {}  {}",
                s["slot"],
                if s["active"] == true {
                    "ACTIVE"
                } else {
                    "      "
                },
                s["text"].as_str().unwrap_or("")
            );
        }
    }
    Ok(if r.status == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}
