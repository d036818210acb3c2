//! The CLI's progress bar: a load's stages and counts
//! ([`crate::volume::progress`]) drawn on stderr with `indicatif` while the
//! load runs, from a thread that looks at them ten times a second. Drawn
//! only when stderr is a terminal (indicatif hides itself otherwise), and
//! only once a load has run for half a second, so quick loads print nothing.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use crate::volume::progress::{self, LoadProgress};

/// How long a load runs before its bar shows.
const SHOW_AFTER: Duration = Duration::from_millis(500);

/// Runs `load` on this thread with a progress bar on stderr.
pub fn with_progress<R>(load: impl FnOnce() -> R) -> R {
    let state = LoadProgress::new();
    let done = Arc::new(AtomicBool::new(false));
    let ticker = {
        let (state, done) = (state.clone(), done.clone());
        std::thread::spawn(move || draw_until(&state, &done))
    };
    let result = progress::run_with(state, load);
    done.store(true, Ordering::Relaxed);
    let _ = ticker.join();
    result
}

fn draw_until(state: &LoadProgress, done: &AtomicBool) {
    let started = Instant::now();
    let mut bar: Option<ProgressBar> = None;
    // A fixed template: it parses.
    let style = ProgressStyle::with_template("{msg:32} [{bar:30}] {percent:>3}% {elapsed}").ok().map(|s| s.progress_chars("=> "));
    while !done.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(100));
        if started.elapsed() < SHOW_AFTER {
            continue;
        }
        let bar = bar.get_or_insert_with(|| {
            let bar = ProgressBar::new(1);
            if let Some(style) = style.clone() {
                bar.set_style(style);
            }
            bar
        });
        let (count, total) = state.counts();
        bar.set_message(state.stage());
        bar.set_length(total.max(1));
        bar.set_position(if total == 0 { 0 } else { count.min(total) });
    }
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
}
