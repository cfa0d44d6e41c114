//! The one progress bar of the command line.

use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// A progress bar on stderr, drawn only on a terminal and only once a run has taken a second: short runs and
/// pipes stay quiet.
pub struct Progress {
    start: Instant,
    next_draw: Duration,
    total: f64,
    unit: &'static str,
    rate_unit: &'static str,
    /// Decimals of the done/total figures (0 for counts).
    decimals: usize,
    shown: bool,
    terminal: bool,
}

impl Progress {
    /// `unit` names what `total` counts, `rate_unit` the rate of it per wall-clock second; `decimals` of the
    /// counts shown (0 for whole things).
    pub fn new(
        total: f64,
        unit: &'static str,
        rate_unit: &'static str,
        decimals: usize,
    ) -> Progress {
        Progress {
            start: Instant::now(),
            next_draw: Duration::from_secs(1),
            total,
            unit,
            rate_unit,
            decimals,
            shown: false,
            terminal: std::io::stderr().is_terminal(),
        }
    }

    /// `done` of `total` (simulated seconds, or points of a sweep); cheap when nothing is drawn.
    pub fn update(&mut self, done: f64) {
        if !self.terminal {
            return;
        }
        let elapsed = self.start.elapsed();
        if elapsed < self.next_draw {
            return;
        }
        self.next_draw = elapsed + Duration::from_millis(100);
        self.shown = true;
        let share = (done / self.total).clamp(0.0, 1.0);
        let width = 30;
        let filled = (share * width as f64).round() as usize;
        let rate = done / elapsed.as_secs_f64();
        let left = (self.total - done).max(0.0) / rate.max(1e-9);
        eprint!(
            "\r[{}{}] {done:.d$}/{:.d$} {}, {rate:.2}{}, {left:.0} s left ",
            "#".repeat(filled),
            " ".repeat(width - filled),
            self.total,
            self.unit,
            self.rate_unit,
            d = self.decimals
        );
    }

    pub fn finish(&self) {
        if self.shown {
            eprint!("\r{}\r", " ".repeat(80));
        }
    }
}

/// A progress bar over independent jobs finishing in any order on several threads (sweep points, experiment runs):
/// each finished job calls [`JobProgress::done`].
pub struct JobProgress {
    finished: std::sync::atomic::AtomicUsize,
    bar: std::sync::Mutex<Progress>,
}

impl JobProgress {
    /// `unit` names the jobs (`points`, `runs`), `rate_unit` their rate (` points/s`).
    pub fn new(total: usize, unit: &'static str, rate_unit: &'static str) -> JobProgress {
        JobProgress {
            finished: std::sync::atomic::AtomicUsize::new(0),
            bar: std::sync::Mutex::new(Progress::new(total as f64, unit, rate_unit, 0)),
        }
    }

    pub fn done(&self) {
        let n = self
            .finished
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            + 1;
        if let Ok(mut bar) = self.bar.lock() {
            bar.update(n as f64);
        }
    }

    pub fn finish(&self) {
        if let Ok(bar) = self.bar.lock() {
            bar.finish();
        }
    }
}
