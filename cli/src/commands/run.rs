//! `halfcar run`: the model in real time, exchanging state and inputs with
//! other processes over iceoryx2 (see docs/realtime.md and docs/ipc.md).
//!
//! The serving itself is `halfcar_hil::server`; this command checks the
//! options, builds the plant and shows what happened (status line, CSV,
//! summary).

use super::common::{parse_plant, ModelArgs, StepArgs};
use anyhow::{anyhow, bail, Context, Result};
use halfcar_core::{Plant, PlantKind};
use halfcar_hil::ipc::control;
use halfcar_hil::ipc::payload::{
    StateSample, FLAG_AIRBORNE, FLAG_FAIL_SAFE, FLAG_LOCK_STEP, FLAG_OVERTURNED,
};
use halfcar_hil::ipc::services::{self, Names};
use halfcar_hil::recording::{LiveRecording, LiveSummary};
use halfcar_hil::rt::clock::now_ns;
use halfcar_hil::rt::pacer::OverrunPolicy;
use halfcar_hil::rt::stats::Summary;
use halfcar_hil::server::{self, InitialSignal, Report, SampleSink, SignalChange};
use halfcar_sim::record::CsvRows;
use halfcar_sim::run::plant_for;
use halfcar_sim::scenario::Overrides;
use halfcar_sim::testing::Spec;
use halfcar_sim::Scenario;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Loop rate [Hz] (default: 1 / (dt · steps-per-period), 1 kHz for the built-in scenario).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Model steps per period (1–10000).
    #[arg(long, default_value_t = 1)]
    pub steps_per_period: u32,
    #[command(flatten)]
    pub step: StepArgs,
    /// Which model: nonlinear or linear (default: the scenario's).
    #[arg(long = "model", value_parser = parse_plant)]
    pub plant: Option<PlantKind>,
    /// Wall-clock duration [s] (default: until Ctrl-C or SIGTERM).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Pin the loop thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority of the loop thread (1–99); warns and goes on if refused.
    #[arg(long, value_parser = clap::value_parser!(i32).range(1..=99))]
    pub priority: Option<i32>,
    /// Sleep until this long before each deadline, then spin [µs].
    #[arg(long, default_value_t = 0.0)]
    pub spin_us: f64,
    /// What to do with missed periods: skip or catch-up.
    #[arg(long, default_value = "skip", value_parser = parse_overrun)]
    pub overrun: OverrunPolicy,
    /// Longest stall caught up under `--overrun catch-up` [ms].
    #[arg(long, default_value_t = 1000.0)]
    pub max_catch_up_ms: f64,
    /// Do not lock memory (mlockall) or prefault the stack.
    #[arg(long)]
    pub no_mlock: bool,
    /// Do not hold /dev/cpu_dma_latency at 0 µs (which keeps the CPUs out of
    /// deep idle states during the run, as cyclictest does).
    #[arg(long)]
    pub no_dma_latency: bool,
    /// Prefix of the iceoryx2 service names (`<prefix>/state`, …).
    #[arg(long, default_value = services::DEFAULT_PREFIX)]
    pub service_prefix: String,
    /// Go fail-safe (torques zero) when no valid client input came for this long [ms].
    #[arg(long, default_value_t = 100.0)]
    pub input_timeout: f64,
    /// Lock-step: serve step requests; time advances only when a client asks
    /// (at most 10000 steps per request; larger requests are refused, flagged
    /// and counted). One model per --service-prefix.
    #[arg(long)]
    pub lock_step: bool,
    /// Log every model step to this CSV (written by a separate thread).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Record every model step, the client inputs and events to this MCAP
    /// file (docs/recording.md; written by a separate thread, never waited for).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Start with the `[[override]]` and `[[fault]]` sections of this test
    /// file on the bench (docs/testing.md; its events are not evaluated:
    /// signals they switch start as manual ones, for `client fault switch`).
    #[arg(long, value_name = "TEST.toml")]
    pub signals: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No status line.
    #[arg(long)]
    pub quiet: bool,
}

/// `--overrun` values.
fn parse_overrun(name: &str) -> Result<OverrunPolicy, String> {
    OverrunPolicy::ALL
        .into_iter()
        .find(|p| p.name() == name)
        .ok_or_else(|| format!("`{name}` is not a policy; use skip or catch-up"))
}

impl Args {
    /// The scenario (`--scenario` or the built-in standing start) with this
    /// command's overrides; its `dt · steps-per-period` is the loop period.
    fn apply(&self, scenario: &mut Scenario) -> Result<()> {
        if self.steps_per_period == 0 || self.steps_per_period > 10_000 {
            bail!(
                "--steps-per-period must be between 1 and 10000, not {}",
                self.steps_per_period
            );
        }
        let spp = self.steps_per_period as f64;
        let dt = match (self.rate, self.step.dt) {
            (Some(rate), _) if !(rate.is_finite() && rate > 0.0 && rate <= 100_000.0) => {
                bail!("--rate must be between 0 and 100000 Hz, not {rate}")
            }
            (Some(rate), None) => Some(1.0 / rate / spp),
            (_, dt) => dt,
        };
        scenario.apply(&Overrides {
            dt,
            model: self.plant,
            ..self.step.overrides()
        })
    }

    /// Loop rate [Hz]: `--rate`, or one period per `steps-per-period` model steps.
    fn rate(&self, scenario: &Scenario) -> f64 {
        self.rate
            .unwrap_or(1.0 / (scenario.step.dt * self.steps_per_period as f64))
    }

    fn settings(&self, scenario: &Scenario) -> Result<server::Settings> {
        let rate_hz = self.rate(scenario);
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 100_000.0) {
            bail!("the loop rate 1/(dt*steps-per-period) = {rate_hz} Hz must be between 0 and 100000 Hz");
        }
        let positive = |v: f64, what: &str| -> Result<f64> {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                bail!("{what} must be a finite number >= 0, not {v}")
            }
        };
        let period_ns = (1e9 / rate_hz).round() as u64;
        let spin_ns = (positive(self.spin_us, "--spin-us")? * 1e3) as u64;
        if spin_ns >= period_ns {
            bail!("--spin-us must be shorter than the period");
        }
        let end_ns = match self.duration {
            Some(d) => Some(now_ns() + (positive(d, "--duration")? * 1e9) as u64),
            None => None,
        };
        let max_catch_up = ((positive(self.max_catch_up_ms, "--max-catch-up-ms")? * 1e6) as u64
            / period_ns)
            .max(1);
        let input_timeout_ns = (positive(self.input_timeout, "--input-timeout")? * 1e6) as u64;
        Ok(server::Settings {
            names: Names::new(&self.service_prefix)?,
            period_ns,
            spin_ns,
            end_ns,
            max_catch_up,
            overrun: self.overrun,
            input_timeout_ns,
            steps_per_period: self.steps_per_period,
            lock_step: self.lock_step,
            priority: self.priority,
            cpu: self.cpu,
            lock_memory: !self.no_mlock,
            hold_dma_latency: !self.no_dma_latency,
            log_every_step: self.csv.is_some() || self.record.is_some(),
            scenario_road: false,
            max_steps: None,
            run_control: None,
            lossless_log: false,
            hold_for_client: false,
            signals: match &self.signals {
                Some(path) => initial_signals(path)?,
                None => Vec::new(),
            },
        })
    }
}

/// The signals of a test file, in its order (slots 0, 1, …).
fn initial_signals(path: &std::path::Path) -> Result<Vec<InitialSignal>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read --signals {}", path.display()))?;
    let spec = Spec::from_toml(&text).map_err(|e| anyhow!("{}: {e:#}", path.display()))?;
    Ok(spec
        .signals
        .iter()
        .map(|s| InitialSignal {
            signal: s.signal,
            on: s.on_at_start,
        })
        .collect())
}

/// The slow side of a served run: CSV rows, the status line, the log of
/// signal changes.
struct Shown {
    csv: Option<CsvRows>,
    recording: Option<LiveRecording>,
    quiet: bool,
    latest: Option<StateSample>,
    last_status: u64,
    changes: Vec<SignalChange>,
}

impl SampleSink for Shown {
    fn sample(&mut self, sample: &StateSample) -> Result<()> {
        if let Some(csv) = self.csv.as_mut() {
            csv.push(&sample.row())?;
        }
        if let Some(r) = self.recording.as_mut() {
            r.sample(sample)?;
        }
        self.latest = Some(*sample);
        Ok(())
    }

    fn signal_change(&mut self, change: &SignalChange) -> Result<()> {
        if let Some(r) = self.recording.as_mut() {
            r.signal_change(change)?;
        }
        if !self.quiet {
            eprintln!("{}", change_line(change));
        }
        self.changes.push(*change);
        Ok(())
    }

    fn tick(&mut self) -> Result<()> {
        if let Some(r) = self.recording.as_mut() {
            r.tick()?;
        }
        let now = now_ns();
        if !self.quiet && now - self.last_status >= 500_000_000 {
            self.last_status = now;
            if let Some(s) = &self.latest {
                eprintln!("{}", status_line(s));
            }
        }
        Ok(())
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    let mut setup = args.model.load()?;
    args.apply(&mut setup.scenario)?;
    let settings = args.settings(&setup.scenario)?;
    let recording = match &args.record {
        Some(path) => Some(super::record::live_recording(
            path,
            "run",
            &setup,
            &args.model.sources(),
            &args.service_prefix,
            &[
                ("rate_hz", format!("{:?}", args.rate(&setup.scenario))),
                ("steps_per_period", args.steps_per_period.to_string()),
                ("lock_step", args.lock_step.to_string()),
            ],
        )?),
        None => None,
    };
    let (scenario, model) = (&setup.scenario, setup.model);
    let plant = plant_for(&model, scenario)?;
    let input0 = scenario.input(&model, 0.0, plant.state());
    let mut shown = Shown {
        csv: args.csv.as_deref().map(CsvRows::create).transpose()?,
        recording,
        quiet: args.quiet,
        latest: None,
        last_status: now_ns(),
        changes: Vec::new(),
    };
    let report = server::serve(plant, model, scenario, input0, &settings, &mut shown)?;
    if let Some(csv) = shown.csv.take() {
        csv.finish()?;
    }
    let recorded = shown
        .recording
        .take()
        .map(LiveRecording::finish)
        .transpose()?;
    summarize(
        &args,
        scenario,
        &settings,
        &report,
        recorded.as_ref(),
        &shown.changes,
    )
}

/// A handled control request in words, with its model time.
fn change_line(c: &SignalChange) -> String {
    let what = control::command_name(c.request.command);
    let slot = if c.slot == control::NO_SLOT {
        String::new()
    } else {
        format!(" slot {}", c.slot)
    };
    let signal = if c.signal.target_kind == control::TARGET_NONE {
        String::new()
    } else {
        format!(": {}", control::describe(&c.signal))
    };
    match control::Reason::from_code(c.status) {
        None => format!("t {:9.3} s  signal {what}{slot}{signal}", c.time),
        Some(why) => format!("t {:9.3} s  signal {what} refused: {why}", c.time),
    }
}

/// A handled control request in the JSON summary.
fn change_json(c: &SignalChange) -> serde_json::Value {
    let (status, reason) = super::client::status_json(c.status);
    json!({
        "time_s": c.time,
        "step": c.step,
        "command": control::command_name(c.request.command),
        "status": status,
        "reason": reason,
        "slot": (c.slot != control::NO_SLOT).then_some(c.slot),
        "signal": (c.signal.target_kind != control::TARGET_NONE)
            .then(|| super::client::signal_json(c.slot, &c.signal, None)),
    })
}

/// The events of the run so far (`overturned`, `airborne`), from the flags.
fn events(s: &StateSample) -> Vec<&'static str> {
    [(FLAG_OVERTURNED, "overturned"), (FLAG_AIRBORNE, "airborne")]
        .into_iter()
        .filter(|(bit, _)| s.flags & bit != 0)
        .map(|(_, name)| name)
        .collect()
}

/// One status line: time, speed, pitch, tire loads, then overruns and
/// fail-safe (clocked) or requests (lock-step).
fn status_line(s: &StateSample) -> String {
    let ch = |n: &str| s.channel_true(n).unwrap_or(f64::NAN);
    let tail = if s.flags & FLAG_LOCK_STEP != 0 {
        format!(
            "requests {} (refused {})  steps {}  rejected inputs {}",
            s.requests_served, s.requests_rejected, s.step, s.inputs_rejected
        )
    } else {
        format!(
            "overruns {}  rejected {}  lost {}{}",
            s.overruns,
            s.inputs_rejected + s.inputs_out_of_order,
            s.inputs_lost,
            if s.flags & FLAG_FAIL_SAFE != 0 {
                "  FAIL-SAFE"
            } else {
                ""
            }
        )
    };
    format!(
        "t {:9.3} s  v {:7.3} m/s  pitch {:+7.3} deg  Fn F {:7.1} N  R {:7.1} N  {tail}",
        s.time,
        ch("speed"),
        ch("pitch").to_degrees(),
        ch("normal_force_F"),
        ch("normal_force_R"),
    )
}

fn summarize(
    args: &Args,
    scenario: &Scenario,
    settings: &server::Settings,
    r: &Report,
    recorded: Option<&LiveSummary>,
    changes: &[SignalChange],
) -> Result<ExitCode> {
    let lock_step = args.lock_step;
    let rate_hz = 1e9 / settings.period_ns as f64;
    let (wake, compute, step_compute, publish): (Summary, Summary, Summary, Summary) = (
        r.stats.wake.summary(),
        r.stats.compute.summary(),
        r.stats.step_compute.summary(),
        r.stats.publish.summary(),
    );
    let s = &r.last;
    // In lock-step there is no clock: no rate, period, wake-up or overruns;
    // the requests are what happened.
    let clocked = |v: serde_json::Value| {
        if lock_step {
            serde_json::Value::Null
        } else {
            v
        }
    };
    let summary = json!({
        "mode": if lock_step { "lock-step" } else { "clocked" },
        "model": scenario.model.name(),
        "rate_hz": clocked(json!(rate_hz)),
        "period_us": clocked(json!(settings.period_ns as f64 / 1e3)),
        "steps_per_period": clocked(json!(args.steps_per_period)),
        "dt_s": scenario.step.dt,
        "overrun_policy": clocked(json!(args.overrun.name())),
        "periods": r.stats.periods,
        "requests": r.stats.requests,
        "requests_rejected": r.stats.requests_rejected,
        "max_steps_per_request": halfcar_hil::ipc::payload::MAX_STEPS_PER_REQUEST,
        "steps": s.step,
        "sim_time_s": s.time,
        "samples_published": s.seq,
        "speed_mps": s.channel_true("speed"),
        "overruns": r.overruns,
        "wake_latency": clocked(json!(wake)),
        "compute": compute,
        "step_compute": step_compute,
        "publish": publish,
        "inputs_accepted": s.inputs_accepted,
        "inputs_rejected": s.inputs_rejected,
        "inputs_out_of_order": s.inputs_out_of_order,
        "inputs_lost": s.inputs_lost,
        "fail_safe_entries": s.fail_safe_entries,
        "fail_safe_at_end": s.flags & FLAG_FAIL_SAFE != 0,
        "events": events(s),
        "step_errors": s.step_errors,
        "publish_failures": r.stats.publish_failures,
        "log_dropped": r.stats.log_dropped,
        "dead_nodes_cleaned": r.cleaned,
        "warnings": r.warnings,
        "services": {
            "prefix": args.service_prefix,
        },
        "recording": recorded.map(super::record::summary_json),
        "signals": {
            "active_at_end": s.signals_active,
            "control_requests": r.stats.control_requests,
            "control_refused": r.stats.control_refused,
            "changes": changes.iter().map(change_json).collect::<Vec<_>>(),
            "changes_dropped": r.stats.changes_dropped,
        },
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(ExitCode::SUCCESS);
    }
    if lock_step {
        println!(
            "requests        {} served ({} refused), {} steps of {} s, simulated {:.3} s",
            r.stats.requests, r.stats.requests_rejected, s.step, scenario.step.dt, s.time
        );
    } else {
        println!(
            "periods         {} at {} Hz, {} steps of {} s, simulated {:.3} s",
            r.stats.periods, rate_hz, s.step, scenario.step.dt, s.time
        );
    }
    println!(
        "speed           {:.3} m/s",
        s.channel_true("speed").unwrap_or(f64::NAN)
    );
    if lock_step {
        println!("request compute {compute}");
        println!("step compute    {step_compute}");
    } else {
        println!(
            "overruns        {} ({} periods missed, {} slipped, worst {})",
            r.overruns.overruns,
            r.overruns.missed_periods,
            r.overruns.slipped_periods,
            r.overruns.worst_missed
        );
        println!("wake latency    {wake}");
        println!("compute         {compute}");
    }
    println!("publish         {publish}");
    println!(
        "inputs          {} accepted, {} rejected, {} out of order, {} lost, fail-safe entered {} times",
        s.inputs_accepted,
        s.inputs_rejected,
        s.inputs_out_of_order,
        s.inputs_lost,
        s.fail_safe_entries
    );
    if r.stats.log_dropped > 0 {
        println!("log dropped     {} samples", r.stats.log_dropped);
    }
    if r.stats.control_requests > 0 {
        println!(
            "signal control  {} requests ({} refused), {} changes, {} not logged",
            r.stats.control_requests,
            r.stats.control_refused,
            s.signal_changes,
            r.stats.changes_dropped
        );
        for c in changes {
            println!("  {}", change_line(c));
        }
    }
    if s.flags & FLAG_OVERTURNED != 0 {
        println!("WARNING         the car overturned (frame beyond ±90°) during the run");
    }
    if s.flags & FLAG_AIRBORNE != 0 {
        println!("WARNING         both tires were off the road for 0.5 s during the run");
    }
    if let Some(rec) = recorded {
        println!("{}", super::record::summary_line(rec));
    }
    Ok(ExitCode::SUCCESS)
}
