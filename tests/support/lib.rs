//! Helpers shared by the integration tests in `tests/`.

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
        // `-p halfcar-host` build would rebuild the host with other features.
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

/// True when running under CI (`CI` set): tests that need an external tool
/// must fail there instead of skipping.
pub fn in_ci() -> bool {
    std::env::var_os("CI").is_some_and(|v| !v.is_empty() && v != "0" && v != "false")
}

/// Skip (outside CI) or fail (in CI) when `tool` is unavailable.
/// Returns true when the test should go on.
pub fn require_tool(available: bool, tool: &str) -> bool {
    if available {
        return true;
    }
    assert!(
        !in_ci(),
        "{tool} is required in CI but not installed (see .ci/setup.d)"
    );
    eprintln!("SKIPPED: {tool} is not installed");
    false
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
