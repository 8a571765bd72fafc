//! Test files with a real-time controller in the loop (`halfcar test
//! --real-time --controller CMD`, docs/testing.md): the Python
//! traction-control example as a client of the clocked model on
//! `tc-launch`, against the same file offline and bounds that hold for a
//! controller whose torque acts up to a period late; and every way the run
//! becomes an error instead of a verdict (fail-safe, overruns, a controller
//! that never speaks, events that would act on the run).
//!
//! No wall-clock time is asserted. The verdict run tolerates overruns
//! (`--max-overruns`): the CI machine is shared, and an overrun skips
//! periods of wall-clock time, not model time; the strict default (an
//! overrun is an error) is the subject of its own test.

use halfcar_suite::csvfile::columns;
use halfcar_suite::temp_dir;
use halfcar_suite::testfiles::{self, example, measured, run_with_a_drive_event};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The traction-control example in real-time mode with `args`.
fn tc(args: &str) -> String {
    testfiles::traction_control(&format!("--real-time {args}"))
}

/// `halfcar test FILE --json`, offline or `--real-time` with `controller`.
fn run(file: &Path, controller: Option<&str>, extra: &[&str]) -> (Option<i32>, Value, PathBuf) {
    testfiles::run("--real-time", file, controller, extra)
}

const PEAK: &str = "peak rear slip after the first 0.2 s";
/// Overruns the verdict runs tolerate on a shared machine (of 3000 periods).
const TOLERATED: &str = "1000";

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn a_real_time_traction_control_holds_the_launch_slip_that_spins_the_wheel_offline() {
    let file = example("tc-launch.toml");
    let (code, offline, _) = run(&file, None, &[]);
    assert_eq!(code, Some(1), "{offline}");
    let spun = measured(&offline, PEAK);
    assert!(spun > 5.0, "the rear wheel spins up without TC: {spun}");

    let (code, rt, dir) = run(
        &file,
        Some(&tc("--demand 600")),
        // A shared CI machine can stall the Python controller for longer
        // than the default 100 ms; this test judges the verdict, the
        // fail-safe test below the timeout.
        &["--max-overruns", TOLERATED, "--input-timeout", "1000"],
    );
    assert_eq!(code, Some(0), "{rt}");
    assert_eq!(rt["passed"], true, "{rt}");
    assert!(rt["error"].is_null(), "{rt}");
    // Tolerated overruns, if any, are listed (once, with the bound).
    let tolerated: Vec<&Value> = rt["marks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["event"] == "real-time loop")
        .collect();
    assert!(tolerated.len() <= 1, "{rt}");
    for m in tolerated {
        let text = m["text"].as_str().unwrap();
        assert!(text.contains("tolerated (--max-overruns 1000)"), "{text}");
    }
    // The torque acts a period (1 ms) or a poll late, so the peak is not
    // lock-step's; the check's bound (0.3) and far below the spinning wheel.
    let held = measured(&rt, PEAK);
    assert!(
        held < 0.3 && held < spun / 20.0,
        "with TC {held}, without {spun}"
    );

    // Every step judged, on the model's uniform time grid, up to the end
    // and no further (the step limit, not the wall clock, ends the run).
    let c = columns(&dir.join("tc-launch.csv"));
    let t = &c["time"];
    assert_eq!(t.len(), 3001, "3000 steps and the start");
    for (i, ti) in t.iter().enumerate() {
        assert!((ti - i as f64 * 1e-3).abs() < 1e-9, "row {i} at t = {ti}");
    }
    // The controller, not the scenario, drove: the 600 N·m demand is cut to
    // what the tire carries, which stays within μ Fz, and the slip settles
    // at the target (a delay of a period moves it little: the slip changes
    // over tens of milliseconds).
    testfiles::assert_launch_controlled(&c, &rt, &offline, 0.02, 0.02);
}

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn a_controller_that_stops_publishing_puts_the_model_in_fail_safe_an_error() {
    let file = example("tc-launch.toml");
    let quiet = format!("sh -c '{} --demand 600 --end 0.5; sleep 60'", tc(""));
    let (code, out, _) = run(
        &file,
        Some(&quiet),
        &[
            "--max-overruns",
            TOLERATED,
            "--input-timeout",
            "50",
            "--step-timeout",
            "2",
        ],
    );
    assert_eq!(code, Some(1), "{out}");
    let why = out["error"].as_str().unwrap();
    assert!(
        why.contains("1 fail-safe entr") && why.contains("for 50 ms"),
        "{why}"
    );
    assert!(out["checks"].as_array().unwrap().is_empty(), "no verdict");
}

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn an_overrun_is_an_error_by_default() {
    // A 10 µs period: shorter than the loop's wake-up latency on a
    // general-purpose kernel, so the clocked loop overruns within its
    // 20000 periods.
    let dir = temp_dir("realtime-overrun");
    let file = dir.join("fast.toml");
    std::fs::write(
        &file,
        "name = \"fast\"\nduration = 0.2\ndt = 0.00001\n[drive]\nkind = \"constant\"\n\
         torque = [0.0, 100.0]\n[[check]]\nname = \"top\"\nkind = \"max\"\nsignal = \"speed\"\n\
         min = 0.0\n",
    )
    .unwrap();
    let (code, out, _) = run(&file, Some(&tc("--demand 100")), &[]);
    assert_eq!(code, Some(1), "{out}");
    let why = out["error"].as_str().unwrap();
    assert!(
        why.contains("overrun(s) of the clocked loop") && why.contains("at most 0 tolerated"),
        "{why}"
    );
    assert!(out["checks"].as_array().unwrap().is_empty(), "no verdict");
}

#[test]
fn a_controller_that_never_speaks_is_an_error() {
    let file = example("tc-launch.toml");
    let (code, silent, _) = run(&file, Some("sleep 30"), &["--connect-timeout", "1"]);
    assert_eq!(code, Some(1), "{silent}");
    let why = silent["error"].as_str().unwrap();
    assert!(
        why.contains("never connected: no valid input came within 1 s")
            && why.contains("$HALFCAR_PREFIX/input"),
        "{why}"
    );
}

#[test]
fn real_time_refuses_events_that_act_on_the_run() {
    let (code, err) = run_with_a_drive_event("--real-time");
    assert_eq!(code, Some(1));
    for part in [
        "drive.toml",
        "event[0].drive",
        "not supported with --real-time",
        "no test was run",
    ] {
        assert!(err.contains(part), "`{part}` missing: {err}");
    }
}
