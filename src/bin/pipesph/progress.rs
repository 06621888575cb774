//! Progress of a run on stderr: a bar on a terminal, a log line every few seconds otherwise.

use indicatif::{ProgressBar, ProgressStyle};
use pipesph::run::ProgressSink;
use std::time::{Duration, Instant};

/// Progress on stderr: a bar on a terminal, a log line every few seconds otherwise.
pub struct ProgressReporter {
    bar: Option<ProgressBar>,
    quiet: bool,
    end_s: f64,
    started: Instant,
    last_log: Instant,
    first_step: u64,
    /// Simulated time at the first update: a restarted run starts part-way, and its rate and
    /// ETA count only what this process computes.
    first_time_s: f64,
}

/// Remaining wall time [s] at the rate of this process: `elapsed` seconds took the run from
/// `first_time_s` to `time_s` (simulated), and `end_s − time_s` remain (NaN before progress).
fn eta_s(elapsed: f64, first_time_s: f64, time_s: f64, end_s: f64) -> f64 {
    let done = time_s - first_time_s;
    if done > 0.0 {
        elapsed * (end_s - time_s).max(0.0) / done
    } else {
        f64::NAN
    }
}

/// Interval between plain log lines.
const LOG_INTERVAL: Duration = Duration::from_secs(10);
/// Resolution of the bar (ticks over the whole run).
const BAR_TICKS: u64 = 10_000;

impl ProgressReporter {
    /// A reporter for a run to `end_s`; `terminal` selects the bar.
    pub fn new(terminal: bool, quiet: bool, end_s: f64) -> Self {
        let bar = (terminal && !quiet).then(|| {
            let bar = ProgressBar::new(BAR_TICKS);
            bar.set_style(
                ProgressStyle::with_template("{bar:40} {percent:>3}% {msg} ETA {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar
        });
        let now = Instant::now();
        Self {
            bar,
            quiet,
            end_s,
            started: now,
            last_log: now,
            first_step: 0,
            first_time_s: 0.0,
        }
    }
}

impl ProgressSink for ProgressReporter {
    fn update(&mut self, time_s: f64, step: u64, dt_s: f64) {
        if self.quiet {
            return;
        }
        let first = self.first_step == 0;
        if first {
            self.first_step = step.max(1);
            self.first_time_s = (time_s - dt_s).max(0.0);
        }
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = (step + 1 - self.first_step) as f64 / elapsed.max(1e-9);
        let fraction = (time_s / self.end_s).clamp(0.0, 1.0);
        if let Some(bar) = &self.bar {
            bar.set_position((fraction * BAR_TICKS as f64) as u64);
            if first {
                // The bar's ETA is its position rate: a restart's jump to its start is no rate.
                bar.reset_eta();
            }
            bar.set_message(format!(
                "t = {time_s:.4e} s, step {step}, {rate:.0} steps/s"
            ));
        } else if self.last_log.elapsed() >= LOG_INTERVAL {
            self.last_log = Instant::now();
            let eta = eta_s(elapsed, self.first_time_s, time_s, self.end_s);
            eprintln!(
                "pipesph: t = {time_s:.4e} s ({:.1}%), step {step}, dt = {dt_s:.3e} s, {rate:.0} steps/s, ETA {eta:.0} s",
                100.0 * fraction
            );
        }
    }

    fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::eta_s;

    #[test]
    fn the_eta_counts_only_what_this_process_computed() {
        // A fresh run a quarter of the way after 10 s: 30 s to go.
        assert!((eta_s(10.0, 0.0, 0.25, 1.0) - 30.0).abs() < 1e-12);
        // Restarted at 0.5 s and at 0.75 s after 10 s: 10 s to go, not 10 · 0.25 / 0.75.
        assert!((eta_s(10.0, 0.5, 0.75, 1.0) - 10.0).abs() < 1e-12);
        assert!(eta_s(0.0, 0.5, 0.5, 1.0).is_nan());
        assert_eq!(eta_s(10.0, 0.0, 1.2, 1.0), 0.0);
    }
}
