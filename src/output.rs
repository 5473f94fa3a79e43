//! Output files that appear only when complete: written under `NAME.partial`, renamed
//! on [`Staged::commit`], removed if dropped uncommitted. This is the one place that
//! stages: the writers (PLY, LAS, MCAP, JSON, PNG) write the path they are given, the
//! commands hand them [`Staged::staging`].
//!
//! Every staging file (and every [`TempDir`]) is listed in a process-wide registry, so it
//! is removed on every way out: an error or a panic drops it (unwinding), and SIGINT or
//! SIGTERM — for the commands that do not finish their work on a signal themselves —
//! reach [`remove_staged_on_signals`]'s thread, which removes whatever is listed and
//! exits with 128 + the signal's number. Only SIGKILL leaves a `.partial` file.

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use anyhow::Context;

/// What is being written under a temporary name right now.
static STAGING: Mutex<Vec<Temporary>> = Mutex::new(Vec::new());

#[derive(Debug, Clone, PartialEq, Eq)]
enum Temporary {
    File(PathBuf),
    Dir(PathBuf),
}

impl Temporary {
    fn remove(&self) {
        let _ = match self {
            Self::File(path) => std::fs::remove_file(path),
            Self::Dir(path) => std::fs::remove_dir_all(path),
        };
    }
}

fn registry() -> MutexGuard<'static, Vec<Temporary>> {
    // A panic while the lock was held leaves the list intact: keep using it.
    STAGING
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn register(entry: Temporary) {
    registry().push(entry);
}

fn unregister(entry: &Temporary) {
    let mut list = registry();
    if let Some(at) = list.iter().rposition(|e| e == entry) {
        list.swap_remove(at);
    }
}

/// A file being written under a temporary name.
#[derive(Debug)]
pub struct Staged {
    target: PathBuf,
    staging: PathBuf,
    committed: bool,
}

impl Staged {
    /// Stages `target` (removes any stale staging file).
    pub fn new(target: PathBuf) -> Self {
        let mut name = target
            .file_name()
            .map(|n| n.to_os_string())
            .unwrap_or_default();
        name.push(".partial");
        let staging = target.with_file_name(name);
        // Listed before anything is written, so a signal from here on removes it.
        register(Temporary::File(staging.clone()));
        let _ = std::fs::remove_file(&staging);
        Self {
            target,
            staging,
            committed: false,
        }
    }

    /// Where to write.
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// Renames the staging file to its target.
    pub fn commit(mut self) -> anyhow::Result<PathBuf> {
        std::fs::rename(&self.staging, &self.target).with_context(|| {
            format!(
                "{}: cannot rename to {}",
                self.staging.display(),
                self.target.display()
            )
        })?;
        self.committed = true;
        unregister(&Temporary::File(self.staging.clone()));
        Ok(self.target.clone())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let entry = Temporary::File(self.staging.clone());
            entry.remove();
            unregister(&entry);
        }
    }
}

/// Writes `contents` to `path` through a [`Staged`] file: the file appears complete or
/// not at all.
pub fn write_file(path: &Path, contents: impl AsRef<[u8]>) -> anyhow::Result<()> {
    let staged = Staged::new(path.to_owned());
    std::fs::write(staged.staging(), contents)
        .with_context(|| format!("{}: cannot write", staged.staging().display()))?;
    staged.commit()?;
    Ok(())
}

/// A temporary directory (`tempfile`'s, removed when dropped) that a signal removes too.
#[derive(Debug)]
pub struct TempDir {
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
}

impl TempDir {
    /// Creates a directory named `prefix` and a random suffix in `parent`, listed for
    /// removal on a signal. The registry is held while it is created and listed, so a
    /// signal in between (whose thread takes the registry first) still removes it.
    pub fn create_in(parent: &Path, prefix: &str) -> anyhow::Result<Self> {
        let mut list = registry();
        let dir = tempfile::Builder::new()
            .prefix(prefix)
            .tempdir_in(parent)
            .with_context(|| format!("{}: cannot create a directory", parent.display()))?;
        let path = dir.path().to_owned();
        list.push(Temporary::Dir(path.clone()));
        Ok(Self {
            dir: Some(dir),
            path,
        })
    }

    /// The directory.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        drop(self.dir.take());
        unregister(&Temporary::Dir(self.path.clone()));
    }
}

/// On SIGINT or SIGTERM: removes every staging file and temporary directory listed,
/// then exits with 128 + the signal's number (130, 143), as a shell reports a process
/// killed by it. For the commands that do not handle the signals themselves (`record`,
/// `live` and `emulate` finish their recordings on SIGINT instead).
pub fn remove_staged_on_signals() -> anyhow::Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGINT, SIGTERM])
        .context("cannot install the SIGINT/SIGTERM handler")?;
    std::thread::Builder::new()
        .name("signals".to_owned())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                // Held until the exit: nothing new is listed (and then written) after.
                let list = registry();
                for entry in list.iter() {
                    entry.remove();
                }
                std::process::exit(128 + signal);
            }
        })
        .context("cannot start the signal thread")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    fn listed(path: &Path) -> bool {
        registry()
            .iter()
            .any(|e| matches!(e, Temporary::File(p) if p == path))
    }

    #[test]
    fn a_committed_file_appears_and_is_no_longer_listed() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("a.json");
        let staged = Staged::new(target.clone());
        let staging = staged.staging().to_owned();
        assert!(listed(&staging));
        std::fs::write(&staging, "{}").unwrap();
        assert!(!target.exists());
        staged.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "{}");
        assert!(!staging.exists());
        assert!(!listed(&staging));
    }

    #[test]
    fn a_panic_removes_the_staging_file_and_leaves_the_old_target() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("cloud.ply");
        std::fs::write(&target, "older").unwrap();
        let staging = dir.path().join("cloud.ply.partial");
        let result = std::panic::catch_unwind(|| {
            let staged = Staged::new(target.clone());
            std::fs::write(staged.staging(), "half").unwrap();
            assert!(staging.exists());
            panic!("halfway");
        });
        assert!(result.is_err());
        assert!(!staging.exists());
        assert!(!listed(&staging));
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "older");
    }

    #[test]
    fn a_failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("missing/report.json");
        let err = write_file(&target, "{}").unwrap_err();
        assert!(format!("{err:#}").contains("report.json.partial: cannot write"));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn a_temporary_directory_is_listed_until_dropped() {
        let parent = tempfile::tempdir().unwrap();
        let dir = TempDir::create_in(parent.path(), ".run-").unwrap();
        let path = dir.path().to_owned();
        assert!(path.starts_with(parent.path()) && path.is_dir());
        assert!(registry().contains(&Temporary::Dir(path.clone())));
        drop(dir);
        assert!(!path.exists());
        assert!(!registry().contains(&Temporary::Dir(path)));
    }
}
