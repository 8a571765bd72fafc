//! Serving the model: the clocked loop (a period on an absolute-deadline
//! grid) and the lock-step loop (a step only when a client asks), each on
//! a real-time thread of its own; see docs/realtime.md and docs/ipc.md.
//!
//! Two threads: the real-time thread owns the plant and every iceoryx2 port
//! (ports are `!Send`) and runs `cycle::Cycle`; the calling thread drains a
//! lock-free queue from it and hands each sample to a `SampleSink` (CSV,
//! status line), so slow work never runs on the loop.

pub mod cycle;

use crate::ipc::gate::InputGate;
use crate::ipc::payload::StateSample;
use crate::ipc::services::{self, ModelPorts, Names};
use crate::rt::clock::{now_ns, wait_until};
use crate::rt::pacer::{OverrunCounts, OverrunPolicy, Pacer};
use crate::rt::{sched, signals};
use anyhow::{Context, Result};
use cycle::{Cycle, CycleStats};
pub use cycle::{InitialSignal, SignalChange};
use halfcar_core::{AnyPlant, Input, Model};
use halfcar_sim::Scenario;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

/// Capacity of the queue from the real-time thread to the sink [samples].
pub const LOG_QUEUE: usize = 4096;
/// Capacity of the queue of handled control requests to the sink; at most
/// `CONTROL_REQUESTS_PER_PERIOD` arrive per period and the sink drains it
/// every 2 ms, so it overflows (counted) only if the sink stalls.
pub const CHANGE_QUEUE: usize = 256;

/// How to serve (validated by the caller).
#[derive(Clone, Debug)]
pub struct Settings {
    /// Service names.
    pub names: Names,
    /// Loop period [ns] (clocked mode).
    pub period_ns: u64,
    /// Spin this long before each deadline instead of sleeping [ns].
    pub spin_ns: u64,
    /// Stop at this `CLOCK_MONOTONIC` time [ns], if given.
    pub end_ns: Option<u64>,
    /// Longest catch-up under `OverrunPolicy::CatchUp` [periods].
    pub max_catch_up: u64,
    /// What to do with missed periods.
    pub overrun: OverrunPolicy,
    /// Fail-safe after this long without valid client input [ns].
    pub input_timeout_ns: u64,
    /// Model steps per period.
    pub steps_per_period: u32,
    /// Serve step requests instead of running on the clock.
    pub lock_step: bool,
    /// SCHED_FIFO priority of the loop thread.
    pub priority: Option<i32>,
    /// CPU to pin the loop thread to.
    pub cpu: Option<usize>,
    /// Lock memory and prefault the stack.
    pub lock_memory: bool,
    /// Hold `/dev/cpu_dma_latency` at 0 µs during a clocked run.
    pub hold_dma_latency: bool,
    /// Hand every published sample to the sink (else the last of each period).
    pub log_every_step: bool,
    /// Take the road under the tires from the scenario (at every
    /// integrator stage, as offline) and only the torques from the client.
    pub scenario_road: bool,
    /// Take no step beyond this many; later lock-step requests are answered
    /// with `FLAG_STOPPING`, and the clocked loop publishes the last sample
    /// with it every period (a test's end).
    pub max_steps: Option<u64>,
    /// Flags another thread uses to end the run.
    pub run_control: Option<Arc<RunControl>>,
    /// Clocked: no step until the first valid client input (`Cycle::hold_for_client`).
    pub hold_for_client: bool,
    /// Lock-step: the loop waits for room in the sink's queue rather than
    /// drop a sample (for a sink that judges every step; it must never
    /// stop draining before the loop ends).
    pub lossless_log: bool,
    /// Overrides and faults the run starts with, in slots 0, 1, … (at most
    /// `cycle::Bench`'s 64; clients change them through the control service).
    pub signals: Vec<InitialSignal>,
}

/// How another thread ends a run (e.g. a test runner that judges the
/// samples): first `stopping` (no more steps; lock-step requests are still
/// answered and the clocked loop still publishes, with `FLAG_STOPPING`, so
/// the client can exit cleanly), then `finished` (the loop returns).
#[derive(Debug, Default)]
pub struct RunControl {
    /// Take no more steps; answer every request with `FLAG_STOPPING`.
    pub stopping: AtomicBool,
    /// Leave the loop.
    pub finished: AtomicBool,
}

/// What a served run did.
pub struct Report {
    /// Timing and counts of the loop.
    pub stats: CycleStats,
    /// Overruns (clocked mode).
    pub overruns: OverrunCounts,
    /// The last sample published.
    pub last: StateSample,
    /// Dead iceoryx2 nodes cleaned up at the start.
    pub cleaned: usize,
    /// Real-time settings that were refused (the run went on).
    pub warnings: Vec<String>,
}

/// Where the samples of the loop go, on the calling thread.
pub trait SampleSink {
    /// One sample from the loop's queue.
    fn sample(&mut self, sample: &StateSample) -> Result<()>;
    /// A control request the loop handled (accepted or refused; not the
    /// accepted `list`s), in the order handled.
    fn signal_change(&mut self, change: &SignalChange) -> Result<()> {
        let _ = change;
        Ok(())
    }
    /// About every 2 ms while the loop runs, after the queue was drained.
    fn tick(&mut self) -> Result<()> {
        Ok(())
    }
}

/// Serve `plant` (started at the scenario's initial state with `input0` in
/// effect) until the duration ends or a stop signal comes.
pub fn serve(
    plant: AnyPlant,
    model: Model,
    scenario: &Scenario,
    input0: Input,
    settings: &Settings,
    sink: &mut dyn SampleSink,
) -> Result<Report> {
    signals::install();
    let mut queue: Box<heapless::spsc::Queue<StateSample, LOG_QUEUE>> =
        Box::new(heapless::spsc::Queue::new());
    let (producer, mut consumer) = queue.split();
    let mut change_queue: Box<heapless::spsc::Queue<SignalChange, CHANGE_QUEUE>> =
        Box::new(heapless::spsc::Queue::new());
    let (change_producer, mut change_consumer) = change_queue.split();
    let done = AtomicBool::new(false);
    let gate = InputGate::new(scenario.step.limits, settings.input_timeout_ns);

    // Held for the whole run: the PM QoS request ends when the file closes.
    let _dma_latency = if settings.hold_dma_latency && !settings.lock_step {
        sched::hold_cpu_dma_latency(0)
            .map_err(|w| eprintln!("halfcar: warning: {w}"))
            .ok()
    } else {
        None
    };
    std::thread::scope(|scope| -> Result<Report> {
        let rt = std::thread::Builder::new()
            .name("halfcar-rt".into())
            .stack_size(8 << 20)
            .spawn_scoped(scope, || {
                let result = (|| {
                    let warnings =
                        sched::make_realtime(settings.priority, settings.cpu, settings.lock_memory);
                    for w in &warnings {
                        eprintln!("halfcar: warning: {w}");
                    }
                    let (ports, cleaned) = ModelPorts::open(&settings.names)?;
                    if cleaned > 0 {
                        eprintln!("halfcar: cleaned up {cleaned} dead iceoryx2 node(s)");
                    }
                    let mut cycle = Cycle::new(
                        plant,
                        model,
                        scenario.clone(),
                        gate,
                        ports,
                        settings.steps_per_period,
                        &input0,
                    )
                    .with_signals(&settings.signals)
                    .map_err(|(i, e)| {
                        let s = &settings.signals[i].signal;
                        anyhow::anyhow!(
                            "signal {i} ({} on {}): {e}",
                            s.effect.name(),
                            s.target.name()
                        )
                    })?;
                    cycle.log_every_step = settings.log_every_step;
                    cycle.scenario_road = settings.scenario_road;
                    cycle.max_steps = settings.max_steps;
                    cycle.run_control = settings.run_control.clone();
                    cycle.hold_for_client = settings.hold_for_client && !settings.lock_step;
                    cycle.lossless_log = settings.lock_step && settings.lossless_log;
                    cycle.log = Some(producer);
                    cycle.changes = Some(change_producer);
                    let overruns = if settings.lock_step {
                        lock_step_loop(&mut cycle, settings)?
                    } else {
                        clocked_loop(&mut cycle, settings)
                    };
                    Ok(Report {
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

        let drained = (|| -> Result<()> {
            loop {
                let finished = done.load(Ordering::SeqCst);
                while let Some(change) = change_consumer.dequeue() {
                    sink.signal_change(&change)?;
                }
                while let Some(sample) = consumer.dequeue() {
                    sink.sample(&sample)?;
                }
                sink.tick()?;
                if finished {
                    return Ok(());
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        })();
        if drained.is_err() {
            // A lossless lock-step loop must not wait for a sink that has
            // stopped, whichever of its calls failed.
            if let Some(c) = &settings.run_control {
                c.finished.store(true, Ordering::SeqCst);
            }
        }
        drained?;
        rt.join()
            .map_err(|_| anyhow::anyhow!("the real-time thread panicked"))?
    })
}

/// The wall-clock loop: wait for each deadline, run the period, apply the
/// overrun policy.
fn clocked_loop(cycle: &mut Cycle, settings: &Settings) -> OverrunCounts {
    cycle.publish_current();
    let mut pacer = Pacer::new(
        now_ns(),
        settings.period_ns,
        settings.overrun,
        settings.max_catch_up,
    );
    loop {
        let deadline = pacer.deadline();
        let finished = settings
            .run_control
            .as_ref()
            .is_some_and(|c| c.finished.load(Ordering::Relaxed));
        if finished
            || signals::stop_requested()
            || settings.end_ns.is_some_and(|end| deadline > end)
        {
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

/// Lock-step: how often the control service is polled while step requests
/// are served [ns].
pub const CONTROL_POLL_NS: u64 = 50_000;

/// Lock-step: empty polls of the step service between two reads of the
/// clock and the stop flags (a turn of them takes ~1–2 µs). `Cycle::serve`
/// answers one request per call, so a stop, the run's end or a due control
/// poll waits at most one request and one turn.
const STEP_POLLS_PER_TURN: u32 = 32;

/// Lock-step: serve step requests until stopped. Spins while requests keep
/// coming (for a low round-trip time), sleeps 100 µs between polls after
/// 1 ms without one.
fn lock_step_loop(cycle: &mut Cycle, settings: &Settings) -> Result<OverrunCounts> {
    let server = services::step_service(&cycle.ports.node, &settings.names)?
        .server_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("cannot create the lock-step server: {e:?}"))?;
    cycle.publish_current();
    let mut last_request = now_ns();
    let mut control_due = last_request;
    let mut served = false;
    loop {
        let now = now_ns();
        if served {
            // The end of the last turn's request.
            last_request = now;
        }
        let finished = settings
            .run_control
            .as_ref()
            .is_some_and(|c| c.finished.load(Ordering::SeqCst));
        if finished || signals::stop_requested() || settings.end_ns.is_some_and(|end| now > end) {
            break;
        }
        // Step requests are polled up to `STEP_POLLS_PER_TURN` times a
        // turn without reading the clock in between; control requests at
        // most every `CONTROL_POLL_NS` (an empty control poll costs as
        // much as several step polls, which a step request arriving
        // meanwhile would wait).
        served = false;
        for _ in 0..STEP_POLLS_PER_TURN {
            if cycle.serve(&server) > 0 {
                served = true;
                break;
            }
            std::hint::spin_loop();
        }
        if now >= control_due {
            control_due = now + CONTROL_POLL_NS;
            served |= cycle.serve_control() > 0;
        }
        if !served && now - last_request > 1_000_000 {
            cycle.catch_up_status();
            std::thread::sleep(Duration::from_micros(100));
        }
    }
    Ok(OverrunCounts::default())
}
