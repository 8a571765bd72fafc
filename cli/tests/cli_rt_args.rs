//! Bad options of `halfcar run` / `halfcar client` fail with a message that
//! names the option, before any shared memory is touched.
//!
//! (Being an integration test of the `halfcar` package, this file also makes
//! `cargo test` build the `halfcar` binary that tests/rt_*.rs and
//! tests/ipc_*.rs of the root package spawn.)

use std::process::Command;

fn halfcar(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_halfcar"))
        .args(args)
        .output()
        .expect("run halfcar");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn bad_run_options_are_named() {
    for (args, needle) in [
        (&["run", "--rate", "0"][..], "--rate"),
        (&["run", "--steps-per-period", "0"], "--steps-per-period"),
        (&["run", "--priority", "120"], "--priority"),
        (&["run", "--spin-us", "5000"], "--spin-us"),
        (&["run", "--integrator", "euler9"], "integrator"),
        (&["run", "--service-prefix", "a b"], "prefix"),
        (&["run", "--dt=-1"], "dt"),
        (&["client", "drive", "--profile", "1:0,1;0:0,2"], "profile"),
        (&["client", "lock-step", "--batch", "0"], "--batch"),
    ] {
        let (ok, err) = halfcar(args);
        assert!(!ok, "{args:?} should fail");
        assert!(
            err.contains(needle),
            "{args:?}: message `{err}` should name {needle}"
        );
        assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    }
}
