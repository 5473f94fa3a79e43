//! Progress bars for long work, on stderr (indicatif hides them when stderr is not a
//! terminal, so tests and CI logs stay clean).

use std::sync::atomic::{AtomicBool, Ordering};

use indicatif::{ProgressBar, ProgressStyle};

/// Set by [`hide_step_bars`]: the bars of [`bar`] and [`bytes_bar`] are hidden.
static STEP_BARS_HIDDEN: AtomicBool = AtomicBool::new(false);

/// Hides the bars of every later step ([`bar`], [`bytes_bar`]) in this process: `sweep`
/// runs many steps in parallel, and their bars would overwrite each other and its own
/// ([`overall_bar`]).
pub fn hide_step_bars() {
    STEP_BARS_HIDDEN.store(true, Ordering::Relaxed);
}

/// A bar over `total` steps.
pub fn bar(total: u64, message: &str) -> ProgressBar {
    if STEP_BARS_HIDDEN.load(Ordering::Relaxed) {
        return ProgressBar::hidden();
    }
    styled(total, message, "{msg:>10} [{bar:40}] {pos}/{len} ({eta})")
}

/// A bar over `total` steps that [`hide_step_bars`] does not hide.
pub fn overall_bar(total: u64, message: &str) -> ProgressBar {
    styled(
        total,
        message,
        "{msg:>10} [{bar:40}] {pos}/{len} ({elapsed}, {eta} left)",
    )
}

/// A bar over `total` bytes of input.
pub fn bytes_bar(total: u64, message: &str) -> ProgressBar {
    if STEP_BARS_HIDDEN.load(Ordering::Relaxed) {
        return ProgressBar::hidden();
    }
    styled(
        total,
        message,
        "{msg:>10} [{bar:40}] {bytes}/{total_bytes} ({eta})",
    )
}

fn styled(total: u64, message: &str, template: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    let style = ProgressStyle::with_template(template)
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
    bar.set_style(style);
    bar.set_message(message.to_owned());
    bar
}

/// A spinner with a message the caller keeps current (work of unknown length).
pub fn spinner(message: &str) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    let style = ProgressStyle::with_template("{spinner} {msg}")
        .unwrap_or_else(|_| ProgressStyle::default_spinner());
    bar.set_style(style);
    bar.set_message(message.to_owned());
    bar
}
