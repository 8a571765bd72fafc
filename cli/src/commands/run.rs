//! `halfcar run`: the model in real time, exchanging state and inputs with
//! other processes over iceoryx2 (see docs/realtime.md and docs/ipc.md).
//!
//! Two threads: the real-time thread owns the model and every iceoryx2 port
//! (ports are `!Send`) and runs `rt::cycle::Cycle` on an absolute-deadline
//! grid; the main thread drains a lock-free queue from it and does the slow
//! work (CSV, status line). With `--lock-step` the real-time thread instead
//! serves step requests and time advances only when a client asks.

use super::common::{build_plant, ModelArgs, PlantKind};
use crate::ipc::csvlog::SampleCsv;
use crate::ipc::gate::InputGate;
use crate::ipc::payload::{StateSample, FLAG_FAIL_SAFE};
use crate::ipc::services::{self, ModelPorts, Names};
use crate::rt::clock::{now_ns, wait_until};
use crate::rt::cycle::{Cycle, CycleStats};
use crate::rt::pacer::{OverrunCounts, OverrunPolicy, Pacer};
use crate::rt::stats::Summary;
use crate::rt::{sched, signals};
use crate::scenario::Scenario;
use anyhow::{bail, Context, Result};
use halfcar_core::Model;
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Capacity of the queue from the real-time thread to the logger [samples].
const LOG_QUEUE: usize = 4096;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Loop rate [Hz] (default: 1 / (dt · steps-per-period), 1 kHz for the built-in scenario).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Model steps per period.
    #[arg(long, default_value_t = 1)]
    pub steps_per_period: u32,
    /// Model step [s] (default: period / steps-per-period when --rate is given, else the scenario's).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Integrator: rk4, semi-implicit-euler, linearly-implicit-euler (default: the scenario's).
    #[arg(long)]
    pub integrator: Option<String>,
    /// Integrator substeps per model step (default: the scenario's).
    #[arg(long)]
    pub substeps: Option<u32>,
    /// Which model: nonlinear or linear (default: the scenario's).
    #[arg(long = "model", value_enum)]
    pub plant: Option<PlantKind>,
    /// Wall-clock duration [s] (default: until Ctrl-C or SIGTERM).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Pin the loop thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority of the loop thread (1–99); warns and goes on if refused.
    #[arg(long)]
    pub priority: Option<i32>,
    /// Sleep until this long before each deadline, then spin [µs].
    #[arg(long, default_value_t = 0.0)]
    pub spin_us: f64,
    /// What to do with missed periods.
    #[arg(long, value_enum, default_value_t = OverrunPolicy::Skip)]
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
    /// Lock-step: serve step requests; time advances only when a client asks.
    #[arg(long)]
    pub lock_step: bool,
    /// Log every model step to this CSV (written by a separate thread).
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No status line.
    #[arg(long)]
    pub quiet: bool,
}

/// Validated settings.
struct Settings {
    rate_hz: f64,
    plant: PlantKind,
    period_ns: u64,
    spin_ns: u64,
    end_ns: Option<u64>,
    max_catch_up: u64,
    input_timeout_ns: u64,
}

impl Args {
    /// The scenario (`--scenario` or the built-in standing start) with this
    /// command's overrides; its `dt · steps-per-period` is the loop period.
    fn scenario(&self) -> Result<Scenario> {
        if self.steps_per_period == 0 || self.steps_per_period > 10_000 {
            bail!("--steps-per-period must be between 1 and 10000");
        }
        let mut s = self.model.scenario()?;
        let spp = self.steps_per_period as f64;
        match (self.rate, self.dt) {
            (Some(rate), _) if !(rate.is_finite() && rate > 0.0 && rate <= 100_000.0) => {
                bail!("--rate must be between 0 and 100000 Hz")
            }
            (Some(rate), None) => s.step.dt = 1.0 / rate / spp,
            (_, Some(dt)) => s.step.dt = dt,
            (None, None) => {}
        }
        if let Some(n) = self.substeps {
            s.step.substeps = n;
        }
        if let Some(name) = &self.integrator {
            s.step.integrator =
                crate::scenario::file::integrator_from_name(name).map_err(anyhow::Error::msg)?;
        }
        if let Some(kind) = self.plant {
            s.model = kind;
        }
        s.wings |= self.model.wings;
        s.step
            .validate()
            .map_err(|e| anyhow::anyhow!("--dt/--substeps: {e}"))?;
        Ok(s)
    }

    /// Loop rate [Hz]: `--rate`, or one period per `steps-per-period` model steps.
    fn rate(&self, scenario: &Scenario) -> f64 {
        self.rate
            .unwrap_or(1.0 / (scenario.step.dt * self.steps_per_period as f64))
    }

    fn settings(&self, scenario: &Scenario) -> Result<Settings> {
        let rate_hz = self.rate(scenario);
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 100_000.0) {
            bail!("the loop rate 1/(dt*steps-per-period) = {rate_hz} Hz must be between 0 and 100000 Hz");
        }
        let positive = |v: f64, what: &str| -> Result<f64> {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                bail!("{what} must be a finite number >= 0")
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
        if let Some(p) = self.priority {
            if !(1..=99).contains(&p) {
                bail!("--priority must be between 1 and 99");
            }
        }
        Ok(Settings {
            rate_hz,
            plant: scenario.model,
            period_ns,
            spin_ns,
            end_ns,
            max_catch_up,
            input_timeout_ns,
        })
    }
}

/// What the real-time thread hands back.
struct LoopReport {
    stats: CycleStats,
    overruns: OverrunCounts,
    last: StateSample,
    cleaned: usize,
    warnings: Vec<String>,
}

pub fn run(args: Args) -> Result<ExitCode> {
    let scenario = args.scenario()?;
    let settings = args.settings(&scenario)?;
    let names = Names::new(&args.service_prefix)?;
    let mut params = args.model.params()?;
    params.wings = scenario.wings;
    let model = Model::new(params).map_err(|e| anyhow::anyhow!("invalid parameters: {e}"))?;
    let initial = scenario.initial_state(&model)?;
    let input0 = scenario.input(&model, 0.0, &initial);
    let plant = build_plant(scenario.model, &model, &scenario, initial, input0)?;
    let mut csv = match &args.csv {
        Some(path) => Some(SampleCsv::create(path)?),
        None => None,
    };
    signals::install();

    let mut queue: Box<heapless::spsc::Queue<StateSample, LOG_QUEUE>> =
        Box::new(heapless::spsc::Queue::new());
    let (producer, mut consumer) = queue.split();
    let done = AtomicBool::new(false);
    let gate = InputGate::new(scenario.step.limits, settings.input_timeout_ns);
    let log_every_step = csv.is_some();

    // Held for the whole run: the PM QoS request ends when the file closes.
    let _dma_latency = if args.no_dma_latency || args.lock_step {
        None
    } else {
        sched::hold_cpu_dma_latency(0)
            .map_err(|w| eprintln!("halfcar: warning: {w}"))
            .ok()
    };
    let report = std::thread::scope(|scope| -> Result<LoopReport> {
        let rt = std::thread::Builder::new()
            .name("halfcar-rt".into())
            .stack_size(8 << 20)
            .spawn_scoped(scope, || {
                let result = (|| {
                    let warnings = sched::make_realtime(args.priority, args.cpu, !args.no_mlock);
                    for w in &warnings {
                        eprintln!("halfcar: warning: {w}");
                    }
                    let (ports, cleaned) = ModelPorts::open(&names)?;
                    if cleaned > 0 {
                        eprintln!("halfcar: cleaned up {cleaned} dead iceoryx2 node(s)");
                    }
                    let mut cycle = Cycle::new(
                        plant,
                        model,
                        scenario.clone(),
                        gate,
                        ports,
                        args.steps_per_period,
                        &input0,
                    );
                    cycle.log_every_step = log_every_step;
                    cycle.log = Some(producer);
                    let overruns = if args.lock_step {
                        lock_step_loop(&mut cycle, &names, &settings)?
                    } else {
                        clocked_loop(&mut cycle, &settings, args.overrun)
                    };
                    Ok(LoopReport {
                        last: *cycle.sample(),
                        stats: std::mem::take(&mut cycle.stats),
                        overruns,
                        cleaned,
                        warnings,
                    })
                })();
                done.store(true, Ordering::SeqCst);
                result
            })
            .context("cannot start the real-time thread")?;

        // Slow work on this thread: CSV rows and the status line.
        let mut last_status = now_ns();
        let mut latest: Option<StateSample> = None;
        loop {
            let finished = done.load(Ordering::SeqCst);
            while let Some(sample) = consumer.dequeue() {
                if let Some(csv) = csv.as_mut() {
                    csv.write(&sample)?;
                }
                latest = Some(sample);
            }
            let now = now_ns();
            if !args.quiet && now - last_status >= 500_000_000 {
                last_status = now;
                if let Some(s) = &latest {
                    eprintln!("{}", status_line(s));
                }
            }
            if finished {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        if let Some(csv) = csv.as_mut() {
            csv.flush()?;
        }
        rt.join()
            .map_err(|_| anyhow::anyhow!("the real-time thread panicked"))?
    })?;
    summarize(&args, &settings, &report)
}

/// The wall-clock loop: wait for each deadline, run the period, apply the
/// overrun policy.
fn clocked_loop(cycle: &mut Cycle, settings: &Settings, policy: OverrunPolicy) -> OverrunCounts {
    cycle.publish_current();
    let mut pacer = Pacer::new(now_ns(), settings.period_ns, policy, settings.max_catch_up);
    loop {
        let deadline = pacer.deadline();
        if signals::stop_requested() || settings.end_ns.is_some_and(|end| deadline > end) {
            break;
        }
        let woke = wait_until(deadline, settings.spin_ns);
        cycle.stats.wake.record(woke - deadline);
        cycle.period(woke);
        let extra = pacer.advance(now_ns());
        cycle.overruns = pacer.counts().overruns;
        for _ in 0..extra {
            cycle.period(now_ns());
        }
    }
    pacer.counts()
}

/// Lock-step: serve step requests until stopped. Spins while requests keep
/// coming (for a low round-trip time), sleeps 100 µs between polls after
/// 1 ms without one.
fn lock_step_loop(cycle: &mut Cycle, names: &Names, settings: &Settings) -> Result<OverrunCounts> {
    let server = services::step_service(&cycle.ports.node, names)?
        .server_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("cannot create the lock-step server: {e:?}"))?;
    cycle.publish_current();
    let mut last_request = now_ns();
    loop {
        let now = now_ns();
        if signals::stop_requested() || settings.end_ns.is_some_and(|end| now > end) {
            break;
        }
        if cycle.serve(&server) > 0 {
            last_request = now_ns();
        } else if now - last_request > 1_000_000 {
            std::thread::sleep(Duration::from_micros(100));
        } else {
            std::hint::spin_loop();
        }
    }
    Ok(OverrunCounts::default())
}

/// One status line: time, speed, pitch, tire loads, overruns, fail-safe.
fn status_line(s: &StateSample) -> String {
    let ch = |n: &str| s.channel(n).unwrap_or(f64::NAN);
    format!(
        "t {:9.3} s  v {:7.3} m/s  pitch {:+7.3} deg  Fn F {:7.1} N  R {:7.1} N  overruns {}  rejected {}{}",
        s.time,
        ch("speed"),
        ch("pitch").to_degrees(),
        ch("normal_force_F"),
        ch("normal_force_R"),
        s.overruns,
        s.inputs_rejected,
        if s.flags & FLAG_FAIL_SAFE != 0 { "  FAIL-SAFE" } else { "" }
    )
}

fn summarize(args: &Args, settings: &Settings, r: &LoopReport) -> Result<ExitCode> {
    let (wake, compute, publish): (Summary, Summary, Summary) = (
        r.stats.wake.summary(),
        r.stats.compute.summary(),
        r.stats.publish.summary(),
    );
    let s = &r.last;
    let summary = json!({
        "mode": if args.lock_step { "lock-step" } else { "clocked" },
        "model": format!("{:?}", settings.plant).to_lowercase(),
        "rate_hz": settings.rate_hz,
        "period_us": settings.period_ns as f64 / 1e3,
        "steps_per_period": args.steps_per_period,
        "dt_s": s.time / (s.step.max(1) as f64),
        "overrun_policy": args.overrun,
        "periods": r.stats.periods,
        "steps": s.step,
        "sim_time_s": s.time,
        "samples_published": s.seq,
        "speed_mps": s.channel("speed"),
        "overruns": r.overruns,
        "wake_latency": wake,
        "compute": compute,
        "publish": publish,
        "inputs_accepted": s.inputs_accepted,
        "inputs_rejected": s.inputs_rejected,
        "fail_safe_entries": s.fail_safe_entries,
        "fail_safe_at_end": s.flags & FLAG_FAIL_SAFE != 0,
        "step_errors": s.step_errors,
        "publish_failures": r.stats.publish_failures,
        "log_dropped": r.stats.log_dropped,
        "dead_nodes_cleaned": r.cleaned,
        "warnings": r.warnings,
        "services": {
            "prefix": args.service_prefix,
        },
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "periods         {} at {} Hz, {} steps, simulated {:.3} s",
            r.stats.periods, settings.rate_hz, s.step, s.time
        );
        println!(
            "speed           {:.3} m/s",
            s.channel("speed").unwrap_or(f64::NAN)
        );
        println!(
            "overruns        {} ({} periods missed, {} slipped, worst {})",
            r.overruns.overruns,
            r.overruns.missed_periods,
            r.overruns.slipped_periods,
            r.overruns.worst_missed
        );
        println!("wake latency    {wake}");
        println!("compute         {compute}");
        println!("publish         {publish}");
        println!(
            "inputs          {} accepted, {} rejected, fail-safe entered {} times",
            s.inputs_accepted, s.inputs_rejected, s.fail_safe_entries
        );
        if r.stats.log_dropped > 0 {
            println!("log dropped     {} samples", r.stats.log_dropped);
        }
    }
    Ok(ExitCode::SUCCESS)
}
