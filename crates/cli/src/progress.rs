//! Progress over runs: a bar on a terminal, one plain line per finished batch otherwise.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;

/// Progress of one batch of runs (one method on one scenario under one protocol).
pub struct RunProgress {
    bar: Option<ProgressBar>,
    label: String,
}

impl RunProgress {
    /// Starts a batch of `runs` runs named `label`; draws a bar only when stderr is a terminal.
    pub fn start(label: &str, runs: usize) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(runs as u64);
            let style =
                ProgressStyle::with_template("{msg:32} {bar:40} {pos}/{len} runs {elapsed}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar.set_message(label.to_string());
            bar
        });
        Self {
            bar,
            label: label.to_string(),
        }
    }

    /// Counts one finished run (callable from worker threads).
    pub fn tick(&self) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
    }

    /// Ends the batch, printing `summary` on its own line.
    pub fn finish(self, summary: &str) {
        match self.bar {
            Some(bar) => bar.finish_with_message(format!("{} {summary}", self.label)),
            None => eprintln!("{}: {summary}", self.label),
        }
    }
}
