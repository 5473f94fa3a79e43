//! Progress bars for long work, on stderr (indicatif hides them when stderr is not a
//! terminal, so tests and CI logs stay clean).

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `total` steps.
pub fn bar(total: u64, message: &str) -> ProgressBar {
    styled(total, message, "{msg:>10} [{bar:40}] {pos}/{len} ({eta})")
}

/// A bar over `total` bytes of input.
pub fn bytes_bar(total: u64, message: &str) -> ProgressBar {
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
