//! Running a sweep's runs: each in a directory of its own, on a pool of threads, stopped
//! cleanly between runs by SIGINT or SIGTERM.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, anyhow, bail};
use rayon::prelude::*;

use crate::progress;

/// Runs `work` on every item on `jobs` threads, each in its own directory `run-<i>`
/// (`i` the run's number, given with the item): under `keep`, else in a temporary directory in
/// `csv_dir` removed run by run and as a whole when the sweep ends or fails. SIGINT or
/// SIGTERM (Ctrl-C, scancel, a batch time limit) stops the sweep between runs, so that
/// the runs' directories are removed and no CSV appears; a second one ends the program
/// at once.
pub fn run_each<T: Sync, R: Send>(
    items: &[(usize, T)],
    keep: Option<&Path>,
    csv_dir: &Path,
    jobs: usize,
    label: impl Fn(&T) -> String + Sync,
    work: impl Fn(&T, &Path) -> anyhow::Result<R> + Sync,
) -> anyhow::Result<Vec<R>> {
    let temporary;
    let root: PathBuf = match keep {
        Some(dir) => {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create directory", dir.display()))?;
            dir.to_owned()
        }
        None => {
            temporary = crate::output::TempDir::create_in(csv_dir, ".scantwin-sweep-")?;
            temporary.path().to_owned()
        }
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .context("cannot start the sweep's threads")?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 1, Arc::clone(&stop))?;
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    progress::hide_step_bars();
    let bar = progress::overall_bar(items.len() as u64, "sweep");
    let results: anyhow::Result<Vec<R>> = pool.install(|| {
        items
            .par_iter()
            .map(|(i, item)| {
                if stop.load(Ordering::Relaxed) {
                    bail!("stopped by a signal before {}", label(item));
                }
                #[allow(clippy::disallowed_methods)] // the run's time for the log
                let started = Instant::now();
                let dir = root.join(format!("run-{i}"));
                let result = work(item, &dir).with_context(|| label(item))?;
                if keep.is_none() {
                    let _ = std::fs::remove_dir_all(&dir);
                }
                tracing::debug!(
                    "{} done in {:.1} s",
                    label(item),
                    started.elapsed().as_secs_f64()
                );
                bar.inc(1);
                Ok(result)
            })
            .collect()
    });
    bar.finish_and_clear();
    results
}

/// The directory an output goes into, which must exist (checked before any work).
pub fn directory_of(path: &Path) -> anyhow::Result<PathBuf> {
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir.to_owned(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(anyhow!(
            "{}: directory {} does not exist",
            path.display(),
            dir.display()
        ));
    }
    Ok(dir)
}
