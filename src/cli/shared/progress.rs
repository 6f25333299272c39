//! The progress bar of the long-running commands (`dhole plan`, `dhole
//! compare`), drawn on standard error.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A bar of `total` steps drawn with indicatif's `template`, or a hidden
/// one when `quiet`.
pub(crate) fn progress_bar(quiet: bool, total: u64, template: &str) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}
