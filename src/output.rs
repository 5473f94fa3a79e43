//! Output files that appear only when complete: written under `NAME.partial`, renamed
//! on [`Staged::commit`], removed if dropped uncommitted.

use std::path::{Path, PathBuf};

use anyhow::Context;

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
        Ok(self.target.clone())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.staging);
        }
    }
}
