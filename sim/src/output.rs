//! Output folders whose files appear only when the run that writes them is
//! complete.
//!
//! A command writes everything into a hidden staging folder inside the
//! output folder (`.partial-<pid>`); `commit` moves each file into place
//! (a rename on the same file system) and records their names in
//! `.halfcar-outputs`. When a command starts, the files the previous run
//! recorded there are removed, so a failed or killed run never leaves a
//! truncated file that looks whole, nor the previous run's files looking
//! like its own. A killed run leaves only its staging folder, which the next
//! run in the same folder removes.

use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Name of the list of files the last complete run wrote.
const MANIFEST: &str = ".halfcar-outputs";
/// Prefix of staging folders.
const STAGING_PREFIX: &str = ".partial-";

/// An output folder being written.
#[derive(Debug)]
pub struct Staged {
    dir: PathBuf,
    staging: PathBuf,
    committed: bool,
}

impl Staged {
    /// Start writing into `dir` (created if needed): remove what the last
    /// run there wrote and any stale staging folder, and make a new one.
    pub fn begin(dir: &Path) -> Result<Staged> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create output folder {}", dir.display()))?;
        let manifest = dir.join(MANIFEST);
        if let Ok(list) = std::fs::read_to_string(&manifest) {
            for name in list.lines().filter(|n| is_plain_name(n)) {
                let _ = std::fs::remove_file(dir.join(name));
            }
            let _ = std::fs::remove_file(&manifest);
        }
        if let Ok(entries) = std::fs::read_dir(dir) {
            for entry in entries.flatten() {
                let name = entry.file_name();
                let stale = name.to_str().is_some_and(|n| n.starts_with(STAGING_PREFIX));
                if stale {
                    let _ = std::fs::remove_dir_all(entry.path());
                }
            }
        }
        let staging = dir.join(format!("{STAGING_PREFIX}{}", std::process::id()));
        std::fs::create_dir_all(&staging)
            .with_context(|| format!("cannot create {}", staging.display()))?;
        Ok(Staged {
            dir: dir.to_path_buf(),
            staging,
            committed: false,
        })
    }

    /// Where a file called `name` is written while the run goes on.
    pub fn path(&self, name: &str) -> PathBuf {
        self.staging.join(name)
    }

    /// The staging folder itself (for writers that take a folder).
    pub fn staging_dir(&self) -> &Path {
        &self.staging
    }

    /// Where `name` will be once committed.
    pub fn final_path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Move every staged file into the output folder and record their
    /// names. Returns the final paths, sorted.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let mut names: Vec<String> = std::fs::read_dir(&self.staging)
            .with_context(|| format!("cannot read {}", self.staging.display()))?
            .flatten()
            .filter_map(|e| e.file_name().into_string().ok())
            .collect();
        names.sort();
        let mut out = Vec::with_capacity(names.len());
        for name in &names {
            let to = self.dir.join(name);
            std::fs::rename(self.staging.join(name), &to)
                .with_context(|| format!("cannot move the finished {}", to.display()))?;
            out.push(to);
        }
        let manifest = self.dir.join(MANIFEST);
        std::fs::write(&manifest, names.join("\n") + "\n")
            .with_context(|| format!("cannot write {}", manifest.display()))?;
        let _ = std::fs::remove_dir(&self.staging);
        self.committed = true;
        Ok(out)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

/// A file name without folders (what a manifest may list).
fn is_plain_name(name: &str) -> bool {
    !name.is_empty() && !name.contains('/') && name != "." && name != ".."
}

/// Write `contents` to `path` so that it appears only when complete (a
/// temporary file beside it, then a rename).
pub fn write_atomically(path: &Path, contents: &[u8]) -> Result<()> {
    let tmp = temporary_beside(path);
    std::fs::write(&tmp, contents).with_context(|| format!("cannot write {}", path.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// A hidden temporary name in the folder of `path`.
pub fn temporary_beside(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.partial-{}", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("halfcar-output-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn files_appear_on_commit_and_replace_the_last_runs() {
        let dir = temp("commit");
        let run = Staged::begin(&dir).unwrap();
        std::fs::write(run.path("a.csv"), "1").unwrap();
        std::fs::write(run.path("old.png"), "x").unwrap();
        assert!(!dir.join("a.csv").exists(), "visible before commit");
        let files = run.commit().unwrap();
        assert_eq!(files, [dir.join("a.csv"), dir.join("old.png")]);
        // The next run removes the last run's files when it starts...
        let run = Staged::begin(&dir).unwrap();
        assert!(!dir.join("a.csv").exists() && !dir.join("old.png").exists());
        std::fs::write(run.path("a.csv"), "2").unwrap();
        // ...and a failed run (dropped without commit) leaves nothing.
        drop(run);
        let left: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        assert!(left.is_empty(), "{left:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_killed_runs_staging_folder_is_removed_by_the_next() {
        let dir = temp("killed");
        std::fs::create_dir_all(dir.join(".partial-1")).unwrap();
        std::fs::write(dir.join(".partial-1/simulate.csv"), "trunc").unwrap();
        let run = Staged::begin(&dir).unwrap();
        assert!(!dir.join(".partial-1").exists());
        drop(run);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
