//! Work spread over every core (rayon's work-stealing pool, which balances points of very
//! different cost, such as diverging and bounded QRC runs) behind an indicatif progress bar.
//! Results keep the order of the inputs, so the output does not depend on the scheduling.

use indicatif::{ParallelProgressIterator, ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

/// A progress bar on stderr (drawn only when stderr is a terminal and `show` is set).
pub fn progress_bar(len: u64, label: &str, show: bool) -> ProgressBar {
    let target = if show {
        ProgressDrawTarget::stderr()
    } else {
        ProgressDrawTarget::hidden()
    };
    let bar = ProgressBar::with_draw_target(Some(len), target);
    if let Ok(style) = ProgressStyle::with_template("{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} ({eta} left)")
    {
        bar.set_style(style);
    }
    bar.set_prefix(label.to_string());
    bar
}

/// `f` applied to every item on all cores, in input order, with a progress bar.
pub fn par_map<T: Sync, R: Send>(items: &[T], label: &str, show: bool, f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
    let bar = progress_bar(items.len() as u64, label, show);
    let out: Vec<R> = items.par_iter().progress_with(bar.clone()).map(f).collect();
    bar.finish_and_clear();
    out
}
