//! Progress bars (indicatif) that `--quiet` turns off.

use indicatif::{ProgressBar, ProgressStyle};

use crate::Global;

/// A bar of `len` units with a message, hidden when quiet or when stderr is not a terminal.
pub fn bar(global: &Global, len: u64, message: &str) -> ProgressBar {
    if global.quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg:32} [{bar:30}] {pos}/{len} s ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(message.to_string());
    bar
}
