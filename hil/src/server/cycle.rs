//! One period of the real-time loop: take client inputs, step the model,
//! publish each step, wake the clients. Everything the loop body touches is
//! owned here and built before the loop starts; `period` and `serve` do not
//! allocate, lock or log (tests/rt_noalloc.rs proves it).
//!
//! The cycle owns a [`Bench`] of overrides and faults, applied at the points
//! of the offline test run (sim/src/testing/runner.rs, docs/testing.md):
//! per step, the input signals on the step's input at its start time, then
//! the step, then the sensor signals on the true outputs at its end time;
//! the published `outputs` are the faulted values, `outputs_true` the
//! plant's. The start is sample 0 of the bench. In the clocked loop the
//! input is the scenario's (a scenario step as `sim::run::scenario_step`),
//! the client's or the fail-safe's; in lock-step the request's, per step.

use super::RunControl;
use crate::ipc::control::{
    check_request, encode, Command, ControlRequest, ControlResponse, Reason, SignalSpec, CMD_LIST,
    CONTROL_REQUESTS_PER_PERIOD, NO_SLOT,
};
use crate::ipc::gate::{InputGate, Source};
use crate::ipc::payload::{
    StateSample, StepRequest, FLAG_AIRBORNE, FLAG_CLIENT_INPUT, FLAG_FAIL_SAFE,
    FLAG_INPUT_REJECTED, FLAG_LOCK_STEP, FLAG_OVERTURNED, FLAG_REQUEST_REJECTED,
    FLAG_SIGNAL_ACTIVE, FLAG_STEP_ERROR, FLAG_STOPPING, MAX_STEPS_PER_REQUEST,
};
use crate::ipc::services::{ModelPorts, StepServer};
use crate::rt::clock::now_ns;
use crate::rt::signals;
use crate::rt::stats::Latency;
use halfcar_core::signals::{Activation, Signal, SignalBench, SignalError, SignalId};
use halfcar_core::{AnyPlant, Input, Model, Plant, StepError};
use halfcar_sim::run::scenario_step;
use halfcar_sim::testing::file::{DELAY_LINE, MAX_SIGNALS};
use halfcar_sim::Scenario;
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// The overrides and faults of a served model: as many signals and as
/// long delay lines as a test file (64 signals, delays up to 511 steps), so
/// the same signals act the same offline and at run time. About 270 KB,
/// kept on the heap, built before the loop.
pub type Bench = SignalBench<MAX_SIGNALS, DELAY_LINE>;

/// A signal the model starts with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InitialSignal {
    /// The override or fault.
    pub signal: Signal,
    /// For a `Manual` activation: on from the start.
    pub on: bool,
}

/// Per-cycle timing and counts.
#[derive(Default)]
pub struct CycleStats {
    /// Wake-up latency: wake time − deadline [ns].
    pub wake: Latency,
    /// Model step(s) of one period, or of one lock-step request [ns].
    pub compute: Latency,
    /// One model step of a lock-step request (the request's compute time
    /// over its steps) [ns].
    pub step_compute: Latency,
    /// Loan + write + send of one sample [ns].
    pub publish: Latency,
    /// Samples the log queue had no room for (the logger fell behind).
    pub log_dropped: u64,
    /// Samples that could not be published.
    pub publish_failures: u64,
    /// Periods run (clocked mode).
    pub periods: u64,
    /// Lock-step requests answered (accepted or refused).
    pub requests: u64,
    /// Lock-step requests refused whole (too many steps, reserved not 0).
    pub requests_rejected: u64,
    /// Control requests answered (accepted or refused).
    pub control_requests: u64,
    /// Control requests refused.
    pub control_refused: u64,
    /// Handled control requests the change log had no room for.
    pub changes_dropped: u64,
}

/// A bounded lock-free queue to the slow (logging) thread.
pub type LogProducer<'q> = heapless::spsc::Producer<'q, StateSample>;

/// A control request the loop handled, for the log of the run: what was
/// asked, the answer and the model time it took effect at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SignalChange {
    /// The request as received.
    pub request: ControlRequest,
    /// 0 accepted, else the `control::Reason` code.
    pub status: u32,
    /// The slot concerned (`control::NO_SLOT`: none).
    pub slot: u32,
    /// Model time [s] and steps taken when it was handled: the change acts
    /// from the next step.
    pub time: f64,
    pub step: u64,
    /// The signal added, removed or switched (zero for clear, list, refusals).
    pub signal: SignalSpec,
}

/// The queue of handled control requests to the slow thread.
pub type ChangeProducer<'q> = heapless::spsc::Producer<'q, SignalChange>;

/// Everything one period needs.
pub struct Cycle<'q> {
    pub plant: AnyPlant,
    pub model: Model,
    pub scenario: Scenario,
    pub gate: InputGate,
    pub ports: ModelPorts,
    /// Model steps per period.
    pub steps_per_period: u32,
    /// Overruns so far, copied into each sample (the pacer owns the count).
    pub overruns: u64,
    /// Log every step (`true`, for CSV) or only the last of each period.
    pub log_every_step: bool,
    pub log: Option<LogProducer<'q>>,
    /// The road from the scenario, only the torques from the client (or
    /// the fail-safe's zero torques, in the clocked loop).
    pub scenario_road: bool,
    /// No step beyond this many (`FLAG_STOPPING`; a test's end).
    pub max_steps: Option<u64>,
    /// Set by another thread to stop stepping.
    pub run_control: Option<Arc<RunControl>>,
    /// Clocked: take no step until the first valid client input (a test
    /// with a real-time controller starts when the controller speaks, not
    /// on the scenario's input); the current sample is published again
    /// every period meanwhile, with the same `seq`.
    pub hold_for_client: bool,
    /// Lock-step: wait for room in the log queue instead of dropping a
    /// sample (the sink must keep draining).
    pub lossless_log: bool,
    /// Where handled control requests go (none: not logged).
    pub changes: Option<ChangeProducer<'q>>,
    pub stats: CycleStats,
    /// Overrides and faults on inputs and sensors.
    pub bench: Box<Bench>,
    /// Accepted changes of the bench (`StateSample::signal_changes`).
    pub signal_changes: u64,
    response: Box<ControlResponse>,
    sample: StateSample,
    step_errors: u64,
    /// Lock-step without a log of every step: when the next answer goes to
    /// the slow thread for the status line [ns, `now_ns`].
    status_due_ns: u64,
    /// An answer since the last one sent to the slow thread was not sent.
    status_behind: bool,
}

/// Lock-step without a log of every step: at most one answer per this
/// period goes to the slow thread, for the status line (which shows the
/// latest state twice a second) [ns]. At 400 000 requests a second,
/// queueing every answer kept that thread copying samples on the client's
/// CPU.
const STATUS_PERIOD_NS: u64 = 1_000_000;

/// One lock-step request, answered (`Cycle::step_request`).
struct Answered {
    /// The request and its input were valid.
    accepted: bool,
    /// Steps taken.
    taken: u64,
    /// The steps and their samples, accepted requests only [ns].
    compute_ns: u64,
    /// After the last step's sample, the answer's stamp [ns, `now_ns`].
    done_ns: u64,
}

/// Where one step's input comes from (`Cycle::step_once`).
#[derive(Clone, Copy)]
enum StepInput {
    /// The scenario's input and road.
    Scenario,
    /// The scenario's road with these torques [N·m] (a client's).
    ScenarioRoad([f64; 2]),
    /// This input, held over the step (a client's or the fail-safe's).
    Held(Input),
}

impl<'q> Cycle<'q> {
    /// A cycle at the plant's current state; `input0` is the input in effect.
    pub fn new(
        plant: AnyPlant,
        model: Model,
        scenario: Scenario,
        gate: InputGate,
        ports: ModelPorts,
        steps_per_period: u32,
        input0: &Input,
    ) -> Cycle<'q> {
        let mut sample = StateSample::ZERO;
        sample.set_model(&plant, input0);
        Cycle {
            plant,
            model,
            scenario,
            gate,
            ports,
            steps_per_period,
            overruns: 0,
            log_every_step: false,
            log: None,
            scenario_road: false,
            max_steps: None,
            hold_for_client: false,
            run_control: None,
            lossless_log: false,
            changes: None,
            stats: CycleStats::default(),
            bench: Box::new(Bench::new()),
            signal_changes: 0,
            response: Box::new(ControlResponse::ZERO),
            sample,
            step_errors: 0,
            status_due_ns: 0,
            status_behind: false,
        }
    }

    /// Put `signals` on the bench, in slots 0, 1, … in order, and let them
    /// see the current sample (the start: sample 0, as offline). Call
    /// before the first period. Refuses the first bad one with its index.
    pub fn with_signals(
        mut self,
        signals: &[InitialSignal],
    ) -> Result<Cycle<'q>, (usize, SignalError)> {
        for (i, s) in signals.iter().enumerate() {
            let id: SignalId = self.bench.add(s.signal).map_err(|e| (i, e))?;
            self.bench.set_active(id, s.on).map_err(|e| (i, e))?;
        }
        self.sense();
        Ok(self)
    }

    /// The sensor signals on the true outputs of the sample just written
    /// (`StateSample::set_model`), at its time.
    fn sense(&mut self) {
        let s = &mut self.sample;
        s.outputs = self.bench.apply_outputs(s.time, &s.outputs_true);
        s.signals_active = self.bench.active().0;
    }

    /// The last sample written.
    pub fn sample(&self) -> &StateSample {
        &self.sample
    }

    /// Publish the current sample again with a fresh sequence number (the
    /// initial state, before the first step).
    pub fn publish_current(&mut self) {
        self.publish(true);
    }

    /// Run one period at `now_ns`: drain the input service, serve up to
    /// `CONTROL_REQUESTS_PER_PERIOD` control requests, step
    /// `steps_per_period` times, publishing each step, then notify.
    pub fn period(&mut self, now_ns_at_wake: u64) {
        while let Ok(Some(received)) = self.ports.input.receive() {
            self.gate.offer(&received, now_ns_at_wake);
        }
        self.serve_control();
        let scenario_input =
            self.scenario
                .input(&self.model, self.plant.time(), self.plant.state());
        let (client_input, source, input_seq) = self.gate.select(now_ns_at_wake, &scenario_input);
        let mut flags = match source {
            Source::Scenario => 0,
            Source::Client => FLAG_CLIENT_INPUT,
            Source::FailSafe => FLAG_FAIL_SAFE,
        };
        // At the end, or before the controller spoke: no step, the current
        // sample again (same `seq`, not logged) so the clients see it.
        if self.stopping() || (self.hold_for_client && source == Source::Scenario) {
            if self.stopping() {
                self.sample.flags |= FLAG_STOPPING;
            }
            self.send_state(false);
            self.stats.periods += 1;
            let _ = self.ports.wakeup.notify();
            return;
        }
        let mut compute = 0;
        for i in 0..self.steps_per_period {
            if i > 0 && self.stopping() {
                break;
            }
            let t0 = now_ns();
            // The scenario's input, or a client's torques on the scenario's
            // road, or a client's (or the fail-safe's) input held.
            let (ok, input) = match source {
                Source::Scenario => self.step_once(StepInput::Scenario, scenario_input),
                _ if self.scenario_road => {
                    self.step_once(StepInput::ScenarioRoad(client_input.torque), client_input)
                }
                _ => self.step_once(StepInput::Held(client_input), client_input),
            };
            compute += now_ns() - t0;
            if !ok {
                self.step_errors += 1;
                flags |= FLAG_STEP_ERROR;
            } else {
                flags &= !FLAG_STEP_ERROR;
            }
            self.sample.set_model(&self.plant, &input);
            self.sense();
            self.sample.flags = flags;
            self.sample.input_seq = input_seq;
            let last = i + 1 == self.steps_per_period || self.stopping();
            self.publish(self.log_every_step || last);
        }
        self.stats.compute.record(compute);
        self.stats.periods += 1;
        let _ = self.ports.wakeup.notify();
    }

    /// Lock-step: answer the next pending step request, if any (the
    /// client's input for the requested number of steps, then the resulting
    /// state); returns how many were answered, 0 or 1 (one per call, so the
    /// caller checks for a stop between any two). Every request gets an
    /// answer: a refused one (`FLAG_REQUEST_REJECTED` or
    /// `FLAG_INPUT_REJECTED`) takes no step, and a stop signal ends a
    /// request between two steps (`FLAG_STOPPING`). The response goes out
    /// first: the client's next request waits for it, not for the
    /// statistics, the status line or the state subscribers, which get the
    /// same sample right after.
    pub fn serve(&mut self, server: &StepServer) -> usize {
        let Ok(Some(request)) = server.receive() else {
            return 0;
        };
        let req = *request.payload();
        let answered = self.step_request(&req);
        let _ = request.send_copy(self.sample);
        drop(request);
        self.account(&answered);
        if answered.taken > 0 {
            self.send_state(self.log_every_step);
        }
        let _ = self.ports.wakeup.notify();
        1
    }

    /// Act on one lock-step request and leave the answer in `self.sample`,
    /// stamped, with its statistics recorded; returns whether a step was
    /// taken, i.e. whether the answer is still to be published (every
    /// earlier step of the request already is).
    pub fn answer(&mut self, req: &StepRequest) -> bool {
        let answered = self.step_request(req);
        self.account(&answered);
        answered.taken > 0
    }

    /// The part of `answer` the response waits for: the steps, the flags,
    /// the counters and the stamp.
    fn step_request(&mut self, req: &StepRequest) -> Answered {
        self.stats.requests += 1;
        let mut taken: u64 = 0;
        let mut flags = FLAG_LOCK_STEP;
        let mut t0 = 0;
        if req.steps > MAX_STEPS_PER_REQUEST || req.reserved != 0 {
            self.stats.requests_rejected += 1;
            flags |= FLAG_REQUEST_REJECTED;
        } else if !self.gate.is_valid(&req.input) {
            self.gate.rejected += 1;
            flags |= FLAG_INPUT_REJECTED;
        } else {
            self.gate.accepted += 1;
            flags |= FLAG_CLIENT_INPUT;
            let requested = req.input.to_input();
            t0 = now_ns();
            for _ in 0..req.steps {
                if self.stopping() {
                    flags |= FLAG_STOPPING;
                    break;
                }
                let Some(input) = self.lock_step(&requested) else {
                    self.step_errors += 1;
                    flags |= FLAG_STEP_ERROR;
                    break;
                };
                if taken > 0 {
                    self.publish(self.log_every_step);
                }
                taken += 1;
                self.sample.set_model(&self.plant, &input);
                self.sense();
                self.sample.flags = flags;
                self.sample.input_seq = req.input.seq;
            }
        }
        let done_ns = now_ns();
        if self.stopping() {
            flags |= FLAG_STOPPING;
        }
        self.sample.flags = flags;
        self.sample.input_seq = req.input.seq;
        self.fill_counters();
        if taken > 0 {
            self.stamp_at(done_ns);
        }
        let accepted = flags & FLAG_CLIENT_INPUT != 0;
        Answered {
            accepted,
            taken,
            compute_ns: if accepted { done_ns - t0 } else { 0 },
            done_ns,
        }
    }

    /// The part of `answer` the response does not wait for: the compute
    /// times and, without a log of every step, the status line's sample.
    fn account(&mut self, answered: &Answered) {
        if answered.accepted {
            self.stats.compute.record(answered.compute_ns);
        }
        if let Some(per_step) = answered.compute_ns.checked_div(answered.taken) {
            self.stats.step_compute.record(per_step);
        }
        // The status line follows the answers even without a CSV.
        if !self.log_every_step {
            if answered.done_ns >= self.status_due_ns || self.stopping() {
                self.status_due_ns = answered.done_ns + STATUS_PERIOD_NS;
                self.status_behind = false;
                self.enqueue_log();
            } else {
                self.status_behind = true;
            }
        }
    }

    /// Lock-step, when no request came for a while: send the slow thread
    /// the latest answer if it has not had it (the status line and the
    /// sink then show where the client left the model).
    pub fn catch_up_status(&mut self) {
        if self.status_behind {
            self.status_behind = false;
            self.enqueue_log();
        }
    }

    /// No more lock-step steps: a stop signal, the step limit, or the
    /// run's control says so.
    fn stopping(&self) -> bool {
        signals::stop_requested()
            || self.max_steps.is_some_and(|n| self.plant.steps() >= n)
            || self
                .run_control
                .as_ref()
                .is_some_and(|c| c.stopping.load(Ordering::Relaxed))
    }

    /// One lock-step step: the client's `requested` input, or its torques
    /// on the scenario's road (`scenario_road`, as `sim::run::scenario_step`
    /// offline), through the input signals, on the scenario's grip either
    /// way; the input of the new instant, `None` if the step was refused.
    fn lock_step(&mut self, requested: &Input) -> Option<Input> {
        let what = if self.scenario_road {
            StepInput::ScenarioRoad(requested.torque)
        } else {
            StepInput::Held(*requested)
        };
        let (ok, input) = self.step_once(what, *requested);
        ok.then_some(input)
    }

    /// One model step with the input `what` says, through the input
    /// signals, on the scenario's grip: the scenario's road is sampled at
    /// every integrator stage by the nonlinear plant (as offline), a held
    /// input is held. Returns whether the step was taken and the input it
    /// took (the input of the new instant), or, refused, the input it was
    /// tried with (`tried` if it got no further).
    fn step_once(&mut self, what: StepInput, tried: Input) -> (bool, Input) {
        let bench = &mut self.bench;
        match what {
            StepInput::Scenario | StepInput::ScenarioRoad(_) => {
                let mut tried = tried;
                let stepped =
                    scenario_step(&mut self.plant, &self.model, &self.scenario, |t, u| {
                        if let StepInput::ScenarioRoad(torque) = what {
                            u.torque = torque;
                        }
                        bench.apply_input(t, u);
                        tried = *u;
                        Ok::<(), StepError>(())
                    });
                match stepped {
                    Ok(input) => (true, input),
                    Err(_) => (false, tried),
                }
            }
            StepInput::Held(mut input) => {
                bench.apply_input(self.plant.time(), &mut input);
                let stepped = self.plant.step_with_grip(&input, &self.scenario.grip);
                (stepped.is_ok(), input)
            }
        }
    }

    /// Answer up to `CONTROL_REQUESTS_PER_PERIOD` pending control requests
    /// (the rest wait for the next call); returns how many.
    pub fn serve_control(&mut self) -> usize {
        let mut served = 0;
        while served < CONTROL_REQUESTS_PER_PERIOD {
            let Ok(Some(request)) = self.ports.control.receive() else {
                break;
            };
            served += 1;
            let req = *request.payload();
            self.control(&req);
            let _ = request.send_copy(*self.response);
        }
        served
    }

    /// Act on one control request; returns the answer (also kept for the
    /// next call). A refused request changes nothing.
    pub fn control(&mut self, req: &ControlRequest) -> &ControlResponse {
        self.stats.control_requests += 1;
        let outcome = self.change(req);
        let accepted = outcome.is_ok();
        if !accepted {
            self.stats.control_refused += 1;
        } else if req.command != CMD_LIST {
            self.signal_changes += 1;
        }
        let (status, slot, signal) = match outcome {
            Ok((slot, signal)) => (0, slot, signal),
            Err(why) => (why.code(), NO_SLOT, SignalSpec::default()),
        };
        let (time, step) = (self.plant.time(), self.plant.steps());
        if !(accepted && req.command == CMD_LIST) {
            let change = SignalChange {
                request: *req,
                status,
                slot,
                time,
                step,
                signal,
            };
            if let Some(q) = self.changes.as_mut() {
                if q.enqueue(change).is_err() {
                    self.stats.changes_dropped += 1;
                }
            }
        }
        let r = &mut *self.response;
        r.seq = req.seq;
        r.status = status;
        r.slot = slot;
        r.time = time;
        r.step = step;
        r.active = self.bench.active().0;
        r.changes = self.signal_changes;
        let mut occupied = 0u64;
        for (i, entry) in r.signals.iter_mut().enumerate() {
            *entry = match (self.bench.get(i), self.bench.is_switched_on(i)) {
                (Some(s), Some(on)) => {
                    occupied |= 1 << i;
                    encode(s, on)
                }
                _ => SignalSpec::default(),
            };
        }
        r.occupied = occupied;
        &self.response
    }

    /// The change a request asks for: the slot concerned and its signal.
    /// Every field is checked (`check_request`) before the bench changes.
    fn change(&mut self, req: &ControlRequest) -> Result<(u32, SignalSpec), Reason> {
        let bench = &self.bench;
        match check_request(req, |slot| bench.get(slot).is_some())? {
            Command::Add(signal, on) => {
                let id = self.bench.add(signal).map_err(|e| match e {
                    SignalError::Full => Reason::BenchFull,
                    _ => Reason::BadValue,
                })?;
                let _ = self.bench.set_active(id, on);
                Ok((id as u32, encode(&signal, on)))
            }
            Command::Remove(slot) => {
                let signal = self.bench.remove(slot).map_err(|_| Reason::UnknownSlot)?;
                Ok((req.slot, encode(&signal, false)))
            }
            Command::Clear => {
                self.bench.clear();
                Ok((NO_SLOT, SignalSpec::default()))
            }
            Command::Switch(slot, on) => {
                let signal = *self.bench.get(slot).ok_or(Reason::UnknownSlot)?;
                if signal.activation != Activation::Manual {
                    return Err(Reason::NotManual);
                }
                let _ = self.bench.set_active(slot, on);
                Ok((req.slot, encode(&signal, on)))
            }
            Command::List => Ok((NO_SLOT, SignalSpec::default())),
        }
    }

    fn fill_counters(&mut self) {
        let events = self.plant.events();
        let s = &mut self.sample;
        if events.overturned() {
            s.flags |= FLAG_OVERTURNED;
        }
        if events.airborne() {
            s.flags |= FLAG_AIRBORNE;
        }
        if s.signals_active != 0 {
            s.flags |= FLAG_SIGNAL_ACTIVE;
        }
        s.signal_changes = self.signal_changes;
        s.inputs_accepted = self.gate.accepted;
        s.inputs_rejected = self.gate.rejected;
        s.inputs_lost = self.gate.lost;
        s.inputs_out_of_order = self.gate.out_of_order;
        s.requests_served = self.stats.requests;
        s.requests_rejected = self.stats.requests_rejected;
        s.fail_safe_entries = self.gate.fail_safe_entries;
        s.overruns = self.overruns;
        s.step_errors = self.step_errors;
    }

    fn publish(&mut self, log: bool) {
        self.fill_counters();
        self.stamp();
        self.send_state(log);
    }

    /// A new sequence number and the time of publication.
    fn stamp(&mut self) {
        self.stamp_at(now_ns());
    }

    /// A new sequence number and the time `at_ns` [ns, `now_ns`], read
    /// when the sample was written.
    fn stamp_at(&mut self, at_ns: u64) {
        self.sample.seq += 1;
        self.sample.monotonic_ns = at_ns;
    }

    /// Publish the sample as it is (loan, write, send) and log it if `log`.
    fn send_state(&mut self, log: bool) {
        let t0 = now_ns();
        if !self.ports.publish(&self.sample) {
            self.stats.publish_failures += 1;
        }
        self.stats.publish.record(now_ns() - t0);
        if log {
            self.enqueue_log();
        }
    }

    fn enqueue_log(&mut self) {
        if let Some(q) = self.log.as_mut() {
            let mut sample = self.sample;
            while let Err(back) = q.enqueue(sample) {
                let finished = self
                    .run_control
                    .as_ref()
                    .is_some_and(|c| c.finished.load(Ordering::Relaxed));
                if !self.lossless_log || finished {
                    self.stats.log_dropped += 1;
                    break;
                }
                // Lock-step has no deadline: wait for the sink (no syscall).
                sample = back;
                std::hint::spin_loop();
            }
        }
    }
}
