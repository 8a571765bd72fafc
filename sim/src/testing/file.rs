//! The test sections of a scenario file: `[[override]]`, `[[fault]]`,
//! `[[event]]` and `[[check]]` (docs/testing.md), parsed and checked into a
//! [`Spec`]. Every entry refuses unknown keys; every error names the key
//! (`fault[0].std_dev`) and says why.

use super::condition::{Condition, Operand};
use crate::scenario::{Drive, DriveRow, TableMode};
use anyhow::{anyhow, Result};
use halfcar_core::signals::{self, Activation, Dropout, Effect, Signal, Target};
use serde::Deserialize;
use std::collections::BTreeMap;

/// Signals a test may hold (overrides, faults and events' `set`s together).
pub const MAX_SIGNALS: usize = 64;
/// Samples in each signal's delay line: a `delay` is at most this − 1 steps.
pub const DELAY_LINE: usize = 512;
/// Events a test may hold (their bit set is one CSV column).
pub const MAX_EVENTS: usize = 64;

/// The sections, as written. Other top-level keys belong to the scenario
/// (which refuses unknown ones).
#[derive(Deserialize, Debug, Default)]
struct Sections {
    #[serde(default, rename = "override")]
    overrides: Vec<SignalEntry>,
    #[serde(default, rename = "fault")]
    faults: Vec<SignalEntry>,
    #[serde(default, rename = "event")]
    events: Vec<EventEntry>,
    #[serde(default, rename = "check")]
    checks: Vec<CheckEntry>,
}

/// A time [s] or the name of an event.
#[derive(Deserialize, Debug, Clone)]
#[serde(untagged)]
enum When {
    Time(f64),
    Event(String),
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct SignalEntry {
    name: String,
    signal: String,
    kind: String,
    value: Option<f64>,
    std_dev: Option<f64>,
    seed: Option<u64>,
    to: Option<String>,
    steps: Option<u32>,
    step: Option<f64>,
    rate: Option<f64>,
    start: Option<When>,
    end: Option<When>,
    #[serde(rename = "while")]
    while_: Option<String>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct EventEntry {
    name: String,
    when: String,
    #[serde(default, rename = "for")]
    hold: f64,
    #[serde(default)]
    start: Vec<String>,
    #[serde(default)]
    stop: Vec<String>,
    drive: Option<Vec<[f64; 3]>>,
    #[serde(default)]
    set: BTreeMap<String, f64>,
    mark: Option<String>,
    #[serde(default)]
    stop_run: bool,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
struct CheckEntry {
    name: String,
    kind: String,
    signal: Option<String>,
    event: Option<String>,
    when: Option<String>,
    from: Option<When>,
    to: Option<When>,
    at: Option<When>,
    min: Option<f64>,
    max: Option<f64>,
    expect: Option<String>,
}

/// A point in time of a test: a fixed time or the firing of an event.
#[derive(Clone, Debug, PartialEq)]
pub enum Instant {
    /// At this time [s].
    Time(f64),
    /// When event `.0` (index in `Spec::events`) fires.
    Event(usize),
}

/// How a signal of a test is switched.
#[derive(Clone, Debug, PartialEq)]
pub enum Control {
    /// By its time window (in the core).
    Window,
    /// On by the events that start it, off by those that stop it.
    Events,
    /// While event `.0`'s condition holds (for its `for`).
    While(usize),
}

/// One signal of a test.
#[derive(Clone, Debug, PartialEq)]
pub struct TestSignal {
    /// Its name (`fault.name`, or `<event>.set.<input>`).
    pub name: String,
    /// What it does, in the core's terms.
    pub signal: Signal,
    /// How it is switched.
    pub control: Control,
    /// Switched by events and on from the start (an always-on signal that
    /// an event's `stop` names, and no event's `start`).
    pub on_at_start: bool,
}

/// One event.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Its name.
    pub name: String,
    /// Its condition, as written.
    pub when_text: String,
    /// Its condition.
    pub when: Condition,
    /// How long the condition must hold before it fires [s].
    pub hold: f64,
    /// Signals (indices in `Spec::signals`) switched on when it fires.
    pub start: Vec<usize>,
    /// Signals switched off when it fires.
    pub stop: Vec<usize>,
    /// A drive table that replaces the scenario's from the firing on, its
    /// times counted from the firing (steps mode).
    pub drive: Option<Drive>,
    /// A text for the recording.
    pub mark: Option<String>,
    /// End the run when it fires.
    pub stop_run: bool,
}

/// What a check measures.
#[derive(Clone, Debug, PartialEq)]
pub enum Measure {
    /// The largest value of an operand in the window (NaN samples skipped).
    Max(Operand),
    /// The smallest value.
    Min(Operand),
    /// The value at the first sample at or after an instant.
    Value(Operand, Instant),
    /// The time an event fires [s].
    Time(usize),
    /// The first time a condition holds in the window (it must not).
    Never(Condition),
}

/// One check.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// Its name.
    pub name: String,
    /// What it measures.
    pub measure: Measure,
    /// Start of the window (inclusive; `None`: the start of the run).
    pub from: Option<Instant>,
    /// End of the window (inclusive; `None`: the end of the run).
    pub to: Option<Instant>,
    /// Pass if the measured value is at least this.
    pub min: Option<f64>,
    /// Pass if the measured value is at most this.
    pub max: Option<f64>,
    /// What the check expects, for reports (`max(speed) in [20, 30]`).
    pub text: String,
    /// `expect = "fail"`: the check is meant to fail (it shows what a fault
    /// did); the test passes when it fails and fails when it passes.
    pub expect_fail: bool,
}

/// The test sections of one file, checked.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spec {
    /// Every signal, in the order they act: events' `set`s, overrides, faults.
    pub signals: Vec<TestSignal>,
    /// Every event, in file order.
    pub events: Vec<Event>,
    /// Every check, in file order.
    pub checks: Vec<Check>,
}

impl Spec {
    /// Whether the file has any test section at all.
    pub fn is_empty(&self) -> bool {
        self.signals.is_empty() && self.events.is_empty() && self.checks.is_empty()
    }

    /// Parse the test sections of scenario file text. Errors name the key.
    pub fn from_toml(text: &str) -> Result<Spec> {
        let sections: Sections =
            toml::from_str(text).map_err(|e| anyhow!("{}", e.to_string().trim_end()))?;
        build(sections)
    }
}

fn key(k: String, reason: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("key `{k}`: {reason}")
}

fn build(file: Sections) -> Result<Spec> {
    // Event names first: signals and checks refer to them.
    let mut event_index = BTreeMap::new();
    for (i, e) in file.events.iter().enumerate() {
        if e.name.is_empty() || event_index.insert(e.name.clone(), i).is_some() {
            return Err(key(
                format!("event[{i}].name"),
                format!("`{}` must be unique and not empty", e.name),
            ));
        }
    }
    if file.events.len() > MAX_EVENTS {
        return Err(key("event".into(), format!("at most {MAX_EVENTS} events")));
    }
    let find_event = |k: String, name: &str| {
        event_index.get(name).copied().ok_or_else(|| {
            let names: Vec<_> = event_index.keys().map(String::as_str).collect();
            key(
                k,
                format!("no event is named `{name}` (events: {})", list(&names)),
            )
        })
    };

    // Signals: the events' `set`s, then overrides, then faults.
    let mut signals = Vec::new();
    let mut set_starts: Vec<Vec<usize>> = vec![Vec::new(); file.events.len()];
    for (i, e) in file.events.iter().enumerate() {
        for (input, value) in &e.set {
            let k = format!("event[{i}].set.{input}");
            let target = match Target::by_name(input) {
                Some(t @ Target::Input(_)) => t,
                _ => {
                    return Err(key(
                        k,
                        "not an input (T_F, T_R, eta_F, eta_R, eta_dot_F, eta_dot_R)",
                    ))
                }
            };
            let signal = Signal::new(target, Effect::Replace(*value), Activation::Manual);
            signals::check(&signal, DELAY_LINE).map_err(|err| key(k, err))?;
            set_starts[i].push(signals.len());
            signals.push(TestSignal {
                name: format!("{}.set.{input}", e.name),
                signal,
                control: Control::Events,
                on_at_start: false,
            });
        }
    }
    let mut starts_by_signal: Vec<Vec<usize>> = Vec::new();
    let mut stops_by_signal: Vec<Vec<usize>> = Vec::new();
    starts_by_signal.resize(signals.len(), Vec::new());
    stops_by_signal.resize(signals.len(), Vec::new());
    let entries = file
        .overrides
        .iter()
        .enumerate()
        .map(|(i, e)| ("override", i, e))
        .chain(file.faults.iter().enumerate().map(|(i, e)| ("fault", i, e)));
    for (section, i, e) in entries {
        let at = |field: &str| format!("{section}[{i}].{field}");
        let (signal, control, start, stop) = signal_entry(section, e, &at, &find_event)?;
        if signals.iter().any(|s: &TestSignal| s.name == e.name) || e.name.is_empty() {
            return Err(key(
                at("name"),
                format!("`{}` must be unique and not empty", e.name),
            ));
        }
        signals.push(TestSignal {
            name: e.name.clone(),
            signal,
            control,
            on_at_start: false,
        });
        starts_by_signal.push(start.into_iter().collect());
        stops_by_signal.push(stop.into_iter().collect());
    }
    if signals.len() > MAX_SIGNALS {
        return Err(key(
            "fault".into(),
            format!("at most {MAX_SIGNALS} overrides, faults and `set`s together"),
        ));
    }

    // Events, with their actions.
    let mut events = Vec::new();
    for (i, e) in file.events.iter().enumerate() {
        let at = |field: &str| format!("event[{i}].{field}");
        let when = Condition::parse(&e.when).map_err(|err| key(at("when"), err))?;
        if !(e.hold.is_finite() && e.hold >= 0.0) {
            return Err(key(at("for"), "must be a time >= 0 s"));
        }
        let mut lookup = |field: &str, names: &[String]| -> Result<Vec<usize>> {
            names
                .iter()
                .map(|n| {
                    let j = signals.iter().position(|s| s.name == *n).ok_or_else(|| {
                        let names: Vec<_> = signals.iter().map(|s| s.name.as_str()).collect();
                        key(
                            at(field),
                            format!("no override or fault is named `{n}` (signals: {})", list(&names)),
                        )
                    })?;
                    if signals[j].control == Control::Window {
                        signals[j].control = Control::Events;
                        if !matches!(
                            signals[j].signal.activation,
                            Activation::Window { start, end } if start == 0.0 && end == f64::INFINITY
                        ) {
                            return Err(key(
                                at(field),
                                format!("`{n}` has a time window; an event cannot also switch it"),
                            ));
                        }
                        signals[j].signal.activation = Activation::Manual;
                        // Always on until now: stays on at the start unless an event starts it.
                        signals[j].on_at_start = true;
                    } else if let Control::While(_) = signals[j].control {
                        return Err(key(
                            at(field),
                            format!("`{n}` is active `while` an event holds; it cannot also be switched"),
                        ));
                    }
                    Ok(j)
                })
                .collect()
        };
        let mut start = lookup("start", &e.start)?;
        let mut stop = lookup("stop", &e.stop)?;
        start.extend(&set_starts[i]);
        for (j, s) in starts_by_signal.iter().enumerate() {
            if s.contains(&i) {
                start.push(j);
            }
        }
        for (j, s) in stops_by_signal.iter().enumerate() {
            if s.contains(&i) {
                stop.push(j);
            }
        }
        let drive = match &e.drive {
            None => None,
            Some(rows) => {
                let rows = rows
                    .iter()
                    .map(|r| DriveRow {
                        time: r[0],
                        torque: [r[1], r[2]],
                    })
                    .collect();
                Some(Drive::table(rows, TableMode::Steps).map_err(|err| key(at("drive"), err))?)
            }
        };
        events.push(Event {
            name: e.name.clone(),
            when_text: e.when.clone(),
            when,
            hold: e.hold,
            start,
            stop,
            drive,
            mark: e.mark.clone(),
            stop_run: e.stop_run,
        });
    }

    for (j, s) in signals.iter_mut().enumerate() {
        if events.iter().any(|e: &Event| e.start.contains(&j)) {
            s.on_at_start = false;
        }
    }

    // Checks.
    let mut checks: Vec<Check> = Vec::new();
    for (i, c) in file.checks.iter().enumerate() {
        let at = |field: &str| format!("check[{i}].{field}");
        if c.name.is_empty() || checks.iter().any(|x| x.name == c.name) {
            return Err(key(
                at("name"),
                format!("`{}` must be unique and not empty", c.name),
            ));
        }
        let instant = |field: &str, w: &Option<When>| -> Result<Option<Instant>> {
            match w {
                None => Ok(None),
                Some(When::Time(t)) if t.is_finite() => Ok(Some(Instant::Time(*t))),
                Some(When::Time(_)) => Err(key(at(field), "must be a finite time [s]")),
                Some(When::Event(name)) => Ok(Some(Instant::Event(find_event(at(field), name)?))),
            }
        };
        let operand = || -> Result<(Operand, &str)> {
            let s = c
                .signal
                .as_deref()
                .ok_or_else(|| key(at("signal"), format!("kind `{}` needs a signal", c.kind)))?;
            Ok((Operand::parse(s).map_err(|err| key(at("signal"), err))?, s))
        };
        let unused = |field: &str, present: bool| -> Result<()> {
            if present {
                Err(key(at(field), format!("not used by kind `{}`", c.kind)))
            } else {
                Ok(())
            }
        };
        let (measure, what) = match c.kind.as_str() {
            "max" | "min" => {
                unused("event", c.event.is_some())?;
                unused("when", c.when.is_some())?;
                unused("at", c.at.is_some())?;
                let (op, s) = operand()?;
                let m = if c.kind == "max" {
                    Measure::Max(op)
                } else {
                    Measure::Min(op)
                };
                (m, format!("{}({s})", c.kind))
            }
            "value" => {
                unused("event", c.event.is_some())?;
                unused("when", c.when.is_some())?;
                unused("from", c.from.is_some())?;
                unused("to", c.to.is_some())?;
                let (op, s) = operand()?;
                let when = instant("at", &c.at)?
                    .ok_or_else(|| key(at("at"), "kind `value` needs `at` (a time or an event)"))?;
                (Measure::Value(op, when), s.to_string())
            }
            "time" => {
                unused("signal", c.signal.is_some())?;
                unused("when", c.when.is_some())?;
                unused("at", c.at.is_some())?;
                unused("from", c.from.is_some())?;
                unused("to", c.to.is_some())?;
                let name = c
                    .event
                    .as_deref()
                    .ok_or_else(|| key(at("event"), "kind `time` needs an event"))?;
                (
                    Measure::Time(find_event(at("event"), name)?),
                    format!("t({name})"),
                )
            }
            "never" => {
                unused("signal", c.signal.is_some())?;
                unused("event", c.event.is_some())?;
                unused("at", c.at.is_some())?;
                unused("min", c.min.is_some())?;
                unused("max", c.max.is_some())?;
                let text = c
                    .when
                    .as_deref()
                    .ok_or_else(|| key(at("when"), "kind `never` needs a condition"))?;
                let cond = Condition::parse(text).map_err(|err| key(at("when"), err))?;
                (Measure::Never(cond), format!("never {text}"))
            }
            other => {
                return Err(key(
                    at("kind"),
                    format!("unknown kind `{other}` (choose one of max, min, value, time, never)"),
                ))
            }
        };
        for (field, v) in [("min", c.min), ("max", c.max)] {
            if v.is_some_and(|v| !v.is_finite()) {
                return Err(key(at(field), "must be finite"));
            }
        }
        if !matches!(measure, Measure::Never(_)) && c.min.is_none() && c.max.is_none() {
            return Err(key(
                at("min"),
                "give `min`, `max` or both: the bounds of a pass",
            ));
        }
        if let (Some(lo), Some(hi)) = (c.min, c.max) {
            if lo > hi {
                return Err(key(at("max"), format!("{hi} is below `min` = {lo}")));
            }
        }
        let text = match (c.min, c.max) {
            (Some(lo), Some(hi)) => format!("{what} in [{lo}, {hi}]"),
            (Some(lo), None) => format!("{what} >= {lo}"),
            (None, Some(hi)) => format!("{what} <= {hi}"),
            (None, None) => what,
        };
        let expect_fail = match c.expect.as_deref() {
            None | Some("pass") => false,
            Some("fail") => true,
            Some(other) => {
                return Err(key(
                    at("expect"),
                    format!("`{other}` is neither `pass` (the default) nor `fail`"),
                ))
            }
        };
        checks.push(Check {
            expect_fail,
            name: c.name.clone(),
            measure,
            from: instant("from", &c.from)?,
            to: instant("to", &c.to)?,
            min: c.min,
            max: c.max,
            text,
        });
    }
    Ok(Spec {
        signals,
        events,
        checks,
    })
}

fn list(names: &[&str]) -> String {
    if names.is_empty() {
        "none".into()
    } else {
        names.join(", ")
    }
}

type Found = (Signal, Control, Option<usize>, Option<usize>);

/// One `[[override]]` or `[[fault]]` entry: its effect, activation and the
/// events that start and stop it.
fn signal_entry(
    section: &str,
    e: &SignalEntry,
    at: &dyn Fn(&str) -> String,
    find_event: &dyn Fn(String, &str) -> Result<usize>,
) -> Result<Found> {
    let target = Target::by_name(&e.signal).ok_or_else(|| {
        // The operands' parser knows the names and suggests a close one.
        let why = match Operand::parse(&e.signal) {
            Err(unknown) => unknown,
            Ok(_) => format!(
                "`{}` is not an input (u.T_F, u.T_R, …) or a sensor channel (time and step cannot be faulted)",
                e.signal
            ),
        };
        key(at("signal"), why)
    })?;
    let kinds = if section == "override" {
        Effect::override_names()
    } else {
        Effect::fault_names()
    };
    // Which optional field each kind takes.
    let (effect, uses): (Effect, &[&str]) = {
        let need = |field: &str, v: Option<f64>| {
            v.ok_or_else(|| key(at(field), format!("kind `{}` needs `{field}`", e.kind)))
        };
        match e.kind.as_str() {
            k if !kinds.contains(&k) => {
                return Err(key(
                    at("kind"),
                    format!(
                        "unknown {section} kind `{k}` (choose one of {})",
                        kinds.join(", ")
                    ),
                ))
            }
            "replace" => (Effect::Replace(need("value", e.value)?), &["value"]),
            "add" => (Effect::Add(need("value", e.value)?), &["value"]),
            "multiply" => (Effect::Multiply(need("value", e.value)?), &["value"]),
            "stuck" => match e.value {
                Some(v) => (Effect::StuckAt(v), &["value"]),
                None => (Effect::StuckLast, &[]),
            },
            "stuck-last" => (Effect::StuckLast, &[]),
            "offset" => (Effect::Offset(need("value", e.value)?), &["value"]),
            "gain" => (Effect::Gain(need("value", e.value)?), &["value"]),
            "noise" => (
                Effect::Noise {
                    std_dev: need("std_dev", e.std_dev)?,
                    seed: e.seed.ok_or_else(|| {
                        key(
                            at("seed"),
                            "kind `noise` needs a `seed` (runs are reproducible)",
                        )
                    })?,
                },
                &["std_dev", "seed"],
            ),
            "dropout" => {
                let to = match e.to.as_deref() {
                    None | Some("hold") => Dropout::Hold,
                    Some("zero") => Dropout::Zero,
                    Some("nan") => Dropout::Nan,
                    Some(other) => {
                        return Err(key(
                            at("to"),
                            format!("`{other}` is not one of hold, zero, nan"),
                        ))
                    }
                };
                (Effect::Dropout(to), &["to"])
            }
            "delay" => (
                Effect::Delay(
                    e.steps
                        .ok_or_else(|| key(at("steps"), "kind `delay` needs `steps`"))?,
                ),
                &["steps"],
            ),
            "quantize" => (Effect::Quantize(need("step", e.step)?), &["step"]),
            _ => (Effect::RateLimit(need("rate", e.rate)?), &["rate"]),
        }
    };
    let given = [
        ("value", e.value.is_some()),
        ("std_dev", e.std_dev.is_some()),
        ("seed", e.seed.is_some()),
        ("to", e.to.is_some()),
        ("steps", e.steps.is_some()),
        ("step", e.step.is_some()),
        ("rate", e.rate.is_some()),
    ];
    for (field, present) in given {
        if present && !uses.contains(&field) {
            return Err(key(at(field), format!("not used by kind `{}`", e.kind)));
        }
    }
    let (activation, control, start, stop) = match (&e.start, &e.end, &e.while_) {
        (None, None, Some(ev)) => (
            Activation::Manual,
            Control::While(find_event(at("while"), ev)?),
            None,
            None,
        ),
        (_, _, Some(_)) => {
            return Err(key(
                at("while"),
                "give either `while` or `start`/`end`, not both",
            ))
        }
        (Some(When::Event(_)), Some(When::Time(_)), None)
        | (Some(When::Time(_)), Some(When::Event(_)), None) => {
            return Err(key(
                at("end"),
                "`start` and `end` must both be times or both be event names",
            ))
        }
        (None | Some(When::Time(_)), None | Some(When::Time(_)), None) => {
            let time = |w: &Option<When>, default: f64| match w {
                Some(When::Time(t)) => *t,
                _ => default,
            };
            (
                Activation::window(time(&e.start, 0.0), time(&e.end, f64::INFINITY)),
                Control::Window,
                None,
                None,
            )
        }
        (start, end, None) => {
            let event = |field: &str, w: &Option<When>| match w {
                Some(When::Event(name)) => find_event(at(field), name).map(Some),
                _ => Ok(None),
            };
            (
                Activation::Manual,
                Control::Events,
                event("start", start)?,
                event("end", end)?,
            )
        }
    };
    let signal = Signal::new(target, effect, activation);
    signals::check(&signal, DELAY_LINE).map_err(|err| {
        let field = match err {
            signals::SignalError::BadParameter(why) if why.contains("window") => "start",
            signals::SignalError::BadParameter(_) => uses.first().copied().unwrap_or("kind"),
            _ => "signal",
        };
        key(at(field), err)
    })?;
    Ok((signal, control, start, stop))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Scenario;

    const TEST: &str = "duration = 1.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 300.0]\n\
        [[fault]]\nname = \"f\"\nsignal = \"wheel_speed_R\"\nkind = \"gain\"\nvalue = 0.5\n\
        [[override]]\nname = \"o\"\nsignal = \"u.T_R\"\nkind = \"multiply\"\nvalue = 0.5\nstart = \"go\"\n\
        [[event]]\nname = \"go\"\nwhen = \"speed > 1\"\nset = { T_F = 10.0 }\n\
        [[check]]\nname = \"c\"\nkind = \"max\"\nsignal = \"faulted.wheel_speed_R\"\nfrom = \"go\"\nmax = 100.0\n";

    #[test]
    fn a_plain_scenario_reads_a_test_file_and_ignores_its_sections() {
        let plain = "duration = 1.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 300.0]\n";
        assert_eq!(
            Scenario::from_toml(TEST, "x").unwrap(),
            Scenario::from_toml(plain, "x").unwrap()
        );
        assert!(Spec::from_toml(plain).unwrap().is_empty());
    }

    #[test]
    fn signals_act_in_the_order_sets_overrides_faults_and_events_start_theirs() {
        let spec = Spec::from_toml(TEST).unwrap();
        let names: Vec<_> = spec.signals.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["go.set.T_F", "o", "f"]);
        assert_eq!(spec.signals[2].control, Control::Window);
        assert_eq!(spec.signals[1].control, Control::Events);
        assert_eq!(spec.signals[1].signal.activation, Activation::Manual);
        assert_eq!(spec.events[0].start, [0, 1]);
        assert_eq!(spec.checks[0].from, Some(Instant::Event(0)));
        assert_eq!(spec.checks[0].text, "max(faulted.wheel_speed_R) <= 100");
    }

    #[test]
    fn a_check_may_expect_to_fail_and_nothing_else() {
        let check = |expect: &str| {
            format!(
                "[[check]]\nname = \"c\"\nkind = \"max\"\nsignal = \"slip_R\"\nmax = 0.3\n{expect}"
            )
        };
        let spec = Spec::from_toml(&check("expect = \"fail\"")).unwrap();
        assert!(spec.checks[0].expect_fail);
        for default in ["", "expect = \"pass\""] {
            assert!(!Spec::from_toml(&check(default)).unwrap().checks[0].expect_fail);
        }
        let err = format!(
            "{:#}",
            Spec::from_toml(&check("expect = \"maybe\"")).unwrap_err()
        );
        assert!(
            err.contains("check[0].expect") && err.contains("`maybe`"),
            "{err}"
        );
    }
}
