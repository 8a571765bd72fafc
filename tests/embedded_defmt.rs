//! `defmt::Format` on the core's public types, exercised on the host with
//! a test logger (firmware/defmt-check/tests/format.rs). It runs as a
//! nested cargo build of its own: the `defmt` feature cannot join the
//! workspace's feature set (its symbols break the cdylibs' link).

use halfcar_suite::tools::{cargo, check, root, run_with_timeout};
use std::time::Duration;

#[test]
fn defmt_format_writes_the_exact_numbers() {
    let out = run_with_timeout(
        cargo(&root())
            .args([
                "test",
                "--release",
                "--manifest-path",
                "firmware/defmt-check/Cargo.toml",
            ])
            .env(
                "CARGO_TARGET_DIR",
                root().join("firmware/target/defmt-host"),
            ),
        Duration::from_secs(900),
    );
    check("cargo test of firmware/defmt-check", &out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("test format_writes_the_exact_numbers_of_state_and_outputs ... ok"),
        "the defmt test did not run:\n{text}"
    );
}
