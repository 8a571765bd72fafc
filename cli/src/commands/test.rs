//! `halfcar test FILE...`: test files (scenarios with overrides, faults,
//! events and checks, docs/testing.md) run offline, or with
//! `--lock-step --controller CMD` or `--real-time --controller CMD` with a
//! controller in the loop
//! (`halfcar_hil::testing`); a table of verdicts, JUnit XML for CI, and a
//! non-zero exit when a check fails. Every file is read and checked before
//! the first run starts.

use super::common::print_json;
use anyhow::{bail, Result};
use halfcar_hil::testing::{check_controlled, run_controlled, Controller, Mode, RealTime};
use halfcar_sim::output::{write_atomically, Staged};
use halfcar_sim::testing::report::{junit, number};
use halfcar_sim::testing::{run_test, Outcome, Test};
use serde_json::json;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args, Debug, Clone)]
pub struct Args {
    /// Test files (TOML scenarios with [[override]], [[fault]], [[event]], [[check]]).
    #[arg(required = true, value_name = "FILE")]
    pub files: Vec<PathBuf>,
    /// Parameter file over each test's own parameters.
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// Output folder for one CSV per test (true and `faulted.` channels, the
    /// `active` and `events` bit sets); files appear when all runs are done.
    #[arg(long, default_value = "out/test")]
    pub out: PathBuf,
    /// Write the verdicts as JUnit XML to FILE.
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Print the outcomes as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Run each test in lock-step with the --controller in the loop: the
    /// model steps only when the controller asks, on the scenario's road,
    /// with the controller's torques.
    #[arg(long, requires = "controller", conflicts_with = "real_time")]
    pub lock_step: bool,
    /// Run each test on the clock (as `halfcar run`) with the --controller
    /// as a real-time client: it reads `<prefix>/state` and publishes its
    /// torques on `<prefix>/input`; the model starts at its first input and
    /// the scenario gives the road. A lost sample, an overrun or a
    /// fail-safe entry makes the run an error.
    #[arg(long, requires = "controller")]
    pub real_time: bool,
    /// The controller: a command line run by `sh -c "exec CMD"` with
    /// HALFCAR_PREFIX (its service prefix) and HALFCAR_END_TIME [s] set; it
    /// must exit with status 0 when the model answers (lock-step) or
    /// publishes (real time) FLAG_STOPPING.
    #[arg(long, value_name = "CMD")]
    pub controller: Option<String>,
    /// Longest wait for the controller's first step [s].
    #[arg(long, default_value_t = 30.0, value_name = "S")]
    pub connect_timeout: f64,
    /// Longest time the controller may leave the model without a step, and
    /// may take to exit after the end [s].
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    pub step_timeout: f64,
    /// --real-time: fail-safe (an error of the run) after this long without
    /// a valid input from the controller [ms].
    #[arg(
        long,
        default_value_t = 100.0,
        value_name = "MS",
        requires = "real_time"
    )]
    pub input_timeout: f64,
    /// --real-time: overruns of the loop tolerated (each reported); one more
    /// makes the run an error. For a loaded machine only.
    #[arg(long, default_value_t = 0, value_name = "N", requires = "real_time")]
    pub max_overruns: u64,
    /// --real-time: SCHED_FIFO priority of the loop thread (1–99); warns and
    /// goes on if refused.
    #[arg(long, requires = "real_time", value_parser = clap::value_parser!(i32).range(1..=99))]
    pub priority: Option<i32>,
    /// --real-time: pin the loop thread to this CPU.
    #[arg(long, requires = "real_time")]
    pub cpu: Option<usize>,
}

/// A timeout option in seconds, checked.
fn timeout(v: f64, option: &str) -> Result<std::time::Duration> {
    if v.is_finite() && v > 0.0 && v <= 3600.0 {
        Ok(std::time::Duration::from_secs_f64(v))
    } else {
        bail!("{option} must be between 0 and 3600 s, not {v}")
    }
}

pub fn run(args: Args) -> Result<ExitCode> {
    if args.controller.is_some() && !args.lock_step && !args.real_time {
        bail!("--controller needs --lock-step or --real-time");
    }
    let mode = if args.real_time {
        Mode::RealTime(RealTime {
            priority: args.priority,
            cpu: args.cpu,
            input_timeout: match args.input_timeout {
                ms if ms.is_finite() && ms > 0.0 && ms <= 60_000.0 => {
                    std::time::Duration::from_secs_f64(ms / 1e3)
                }
                ms => bail!("--input-timeout must be between 0 and 60000 ms, not {ms}"),
            },
            max_overruns: args.max_overruns,
        })
    } else {
        Mode::LockStep
    };
    let controller = match &args.controller {
        Some(command) => Some(Controller {
            command: command.clone(),
            connect_timeout: timeout(args.connect_timeout, "--connect-timeout")?,
            step_timeout: timeout(args.step_timeout, "--step-timeout")?,
            mode,
        }),
        None => None,
    };
    // All files first: no run starts on an invalid file.
    let mut tests = Vec::new();
    let mut problems = Vec::new();
    for f in &args.files {
        let loaded = Test::load(f, args.params.as_deref()).and_then(|t| match &controller {
            Some(c) => check_controlled(&t.spec, c.mode.option())
                .map(|()| t)
                .map_err(|e| anyhow::anyhow!("{}: {e:#}", f.display())),
            None => Ok(t),
        });
        match loaded {
            Ok(t) => tests.push(t),
            Err(e) => problems.push(format!("{e:#}")),
        }
    }
    if !problems.is_empty() {
        bail!("no test was run:\n  {}", problems.join("\n  "));
    }
    let out = Staged::begin(&args.out)?;
    let mut outcomes = Vec::new();
    for (i, (test, file)) in tests.iter().zip(&args.files).enumerate() {
        let stem = file
            .file_stem()
            .map_or_else(|| "test".into(), |s| s.to_string_lossy().into_owned());
        let csv = out.path(&format!("{stem}.csv"));
        let mut outcome = match &controller {
            None => run_test(&test.setup, &test.spec, Some(&csv))?,
            Some(c) => {
                let prefix = format!("halfcar-test-{}-{i}", std::process::id());
                run_controlled(test, Some(&csv), c, &prefix)?
            }
        };
        outcome.csv = Some(out.final_path(&format!("{stem}.csv")));
        outcomes.push(outcome);
    }
    out.commit()?;
    if let Some(path) = &args.junit {
        write_atomically(path, junit(&outcomes).as_bytes())?;
    }
    let passed = outcomes.iter().all(Outcome::passed);
    if args.json {
        print_json(&json!(outcomes
            .iter()
            .map(outcome_json)
            .collect::<Vec<_>>()))?;
    } else {
        print_table(&outcomes);
    }
    Ok(if passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

fn outcome_json(o: &Outcome) -> serde_json::Value {
    json!({
        "name": o.name,
        "passed": o.passed(),
        "error": o.error,
        "steps": o.steps,
        "end_time_s": o.end_time,
        "stopped_by": o.stopped_by,
        "signals": o.signals,
        "fired": o.fired.iter().map(|(e, t)| json!({"event": e, "time_s": t})).collect::<Vec<_>>(),
        "marks": o.marks.iter().map(|m| json!({"time_s": m.time, "event": m.event, "text": m.text})).collect::<Vec<_>>(),
        "csv": o.csv,
        "checks": o.verdicts.iter().map(|v| json!({
            "name": v.name,
            "expect": v.expect,
            "passed": v.passed,
            "expect_fail": v.expect_fail,
            "as_expected": v.as_expected(),
            "measured": v.measured,
            "at_s": v.at,
            "note": v.note,
        })).collect::<Vec<_>>(),
    })
}

fn print_table(outcomes: &[Outcome]) {
    let mut rows = vec![[
        "test".to_string(),
        "check".into(),
        "result".into(),
        "measured".into(),
        "at [s]".into(),
        "expected".into(),
    ]];
    for o in outcomes {
        if let Some(e) = &o.error {
            rows.push([
                o.name.clone(),
                "run".into(),
                "ERROR".into(),
                "-".into(),
                "-".into(),
                e.clone(),
            ]);
        }
        for v in &o.verdicts {
            let expect = if v.note.is_empty() {
                v.expect.clone()
            } else {
                format!("{} ({})", v.expect, v.note)
            };
            rows.push([
                o.name.clone(),
                v.name.clone(),
                v.label().into(),
                number(v.measured.map(|m| (m * 1e6).round() / 1e6)),
                number(v.at),
                expect,
            ]);
        }
    }
    let widths: Vec<usize> = (0..6)
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    for r in &rows {
        let line: Vec<String> = r
            .iter()
            .zip(&widths)
            .map(|(cell, w)| format!("{cell:<w$}"))
            .collect();
        println!("{}", line.join("  ").trim_end());
    }
    let checks: usize = outcomes.iter().map(|o| o.verdicts.len()).sum();
    let failed: usize = outcomes
        .iter()
        .map(|o| o.verdicts.iter().filter(|v| !v.as_expected()).count())
        .sum();
    let xfailed: usize = outcomes
        .iter()
        .map(|o| {
            o.verdicts
                .iter()
                .filter(|v| v.expect_fail && !v.passed)
                .count()
        })
        .sum();
    let errors = outcomes.iter().filter(|o| o.error.is_some()).count();
    println!(
        "\n{} tests, {checks} checks: {} passed, {failed} failed, {errors} runs with errors",
        outcomes.len(),
        checks - failed
    );
    if xfailed > 0 {
        println!(
            "({xfailed} of the passed checks have expect = \"fail\" and failed as expected: xfail)"
        );
    }
    for o in outcomes {
        for m in &o.marks {
            println!(
                "{}: mark at t = {} s ({}): {}",
                o.name, m.time, m.event, m.text
            );
        }
        if let Some(e) = &o.stopped_by {
            println!("{}: stopped by event `{e}` at t = {} s", o.name, o.end_time);
        }
    }
}
