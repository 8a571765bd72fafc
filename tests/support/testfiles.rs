//! `halfcar test` runs of test files (docs/testing.md), offline or with a
//! controller in the loop, and their JSON outcomes.

use crate::{halfcar, temp_dir, tools::root};
use serde_json::Value;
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
