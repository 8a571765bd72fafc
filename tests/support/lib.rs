//! Helpers shared by the integration tests in `tests/`.

use std::path::PathBuf;

/// Path of the `halfcar` binary built for these tests.
pub fn halfcar_bin() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>/halfcar
    let dir = exe.parent().and_then(|d| d.parent()).expect("target dir");
    dir.join(format!("halfcar{}", std::env::consts::EXE_SUFFIX))
}

/// A fresh temporary folder under the target dir, unique per call.
pub fn temp_dir(tag: &str) -> PathBuf {
    let base = std::env::temp_dir().join("halfcar-tests");
    let n = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let dir = base.join(format!("{tag}-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("create temp dir");
    dir
}
