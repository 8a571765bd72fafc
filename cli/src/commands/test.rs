//! `halfcar test FILE...`: test files (scenarios with overrides, faults,
//! events and checks, docs/testing.md) run offline; a table of verdicts,
//! JUnit XML for CI, and a non-zero exit when a check fails. Every file is
//! read and checked before the first run starts.

use super::common::print_json;
use anyhow::{bail, Result};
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
}

pub fn run(args: Args) -> Result<ExitCode> {
    // All files first: no run starts on an invalid file.
    let mut tests = Vec::new();
    let mut problems = Vec::new();
    for f in &args.files {
        match Test::load(f, args.params.as_deref()) {
            Ok(t) => tests.push(t),
            Err(e) => problems.push(format!("{e:#}")),
        }
    }
    if !problems.is_empty() {
        bail!("no test was run:\n  {}", problems.join("\n  "));
    }
    let out = Staged::begin(&args.out)?;
    let mut outcomes = Vec::new();
    for (test, file) in tests.iter().zip(&args.files) {
        let stem = file
            .file_stem()
            .map_or_else(|| "test".into(), |s| s.to_string_lossy().into_owned());
        let csv = out.path(&format!("{stem}.csv"));
        let mut outcome = run_test(&test.setup, &test.spec, Some(&csv))?;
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
                if v.passed { "pass" } else { "FAIL" }.into(),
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
        .map(|o| o.verdicts.iter().filter(|v| !v.passed).count())
        .sum();
    let errors = outcomes.iter().filter(|o| o.error.is_some()).count();
    println!(
        "\n{} tests, {checks} checks: {} passed, {failed} failed, {errors} runs with errors",
        outcomes.len(),
        checks - failed
    );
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
