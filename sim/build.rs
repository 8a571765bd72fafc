//! The git commit of the build, for the metadata of recordings
//! (`recording::GIT_COMMIT`); nothing when git or the checkout is missing.

use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
}

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    if let Some(commit) = git(&["rev-parse", "HEAD"]) {
        println!("cargo::rustc-env=HALFCAR_GIT_COMMIT={commit}");
    }
    // A new commit or checkout moves HEAD's log; rebuild the commit then.
    for path in ["logs/HEAD", "HEAD"] {
        if let Some(p) = git(&["rev-parse", "--git-path", path]) {
            println!("cargo::rerun-if-changed={p}");
        }
    }
}
