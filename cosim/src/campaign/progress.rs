//! A campaign's progress on stderr: an indicatif bar with the rate and the ETA on a terminal;
//! elsewhere (a log file, a Slurm job) one plain line every [`PLAIN_EVERY`].

use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// How often a plain progress line is printed.
pub const PLAIN_EVERY: Duration = Duration::from_secs(10);

/// The progress of `total` flights.
pub struct Progress {
    bar: Option<ProgressBar>,
    title: String,
    total: u64,
    start: Instant,
    plain: Mutex<(u64, Instant)>,
}

impl Progress {
    /// Starts showing progress of `total` flights under `title`.
    pub fn new(title: &str, total: u64) -> Progress {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(total);
            if let Ok(style) = ProgressStyle::with_template(
                "{prefix} [{bar:30}] {pos}/{len} flights  {per_sec}  ETA {eta}  {msg}",
            ) {
                b.set_style(style.progress_chars("#>."));
            }
            b.set_prefix(title.to_string());
            b.enable_steady_tick(Duration::from_millis(200));
            b
        });
        Progress {
            bar,
            title: title.to_string(),
            total,
            start: Instant::now(),
            plain: Mutex::new((0, Instant::now())),
        }
    }

    /// One more flight done (`label` shown beside the bar).
    pub fn done(&self, label: &str) {
        if let Some(b) = &self.bar {
            b.inc(1);
            b.set_message(label.to_string());
            return;
        }
        let mut p = self.plain.lock().unwrap_or_else(|e| e.into_inner());
        p.0 += 1;
        if p.1.elapsed() >= PLAIN_EVERY || p.0 == self.total {
            p.1 = Instant::now();
            eprintln!("{}", self.line(p.0));
        }
    }

    /// `campaign: 120/2000 flights, 3.1 flights/s, ETA 606 s`.
    fn line(&self, done: u64) -> String {
        let t = self.start.elapsed().as_secs_f64();
        let rate = if t > 0.0 { done as f64 / t } else { 0.0 };
        let eta = if rate > 0.0 {
            format!("{:.0} s", (self.total - done) as f64 / rate)
        } else {
            "?".to_string()
        };
        format!(
            "{}: {done}/{} flights, {rate:.2} flights/s, ETA {eta}",
            self.title, self.total
        )
    }

    /// Ends the bar (a last plain line otherwise).
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish();
        }
    }

    /// Elapsed wall time, s.
    pub fn elapsed_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}
