//! `halfcar test` runs of test files (docs/testing.md), offline or with a
//! controller in the loop, and their JSON outcomes.

use crate::{halfcar, temp_dir, tools::root};
use serde_json::Value;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// A shipped test file, `examples/tests/<name>`.
pub fn example(name: &str) -> PathBuf {
    root().join("examples/tests").join(name)
}

/// The Python traction-control example with `args`, as a `--controller`
/// command.
pub fn traction_control(args: &str) -> String {
    format!(
        "python3 {} {args}",
        root().join("examples/python/traction_control.py").display()
    )
}

/// `halfcar test FILE --json` into a fresh folder, offline (no
/// `controller`) or in `mode` (`--lock-step`, `--real-time`) with it,
/// plus `extra` options: exit code, the outcome, the folder.
pub fn run(
    mode: &str,
    file: &Path,
    controller: Option<&str>,
    extra: &[&str],
) -> (Option<i32>, Value, PathBuf) {
    let dir = temp_dir(mode.trim_start_matches('-'));
    let out = dir.to_str().unwrap();
    let mut args = vec!["test", file.to_str().unwrap(), "--json", "--out", out];
    if let Some(c) = controller {
        args.extend([mode, "--controller", c]);
    }
    args.extend(extra);
    let done = halfcar(&args);
    let stdout = String::from_utf8_lossy(&done.stdout);
    let outcomes: Value = serde_json::from_str(&stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {stdout}\nstderr:\n{}",
            String::from_utf8_lossy(&done.stderr)
        )
    });
    (done.status.code(), outcomes[0].clone(), dir)
}

/// A check's entry in the JSON outcome.
pub fn check<'a>(outcome: &'a Value, name: &str) -> &'a Value {
    outcome["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("no check `{name}` in {outcome}"))
}

/// A check's measured value by name.
pub fn measured(outcome: &Value, name: &str) -> f64 {
    check(outcome, name)["measured"]
        .as_f64()
        .unwrap_or_else(|| panic!("`{name}` has no value: {outcome}"))
}

/// `halfcar test` in `mode` with the controller `true` on a file whose
/// event changes the drive (which a controller in the loop would
/// contradict): exit code and stderr.
pub fn run_with_a_drive_event(mode: &str) -> (Option<i32>, String) {
    let dir = temp_dir("drive-event");
    let file = dir.join("drive.toml");
    std::fs::write(
        &file,
        "duration = 1.0\n[drive]\nkind = \"constant\"\ntorque = [0.0, 100.0]\n\
         [[event]]\nname = \"brake\"\nwhen = \"speed > 3\"\n\
         drive = [[0.0, -100.0, -100.0]]\n",
    )
    .unwrap();
    let done = halfcar(&[
        "test",
        file.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        mode,
        "--controller",
        "true",
    ]);
    let err = String::from_utf8_lossy(&done.stderr).into_owned();
    (done.status.code(), err)
}

/// The rear tire's slip `(ωr − ẋ) / max(|ẋ|, 1 m/s)` at every row of a run's
/// CSV columns.
pub fn slip_r(c: &HashMap<String, Vec<f64>>) -> Vec<f64> {
    c["wheel_surface_speed_R"]
        .iter()
        .zip(&c["speed"])
        .map(|(w, v)| (w - v) / v.abs().max(1.0))
        .collect()
}

/// What a traction-controlled `tc-launch.toml` run (`with_tc`, its CSV
/// columns `c`) shows from 1 s on against the run without TC (`offline`):
/// the 600 N·m demand cut to what the tire carries (250–450 N·m), within
/// μ Fz (μ = 1.6), the mean rear slip at the 0.10 target within `slip_tol`,
/// and the final speed within `speed_tol` (relative) of the free run's:
/// the spinning wheel bought nothing.
pub fn assert_launch_controlled(
    c: &HashMap<String, Vec<f64>>,
    with_tc: &Value,
    offline: &Value,
    slip_tol: f64,
    speed_tol: f64,
) {
    let t = &c["time"];
    let late: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= 1.0).collect();
    let torque = &c["u.T_R"];
    assert!(
        late.iter().all(|&i| torque[i] > 250.0 && torque[i] < 450.0),
        "the torque is cut to what the tire carries"
    );
    for &i in &late {
        let (fx, fz) = (c["long_force_R"][i], c["normal_force_R"][i]);
        assert!(
            fx <= 1.6 * fz * (1.0 + 1e-9),
            "Fx {fx} N > μ Fz at t = {}",
            t[i]
        );
    }
    let slip = slip_r(c);
    let mean = late.iter().map(|&i| slip[i]).sum::<f64>() / late.len() as f64;
    assert!(
        (mean - 0.10).abs() < slip_tol,
        "mean slip {mean} vs target 0.10"
    );
    let (v_tc, v_free) = (
        measured(with_tc, "speed at the end"),
        measured(offline, "speed at the end"),
    );
    assert!(
        (v_tc - v_free).abs() < speed_tol * v_free,
        "{v_tc} vs {v_free} m/s"
    );
}
