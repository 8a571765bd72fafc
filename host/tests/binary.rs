//! Having an integration test here makes cargo build the `halfcar` binary
//! (target/<profile>/halfcar) whenever this package is tested, so that
//! `cargo test --workspace` builds it before the root package's tests in
//! tests/*.rs, which run it, start. (Cargo compiles every test target of a
//! run before it runs any.)

use std::process::Command;

#[test]
fn the_binary_runs_and_reports_its_version() {
    let out = Command::new(env!("CARGO_BIN_EXE_halfcar"))
        .arg("--version")
        .output()
        .expect("run halfcar");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("halfcar "), "{text}");
}
