//! The one progress bar of the long commands: drawn on stderr when it is a terminal, so
//! that stdout stays the command's output (a summary or one JSON object).

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

pub struct Progress {
    bar: ProgressBar,
}

impl Progress {
    /// A bar labelled `label` (hidden when stderr is not a terminal).
    pub fn new(label: &str) -> Progress {
        if !std::io::stderr().is_terminal() {
            return Progress {
                bar: ProgressBar::hidden(),
            };
        }
        let bar = ProgressBar::new(1);
        bar.set_style(
            ProgressStyle::with_template("{msg:>9} [{bar:40}] {percent:>3}% {elapsed}/{duration}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_message(label.to_string());
        Progress { bar }
    }

    /// `done` of `total` (samples, frames: whatever the command counts).
    pub fn tick(&self, done: u64, total: u64) {
        self.bar.set_length(total.max(1));
        self.bar.set_position(done);
    }

    /// A new label, for a command of several stages (the demo: simulate, then replay).
    pub fn stage(&self, label: &str) {
        self.bar.set_message(label.to_string());
    }

    /// Runs `f` (which prints) with the bar out of the way.
    pub fn suspend(&self, f: impl FnOnce()) {
        self.bar.suspend(f)
    }

    /// Clears the bar before the command prints.
    pub fn finish(&self) {
        if !self.bar.is_finished() {
            self.bar.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    /// An error mid-run leaves no half-drawn bar above its message.
    fn drop(&mut self) {
        self.finish();
    }
}
