//! Progress on the terminal: a bar for stages with a count, a spinner for the rest;
//! hidden when quiet.

use indicatif::{ProgressBar, ProgressStyle};

/// A bar of `len` steps with the stage's name, its elapsed time and an ETA.
pub(crate) fn bar(quiet: bool, len: u64, message: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(len);
    b.set_style(ProgressStyle::with_template("{msg:>12} [{bar:30}] {pos}/{len} {elapsed_precise} ETA {eta}").unwrap_or_else(|_| ProgressStyle::default_bar()));
    b.set_message(message.to_string());
    b
}

/// A spinner with the stage's name and its elapsed time, for stages without a count.
pub(crate) fn spinner(quiet: bool, message: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let s = ProgressBar::new_spinner();
    s.set_style(ProgressStyle::with_template("{spinner} {msg} {elapsed_precise}").unwrap_or_else(|_| ProgressStyle::default_spinner()));
    s.set_message(message.to_string());
    s.enable_steady_tick(std::time::Duration::from_millis(250));
    s
}
