//! Test files with a controller in the loop (`halfcar test --lock-step
//! --controller CMD`, docs/testing.md): the Python traction-control example
//! against the shipped `tc-*` examples, the same files offline for the
//! contrast, a constant-torque controller that must reproduce the offline
//! run bit for bit, and every way a controller can fail the run.

use halfcar_suite::csvfile::columns;
use halfcar_suite::temp_dir;
use halfcar_suite::testfiles::{self, check, example, measured, run_with_a_drive_event, slip_r};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// The traction-control example with `args`, as a `--controller` command.
fn tc(args: &str) -> String {
    testfiles::traction_control(args)
}

/// `halfcar test FILE --json`, offline or with `controller` in lock-step.
fn run(file: &Path, controller: Option<&str>, extra: &[&str]) -> (Option<i32>, Value, PathBuf) {
    testfiles::run("--lock-step", file, controller, extra)
}

const PEAK: &str = "peak rear slip after the first 0.2 s";

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn traction_control_holds_the_launch_slip_that_spins_the_wheel_offline() {
    let file = example("tc-launch.toml");
    // Offline the 600 N·m demand goes to the wheel as it is: it spins up.
    let (code, offline, _) = run(&file, None, &[]);
    assert_eq!(code, Some(1), "{offline}");
    let spun = measured(&offline, PEAK);
    assert!(spun > 5.0, "the rear wheel spins up without TC: {spun}");

    let (code, with_tc, dir) = run(&file, Some(&tc("--demand 600")), &[]);
    assert_eq!(code, Some(0), "{with_tc}");
    assert_eq!(with_tc["passed"], true, "{with_tc}");
    let held = measured(&with_tc, PEAK);
    assert!(
        held < 0.3 && held < spun / 20.0,
        "with TC {held}, without {spun}"
    );

    // The run itself: every step judged, the controller cut the torque, the
    // tire works at its friction limit, the slip settles at the target.
    let c = columns(&dir.join("tc-launch.csv"));
    assert_eq!(c["time"].len(), 3001, "3000 steps and the start");
    testfiles::assert_launch_controlled(&c, &with_tc, &offline, 0.01, 0.01);
}

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn traction_control_passes_the_mu_drop_that_fails_offline() {
    let file = example("tc-mu-drop.toml");
    const AFTER: &str = "peak rear slip after the drop";
    // Offline: 300 N·m onto μ = 0.4, only the slip check fails.
    let (code, offline, _) = run(&file, None, &[]);
    assert_eq!(code, Some(1), "{offline}");
    let failed: Vec<&str> = offline["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["passed"] == false)
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(failed, [AFTER], "{offline}");
    let spun = measured(&offline, AFTER);
    assert!(
        spun > 1.0,
        "the rear wheel spins up on the low grip: {spun}"
    );

    let (code, with_tc, dir) = run(&file, Some(&tc("--demand 300")), &[]);
    assert_eq!(code, Some(0), "{with_tc}");
    let held = measured(&with_tc, AFTER);
    assert!(
        held < 0.3 && held < spun / 5.0,
        "with TC {held}, without {spun}"
    );

    // The grip reached the lock-step model: the rear tire pulled up to 1.5
    // of its load before the drop and at most 0.4 of it after; the
    // controller cut the torque to about what 0.4 carries (μ N r0, plus what
    // the bearings and the wheel's own acceleration take).
    let c = columns(&dir.join("tc-mu-drop.csv"));
    let drop = check(&with_tc, "the rear tire meets the drop")["measured"]
        .as_f64()
        .unwrap();
    let t = &c["time"];
    let ratio = |i: usize| c["long_force_R"][i] / c["normal_force_R"][i];
    let before = (0..t.len())
        .filter(|&i| (1.0..2.5).contains(&t[i]))
        .map(ratio)
        .fold(f64::MIN, f64::max);
    assert!(
        before > 0.5,
        "high grip before the drop: Fx/Fz up to {before}"
    );
    let after: Vec<usize> = (0..t.len()).filter(|&i| t[i] > drop).collect();
    for &i in &after {
        assert!(
            ratio(i) <= 0.4 + 1e-9,
            "Fx/Fz = {} at t = {}",
            ratio(i),
            t[i]
        );
    }
    let late: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= 3.0).collect();
    let mean =
        |f: &dyn Fn(usize) -> f64| late.iter().map(|&i| f(i)).sum::<f64>() / late.len() as f64;
    let torque = mean(&|i| c["u.T_R"][i]);
    let carried = mean(&|i| 0.4 * c["normal_force_R"][i] * 0.22);
    assert!(
        (carried..1.6 * carried).contains(&torque),
        "mean rear torque {torque} N·m, μ N r0 = {carried} N·m"
    );
}

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn traction_control_integrates_model_time_so_half_the_step_is_the_same_controller() {
    // tc-launch at half the step, the ECU every 2 steps: the same 1 ms
    // ECU in model time. An integral that took each period as 1 ms per
    // step would double k_i here (peak slip 0.17 instead of 0.23).
    let dir = temp_dir("lockstep-half-step");
    let file = dir.join("tc-launch-half-step.toml");
    let launch = std::fs::read_to_string(example("tc-launch.toml")).unwrap();
    let half = launch.replacen("\n[drive]", "\ndt = 0.0005\n\n[drive]", 1);
    assert_ne!(half, launch);
    std::fs::write(&file, half).unwrap();
    let (code, at_1ms, _) = run(&example("tc-launch.toml"), Some(&tc("--demand 600")), &[]);
    assert_eq!(code, Some(0), "{at_1ms}");
    let (code, at_half, half_dir) = run(&file, Some(&tc("--demand 600 --period 2")), &[]);
    assert_eq!(code, Some(0), "{at_half}");
    let rows = columns(&half_dir.join("tc-launch-half-step.csv"))["time"].len();
    assert_eq!(rows, 6001, "6000 steps of 0.5 ms and the start");
    for (check, tolerance) in [(PEAK, 0.02), ("speed at the end", 0.001)] {
        let (a, b) = (measured(&at_1ms, check), measured(&at_half, check));
        assert!(
            (a - b).abs() <= tolerance * a,
            "{check}: {a} at 1 ms, {b} at 0.5 ms"
        );
    }
}

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn a_rear_wheel_speed_dropout_blinds_the_controller_and_the_verdict_says_by_how_much() {
    let controller = tc("--demand 600");
    let (code, outcome, dir) = run(
        &example("tc-wheel-speed-dropout.toml"),
        Some(&controller),
        &[],
    );
    // Exactly one check fails, the one expected to: the test passes.
    assert_eq!(code, Some(0), "{outcome}");
    let labels: Vec<(bool, bool)> = outcome["checks"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["passed"].as_bool().unwrap(),
                c["expect_fail"].as_bool().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        labels,
        [
            (false, true),
            (true, false),
            (true, false),
            (true, false),
            (true, false)
        ],
        "{outcome}"
    );
    let missed = check(&outcome, "peak rear slip during the dropout");
    let slip = missed["measured"].as_f64().unwrap();
    let t = missed["at_s"].as_f64().unwrap();
    assert!(
        slip > 1.0,
        "the wheel spun up while the sensor held: {slip}"
    );
    assert!((0.5..1.0).contains(&t), "within the dropout: {t} s");
    let before = measured(&outcome, "peak rear slip before the dropout");
    assert!(slip > 10.0 * before, "{slip} vs {before} before the fault");

    // The same launch without the fault holds the slip in the same window:
    // the spin-up is the fault's doing.
    let (_, clean, clean_dir) = run(&example("tc-launch.toml"), Some(&controller), &[]);
    let c = columns(&clean_dir.join("tc-launch.csv"));
    let slip_clean = slip_r(&c);
    let window = |t: f64| (0.5..=1.0).contains(&t);
    let clean_peak = (0..slip_clean.len())
        .filter(|&i| window(c["time"][i]))
        .map(|i| slip_clean[i])
        .fold(f64::MIN, f64::max);
    assert!(clean_peak < 0.3, "{clean_peak}: {clean}");

    // What the controller read: the rear sensor held its value of 0.499 s
    // through the window, and was true outside it.
    let f = columns(&dir.join("tc-wheel-speed-dropout.csv"));
    let (t, seen, truth) = (&f["time"], &f["faulted.wheel_speed_R"], &f["wheel_speed_R"]);
    let held = (0..t.len())
        .rfind(|&i| t[i] < 0.5 - 1e-9)
        .map(|i| truth[i])
        .unwrap();
    for i in 0..t.len() {
        if t[i] >= 0.5 - 1e-9 && t[i] < 1.0 - 1e-9 {
            assert_eq!(seen[i], held, "held at t = {}", t[i]);
        } else {
            assert_eq!(seen[i], truth[i], "true at t = {}", t[i]);
        }
    }
}

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn a_constant_torque_controller_reproduces_the_offline_run_bit_for_bit() {
    // 6000 steps in one request: more than the server's log queue holds
    // (hil::server::LOG_QUEUE), so the lock-step loop must wait for the judge.
    let dir = temp_dir("lockstep-constant");
    let file = dir.join("constant.toml");
    std::fs::write(
        &file,
        "name = \"constant\"\nduration = 6.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 250.0]\n\
         [[check]]\nname = \"top\"\nkind = \"max\"\nsignal = \"speed\"\nmin = 1.0\n",
    )
    .unwrap();
    let (code, offline, off_dir) = run(&file, None, &[]);
    assert_eq!(code, Some(0), "{offline}");
    let controller = tc("--demand 250 --kp 0 --ki 0 --period 10000");
    let (code, locked, lock_dir) = run(&file, Some(&controller), &[]);
    assert_eq!(code, Some(0), "{locked}");
    assert_eq!(measured(&locked, "top"), measured(&offline, "top"));
    let a = std::fs::read(off_dir.join("constant.csv")).unwrap();
    let b = std::fs::read(lock_dir.join("constant.csv")).unwrap();
    assert_eq!(a.len(), b.len());
    assert!(a == b, "the lock-step CSV differs from the offline one");
}

#[test]
#[cfg_attr(
    not(has_py_iceoryx2),
    ignore = "needs python3 with the iceoryx2 package: bash .ci/setup.d/20-ipc.sh"
)]
fn a_controller_that_quits_early_or_hangs_is_an_error() {
    let file = example("tc-launch.toml");
    let (code, early, _) = run(&file, Some(&tc("--end 1")), &[]);
    assert_eq!(code, Some(1));
    let why = early["error"].as_str().unwrap();
    assert!(why.contains("before the test's end at 3 s"), "{why}");
    assert!(early["checks"].as_array().unwrap().is_empty(), "no verdict");

    let hang = format!("sh -c '{} --end 0.5; sleep 60'", tc(""));
    let (code, hung, _) = run(&file, Some(&hang), &["--step-timeout", "1"]);
    assert_eq!(code, Some(1));
    let why = hung["error"].as_str().unwrap();
    assert!(
        why.contains("hung: no model step for 1 s after step 500"),
        "{why}"
    );
}

#[test]
fn a_controller_that_never_connects_or_fails_is_an_error() {
    let file = example("tc-launch.toml");
    let (code, silent, _) = run(&file, Some("sleep 30"), &["--connect-timeout", "1"]);
    assert_eq!(code, Some(1));
    let why = silent["error"].as_str().unwrap();
    assert!(
        why.contains("never connected") && why.contains("1 s"),
        "{why}"
    );

    let (code, failed, _) = run(&file, Some("sh -c 'exit 3'"), &[]);
    assert_eq!(code, Some(1));
    let why = failed["error"].as_str().unwrap();
    assert!(why.contains("failed (exit status: 3)"), "{why}");
}

#[test]
fn lock_step_refuses_what_the_controller_would_contradict() {
    let (code, err) = run_with_a_drive_event("--lock-step");
    assert_eq!(code, Some(1));
    for part in ["drive.toml", "event[0].drive", "brake", "no test was run"] {
        assert!(err.contains(part), "`{part}` missing: {err}");
    }
}
