//! A test run: the scenario through `sim::run` with a [`TestRun`] observer
//! that applies the signals, fires the events, measures the checks and
//! writes the test's CSV (true and faulted values, the active bit set, the
//! events fired).
//!
//! Per step `k` (time `t_{k−1}` → `t_k`):
//! 1. the scenario's input at `t_{k−1}`; if an event switched the drive,
//!    its table (times from the firing) gives the torques instead;
//! 2. the input signals (`set`s, overrides, faults, in that order) at
//!    `t_{k−1}`; the plant takes the result;
//! 3. `Plant::step`;
//! 4. the sensor signals (overrides, faults) on the true outputs at `t_k`:
//!    the faulted values;
//! 5. the events on this sample (their actions act from step `k + 1`:
//!    one step of latency, as on a bench), the `while` signals follow;
//! 6. the checks on this sample, then the CSV row.
//!
//! The start (`t_0`) is sample 0: steps 4 to 6 run on it too.

use super::condition::Sample;
use super::file::{Check, Control, Instant, Measure, Spec, DELAY_LINE, MAX_SIGNALS};
use crate::record::{append_csv_row, csv_header};
use crate::run::{plant_for, Observer};
use crate::Setup;
use anyhow::{Context, Result};
use halfcar_core::record::row;
use halfcar_core::signals::SignalBench;
use halfcar_core::{AnyPlant, Input, Outputs, Plant, State};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Times within this of an instant count as at it [s] (sample times are
/// sums of steps).
const TIME_TOLERANCE: f64 = 1e-9;

/// The result of one check.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    /// The check's name.
    pub name: String,
    /// What it expects (`max(speed) in [20, 30]`).
    pub expect: String,
    /// The check's condition held (its value was within bounds).
    pub passed: bool,
    /// The check is meant to fail (`expect = "fail"`).
    pub expect_fail: bool,
    /// The measured value, if there was one.
    pub measured: Option<f64>,
    /// When it was measured [s].
    pub at: Option<f64>,
    /// Why it failed, or a remark.
    pub note: String,
}

impl Verdict {
    /// It came out as the file expects: passed, or failed with `expect = "fail"`.
    pub fn as_expected(&self) -> bool {
        self.passed != self.expect_fail
    }

    /// `pass`, `FAIL`, `xfail` (failed as expected) or `XPASS` (passed
    /// though expected to fail: a failure of the test).
    pub fn label(&self) -> &'static str {
        match (self.passed, self.expect_fail) {
            (true, false) => "pass",
            (false, false) => "FAIL",
            (false, true) => "xfail",
            (true, true) => "XPASS",
        }
    }
}

/// A text an event left in the recording.
#[derive(Clone, Debug, PartialEq)]
pub struct Mark {
    /// When [s].
    pub time: f64,
    /// The event.
    pub event: String,
    /// The text.
    pub text: String,
}

/// What a test run did.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The scenario's name.
    pub name: String,
    /// Every check's verdict, in file order (empty if the run failed).
    pub verdicts: Vec<Verdict>,
    /// Marks, in time order.
    pub marks: Vec<Mark>,
    /// `(event, time)` of every event that fired.
    pub fired: Vec<(String, f64)>,
    /// Steps taken.
    pub steps: u64,
    /// Time of the last sample [s].
    pub end_time: f64,
    /// The event that ended the run early.
    pub stopped_by: Option<String>,
    /// The signal names in bit order of the `active` column.
    pub signals: Vec<String>,
    /// The CSV written.
    pub csv: Option<PathBuf>,
    /// Why the run itself failed (a refused step, a lost sample, a
    /// controller that failed).
    pub error: Option<String>,
    /// Wall-clock time of the run [s].
    pub wall_time: f64,
}

impl Outcome {
    /// Every check came out as expected and the run completed.
    pub fn passed(&self) -> bool {
        self.error.is_none() && self.verdicts.iter().all(Verdict::as_expected)
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct EventState {
    since: Option<f64>,
    level: bool,
    fired: Option<f64>,
}

/// Per check: the best value so far and when.
#[derive(Clone, Copy, Debug, Default)]
struct CheckState {
    found: Option<(f64, f64)>,
}

/// The judging half of a test run, on samples whose signals were already
/// applied (by [`TestRun`] offline, by the model server in lock-step): the
/// events' conditions, the checks, the marks and the test's CSV. It never
/// touches a plant; what an event does to the signals or the drive is the
/// caller's (`Judge::events` says which fired).
pub struct Judge<'a> {
    spec: &'a Spec,
    events: Vec<EventState>,
    checks: Vec<CheckState>,
    marks: Vec<Mark>,
    stopped_by: Option<usize>,
    end_time: f64,
    faulted: Vec<usize>,
    csv: Option<(std::io::BufWriter<std::fs::File>, PathBuf)>,
}

impl<'a> Judge<'a> {
    /// A judge of `spec`, writing the test's CSV to `csv` if given.
    pub fn new(spec: &'a Spec, csv: Option<&Path>) -> Result<Judge<'a>> {
        let mut faulted: Vec<usize> = spec
            .signals
            .iter()
            .filter_map(|s| match s.signal.target {
                halfcar_core::signals::Target::Output(i) => Some(i),
                _ => None,
            })
            .collect();
        faulted.sort_unstable();
        faulted.dedup();
        let csv = match csv {
            None => None,
            Some(path) => {
                let file = std::fs::File::create(path)
                    .with_context(|| format!("cannot write {}", path.display()))?;
                let mut out = std::io::BufWriter::new(file);
                let mut header = csv_header();
                for &i in &faulted {
                    let c = Outputs::CHANNELS[i];
                    header.push_str(&format!(",faulted.{} [{}]", c.name, c.unit));
                }
                header.push_str(",active [1],events [1]");
                writeln!(out, "{header}")
                    .with_context(|| format!("cannot write {}", path.display()))?;
                Some((out, path.to_path_buf()))
            }
        };
        Ok(Judge {
            spec,
            events: vec![EventState::default(); spec.events.len()],
            checks: vec![CheckState::default(); spec.checks.len()],
            marks: Vec::new(),
            stopped_by: None,
            end_time: 0.0,
            faulted,
            csv,
        })
    }

    /// The test's sections.
    pub fn spec(&self) -> &'a Spec {
        self.spec
    }

    /// An event that ends the run has fired.
    pub fn stopped(&self) -> bool {
        self.stopped_by.is_some()
    }

    /// Whether event `i`'s condition has held for its `for` at the last sample.
    pub fn level(&self, i: usize) -> bool {
        self.events[i].level
    }

    fn fired(&self, instant: &Instant) -> Option<f64> {
        match instant {
            Instant::Time(t) => Some(*t),
            Instant::Event(e) => self.events[*e].fired,
        }
    }

    fn in_window(&self, check: &Check, t: f64) -> bool {
        let after = match &check.from {
            None => true,
            Some(i) => self.fired(i).is_some_and(|f| t >= f - TIME_TOLERANCE),
        };
        let before = match &check.to {
            None => true,
            Some(i) => self.fired(i).is_none_or(|f| t <= f + TIME_TOLERANCE),
        };
        after && before
    }

    /// The events on sample `s`: returns the bit set of those that fired at
    /// it (bit `i`: event `i`), after noting their marks and `stop_run`.
    pub fn events(&mut self, s: &Sample) -> u64 {
        self.end_time = s.time;
        let mut fired_now = 0u64;
        for (i, e) in self.spec.events.iter().enumerate() {
            let st = &mut self.events[i];
            if e.when.holds(s) {
                let since = *st.since.get_or_insert(s.time);
                st.level = s.time - since >= e.hold - TIME_TOLERANCE;
            } else {
                st.since = None;
                st.level = false;
            }
            if st.level && st.fired.is_none() {
                st.fired = Some(s.time);
                fired_now |= 1 << i;
                if let Some(text) = &e.mark {
                    self.marks.push(Mark {
                        time: s.time,
                        event: e.name.clone(),
                        text: text.clone(),
                    });
                }
                if e.stop_run && self.stopped_by.is_none() {
                    self.stopped_by = Some(i);
                }
            }
        }
        fired_now
    }

    /// The checks on sample `s` (after `events`), then its CSV row: the true
    /// channels with `state` and `input`, the faulted values, the `active`
    /// bit set of the signals and the events `fired` at it.
    pub fn record(
        &mut self,
        s: &Sample,
        state: &State,
        input: &Input,
        active: u64,
        fired: u64,
    ) -> Result<()> {
        let time = s.time;
        for (i, c) in self.spec.checks.iter().enumerate() {
            let inside = self.in_window(c, time);
            let found = self.checks[i].found;
            let update = match &c.measure {
                Measure::Max(op) => {
                    let v = op.value(s);
                    inside && !v.is_nan() && found.is_none_or(|(b, _)| v > b)
                }
                Measure::Min(op) => {
                    let v = op.value(s);
                    inside && !v.is_nan() && found.is_none_or(|(b, _)| v < b)
                }
                Measure::Value(_, at) => {
                    found.is_none() && self.fired(at).is_some_and(|f| time >= f - TIME_TOLERANCE)
                }
                Measure::Time(_) => false,
                Measure::Never(cond) => inside && found.is_none() && cond.holds(s),
            };
            if update {
                let v = match &c.measure {
                    Measure::Max(op) | Measure::Min(op) | Measure::Value(op, _) => op.value(s),
                    _ => time,
                };
                self.checks[i].found = Some((v, time));
            }
        }

        if let Some((out, path)) = self.csv.as_mut() {
            let mut line = Vec::with_capacity(1024);
            append_csv_row(&mut line, &row(&s.truth, state, input));
            line.pop();
            for &i in &self.faulted {
                write!(line, ",{}", s.seen[i])?;
            }
            writeln!(line, ",{active},{fired}")?;
            out.write_all(&line)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    }

    /// The verdicts, marks and the rest of the outcome (no `csv`, `error`
    /// or `wall_time`: the caller fills those).
    pub fn finish(mut self, name: &str, steps: u64) -> Result<Outcome> {
        let mut verdicts = Vec::new();
        for (i, c) in self.spec.checks.iter().enumerate() {
            let found = match c.measure {
                Measure::Time(e) => self.events[e].fired.map(|t| (t, t)),
                _ => self.checks[i].found,
            };
            let within = |v: f64| c.min.is_none_or(|lo| v >= lo) && c.max.is_none_or(|hi| v <= hi);
            let (passed, note) = match (&c.measure, found) {
                (Measure::Never(_), None) => (true, String::new()),
                (Measure::Never(_), Some((_, t))) => (false, format!("held at t = {t} s")),
                (_, Some((v, _))) if within(v) => (true, String::new()),
                (_, Some((v, _))) => (false, self.beyond(c, v)),
                (_, None) => (false, self.why_nothing(c)),
            };
            let is_never = matches!(c.measure, Measure::Never(_));
            verdicts.push(Verdict {
                name: c.name.clone(),
                expect: c.text.clone(),
                passed,
                expect_fail: c.expect_fail,
                measured: found.map(|(v, _)| v),
                at: found.map(|(_, t)| t).filter(|_| !is_never),
                note,
            });
        }
        if let Some((out, path)) = self.csv.as_mut() {
            out.flush()
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        let names = |i: usize| self.spec.events[i].name.clone();
        Ok(Outcome {
            name: name.to_string(),
            verdicts,
            marks: std::mem::take(&mut self.marks),
            fired: (0..self.events.len())
                .filter_map(|i| self.events[i].fired.map(|t| (names(i), t)))
                .collect(),
            steps,
            end_time: self.end_time,
            stopped_by: self.stopped_by.map(names),
            signals: self.spec.signals.iter().map(|s| s.name.clone()).collect(),
            csv: self.csv.take().map(|(_, p)| p),
            error: None,
            wall_time: 0.0,
        })
    }

    /// How far out of bounds a measured value is: "out of bounds by 0.21
    /// above `max`".
    fn beyond(&self, c: &Check, v: f64) -> String {
        match (c.min, c.max) {
            (Some(lo), _) if v < lo => format!("out of bounds: {} below min", lo - v),
            (_, Some(hi)) if v > hi => format!("out of bounds: {} above max", v - hi),
            _ => "out of bounds".into(),
        }
    }

    fn why_nothing(&self, c: &Check) -> String {
        let unfired = |i: &Instant| match i {
            Instant::Event(e) if self.events[*e].fired.is_none() => {
                Some(format!("event `{}` never fired", self.spec.events[*e].name))
            }
            _ => None,
        };
        match &c.measure {
            Measure::Time(e) => format!("event `{}` never fired", self.spec.events[*e].name),
            Measure::Value(_, at) => {
                unfired(at).unwrap_or_else(|| "the run ended before `at`".into())
            }
            _ => c
                .from
                .as_ref()
                .and_then(unfired)
                .unwrap_or_else(|| "no sample in the window".into()),
        }
    }
}

/// The observer of an offline test run: the signals (a `SignalBench` on
/// the plant's input and outputs), the events' actions, and a [`Judge`].
pub struct TestRun<'a> {
    judge: Judge<'a>,
    bench: Box<SignalBench<MAX_SIGNALS, DELAY_LINE>>,
    drive: Option<(f64, usize)>,
}

impl<'a> TestRun<'a> {
    /// A run of `spec`, writing its CSV to `csv` if given.
    pub fn new(spec: &'a Spec, csv: Option<&Path>) -> Result<TestRun<'a>> {
        let mut bench = Box::new(SignalBench::new());
        for s in &spec.signals {
            let id = bench
                .add(s.signal)
                .map_err(|e| anyhow::anyhow!("signal `{}`: {e}", s.name))?;
            bench.set_active(id, s.on_at_start)?;
        }
        Ok(TestRun {
            judge: Judge::new(spec, csv)?,
            bench,
            drive: None,
        })
    }

    fn sample(&mut self, plant: &AnyPlant, input: &Input) -> Result<()> {
        let state = plant.state();
        let truth = plant.outputs().values(state);
        let time = plant.time();
        let seen = self.bench.apply_outputs(time, &truth);
        let s = Sample {
            time,
            truth,
            seen,
            input: input.to_array(),
        };
        // Events, then their actions (from the next step on).
        let fired = self.judge.events(&s);
        let spec = self.judge.spec();
        for (i, e) in spec.events.iter().enumerate() {
            if fired & (1 << i) == 0 {
                continue;
            }
            for &j in &e.start {
                self.bench.set_active(j, true)?;
            }
            for &j in &e.stop {
                self.bench.set_active(j, false)?;
            }
            if e.drive.is_some() {
                self.drive = Some((time, i));
            }
        }
        for (j, sig) in spec.signals.iter().enumerate() {
            if let Control::While(e) = sig.control {
                self.bench.set_active(j, self.judge.level(e))?;
            }
        }
        self.judge
            .record(&s, state, input, self.bench.active().0, fired)
    }

    /// The verdicts, marks and the rest of the outcome.
    pub fn finish(self, name: &str, steps: u64) -> Result<Outcome> {
        self.judge.finish(name, steps)
    }
}

impl Observer for TestRun<'_> {
    fn start(&mut self, plant: &AnyPlant, input: &Input) -> Result<()> {
        self.sample(plant, input)
    }

    fn input(&mut self, time: f64, input: &mut Input) -> Result<()> {
        if let Some((fired, e)) = self.drive {
            if let Some(drive) = &self.judge.spec().events[e].drive {
                input.torque = drive.torque(time - fired);
            }
        }
        self.bench.apply_input(time, input);
        Ok(())
    }

    fn step(&mut self, _: u64, plant: &AnyPlant, input: &Input) -> Result<()> {
        self.sample(plant, input)
    }

    fn done(&self) -> bool {
        self.judge.stopped()
    }
}

/// Run the test `spec` on `setup` offline, writing its CSV to `csv` if
/// given. A refused step is an outcome with an `error`, not an `Err`; `Err`
/// is for what stops the test from running at all (a file it cannot write).
pub fn run_test(setup: &Setup, spec: &Spec, csv: Option<&Path>) -> Result<Outcome> {
    let (scenario, model) = (&setup.scenario, &setup.model);
    let mut plant = plant_for(model, scenario)?;
    let mut observer = TestRun::new(spec, csv)?;
    let result = crate::run(&mut plant, model, scenario, &mut [&mut observer]);
    let (steps, wall_time, error) = match result {
        Ok(stats) => (stats.steps, stats.wall_time, None),
        Err(e) => (plant.steps(), 0.0, Some(format!("{e:#}"))),
    };
    let mut outcome = observer.finish(&scenario.name, steps)?;
    outcome.wall_time = wall_time;
    if error.is_some() {
        outcome.verdicts.clear();
        outcome.error = error;
    }
    Ok(outcome)
}
