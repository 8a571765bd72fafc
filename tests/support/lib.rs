//! The one helper library of the integration tests in `tests/`: the
//! `halfcar` binary and temporary folders (here), external tools and
//! processes with time limits (`tools`), model and client processes with a
//! watchdog (`procs`), `halfcar test` runs and their outcomes (`testfiles`),
//! CSV columns (`csvfile`), network namespaces (`netns`).
//!
//! A test that needs a tool outside cargo is gated by a `cfg` that
//! `build.rs` sets when the tool is there, e.g.
//! `#[cfg_attr(not(has_qemu), ignore = "needs qemu-system-arm …")]`, so it
//! shows as ignored with its reason where the tool is missing, and runs
//! (and fails if it is still missing) under CI.

pub mod csvfile;
pub mod netns;
pub mod procs;
pub mod testfiles;
pub mod tools;

use std::path::PathBuf;
use std::process::{Command, Output};
use std::sync::OnceLock;

/// Path of the `halfcar` binary, built (or confirmed up to date) once per
/// test process with the same profile as the tests. Cargo does not build
/// another package's binaries for a package's integration tests, so we ask it here.
pub fn halfcar_bin() -> PathBuf {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let exe = std::env::current_exe().expect("test executable path");
        // target/<profile>/deps/<test> → target/<profile>
        let profile_dir = exe
            .parent()
            .and_then(|d| d.parent())
            .expect("target dir")
            .to_path_buf();
        let release = profile_dir.file_name().is_some_and(|n| n == "release");
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        // `--workspace --bins --examples` resolves features with the dev-dependencies,
        // like `cargo test --workspace`, so after that command this is a no-op; a plain
        // `-p halfcar` build would rebuild the host with other features.
        cmd.args(["build", "--quiet", "--workspace", "--bins", "--examples"]);
        if release {
            cmd.arg("--release");
        }
        let status = cmd
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .status()
            .expect("run cargo build");
        assert!(status.success(), "building the halfcar binary failed");
        profile_dir.join(format!("halfcar{}", std::env::consts::EXE_SUFFIX))
    })
    .clone()
}

/// A fresh temporary folder, unique per call.
pub fn temp_dir(tag: &str) -> PathBuf {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir()
        .join("halfcar-tests")
        .join(format!("{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

/// Run the `halfcar` binary with `args`.
pub fn halfcar(args: &[&str]) -> Output {
    Command::new(halfcar_bin())
        .args(args)
        .output()
        .expect("run halfcar")
}

/// Run `halfcar` with `args`; it must succeed and print JSON on stdout.
pub fn halfcar_json(args: &[&str]) -> serde_json::Value {
    let out = halfcar(args);
    assert!(
        out.status.success(),
        "halfcar {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}
