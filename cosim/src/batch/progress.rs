//! Progress of long work on stderr: an `indicatif` bar or spinner (with rate and ETA) on a
//! terminal, plain lines elsewhere.
//!
//! A log file or a pipe never gets a `\r` redraw: `indicatif` hides itself when stderr is not
//! a terminal, and then these helpers print at most one plain line every [`PLAIN_PERIOD`]
//! (besides the first and the last item done, [`Progress`]; the status, [`Status`]). Used by `cosim run` (the
//! monitor's live status line) and by the batch queue that `cosim table`, `cosim compare`
//! and `cosim campaign` fly through.

use std::borrow::Cow;
use std::io::Write;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// How often a plain (not a terminal) status line is printed at most.
pub const PLAIN_PERIOD: Duration = Duration::from_secs(5);
/// How often a terminal bar or spinner is redrawn by itself (elapsed time, spinner).
const TICK: Duration = Duration::from_millis(200);
/// The bar of a counted piece of work.
const BAR_TEMPLATE: &str =
    "{prefix} [{bar:20}] {pos}/{len} {msg:22} {elapsed:>4} ({per_sec}, ETA {eta})";
/// The spinner of a live status.
const SPINNER_TEMPLATE: &str = "{spinner} {msg} [{elapsed}]";

fn style(template: &str) -> ProgressStyle {
    // The templates are constants of this module; a bad one is a programming error the unit
    // tests catch, and the default style is a harmless fallback.
    ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar())
}

/// Writes one line on stderr (errors ignored: progress is best effort).
fn plain_line(line: &str) {
    let mut e = std::io::stderr().lock();
    let _ = writeln!(e, "{line}");
    let _ = e.flush();
}

/// A counted piece of work (a batch's flights): `title [####....] 23/81 label`, with the
/// rate and the ETA; shared by the threads of a batch. Elsewhere than on a terminal, a plain
/// line for the first item done, then at most one every [`PLAIN_PERIOD`], and one for the
/// last.
#[derive(Debug)]
pub struct Progress {
    bar: ProgressBar,
    title: String,
    total: usize,
    start: Instant,
    plain: Mutex<PlainCount>,
}

/// What the plain lines have counted.
#[derive(Debug, Default)]
struct PlainCount {
    done: usize,
    /// When the last plain line was printed.
    printed: Option<Instant>,
}

impl Progress {
    /// A bar for `total` items, shown at once on a terminal.
    pub fn new(title: &str, total: usize) -> Progress {
        let bar = ProgressBar::new(total as u64);
        bar.set_style(style(BAR_TEMPLATE).progress_chars("#>."));
        bar.set_prefix(title.to_string());
        if !bar.is_hidden() {
            bar.enable_steady_tick(TICK);
        }
        Progress {
            bar,
            title: title.to_string(),
            total,
            start: Instant::now(),
            plain: Mutex::new(PlainCount::default()),
        }
    }

    /// Item `label` was started (shown on a terminal only: a log gets the ends).
    pub fn started(&self, label: &str) {
        self.bar.set_message(label.to_string());
    }

    /// Item `label` is done.
    pub fn finished(&self, label: &str) {
        self.bar.set_message(label.to_string());
        self.bar.inc(1);
        let mut p = self.plain.lock().unwrap_or_else(PoisonError::into_inner);
        p.done += 1;
        if !self.bar.is_hidden() {
            return;
        }
        let due = p.printed.is_none_or(|t| t.elapsed() >= PLAIN_PERIOD) || p.done >= self.total;
        if due {
            p.printed = Some(Instant::now());
            plain_line(&self.plain(p.done, label));
        }
    }

    /// The plain line once `done` items are done, `label` the last: `table: 23/81
    /// kT-0.90/qp done, 12.3 s, 1.87/s, ETA 31 s`.
    fn plain(&self, done: usize, label: &str) -> String {
        let elapsed = self.start.elapsed().as_secs_f64();
        let rate = if elapsed > 0.0 {
            done as f64 / elapsed
        } else {
            0.0
        };
        let eta = if rate > 0.0 {
            let left = self.total.saturating_sub(done) as f64;
            format!(", ETA {:.0} s", left / rate)
        } else {
            String::new()
        };
        format!(
            "{}: {done}/{} {label} done, {elapsed:.1} s, {rate:.2}/s{eta}",
            self.title, self.total
        )
    }

    /// The end: the bar stays on a terminal; a log gets the total time.
    pub fn end(&self) {
        if self.bar.is_hidden() {
            let done = self
                .plain
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .done;
            plain_line(&format!(
                "{}: {done}/{} in {:.1} s",
                self.title,
                self.total,
                self.elapsed_s()
            ));
        } else {
            self.bar.finish();
        }
    }

    /// Wall time since the start, s.
    pub fn elapsed_s(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}

/// A live status line (`cosim run`'s: the monitor's flight status), shared by the threads
/// that relay the children's output so that their lines print above it on a terminal.
#[derive(Debug, Clone, Default)]
pub struct Status {
    inner: Arc<Mutex<StatusInner>>,
}

#[derive(Debug, Default)]
struct StatusInner {
    /// The spinner on a terminal while a status is shown.
    spinner: Option<ProgressBar>,
    /// When the last plain status line was printed (not a terminal).
    printed: Option<Instant>,
}

impl Status {
    fn lock(&self) -> std::sync::MutexGuard<'_, StatusInner> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Shows `line` as the current status: the spinner's message on a terminal; elsewhere a
    /// plain line, at most one every [`PLAIN_PERIOD`]. True when a plain line was printed.
    pub fn update(&self, line: &str) -> bool {
        let mut s = self.lock();
        let spinner = s.spinner.get_or_insert_with(|| {
            let bar = ProgressBar::new_spinner();
            bar.set_style(style(SPINNER_TEMPLATE));
            if !bar.is_hidden() {
                bar.enable_steady_tick(TICK);
            }
            bar
        });
        if !spinner.is_hidden() {
            spinner.set_message(Cow::Owned(line.to_string()));
            return false;
        }
        if s.printed.is_some_and(|t| t.elapsed() < PLAIN_PERIOD) {
            return false;
        }
        s.printed = Some(Instant::now());
        plain_line(line);
        true
    }

    /// Prints an ordinary line (above the spinner on a terminal).
    pub fn println(&self, line: &str) {
        let s = self.lock();
        match &s.spinner {
            Some(bar) if !bar.is_hidden() => bar.println(line),
            _ => plain_line(line),
        }
    }

    /// Ends the status with its last `line`, which stays as a plain line; a later
    /// [`Status::update`] starts a new spinner.
    pub fn finish(&self, line: &str) {
        let mut s = self.lock();
        if let Some(bar) = s.spinner.take() {
            bar.finish_and_clear();
        }
        s.printed = None;
        plain_line(line);
    }

    /// Clears a spinner left on the terminal (the run is over).
    pub fn clear(&self) {
        if let Some(bar) = self.lock().spinner.take() {
            bar.finish_and_clear();
        }
    }
}

/// A piece of a child's output, split at its `\r` and `\n`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment {
    /// A line ended by `\n` (the newline left out).
    Line(String),
    /// A `\r`-redrawn status, replaced by the next one.
    Status(String),
    /// The last status of a series: redrawn with `\r`, then ended with `\n`.
    FinalStatus(String),
}

/// Splits a byte stream into [`Segment`]s, whatever the chunks it comes in.
#[derive(Debug, Default)]
pub struct Segments {
    pending: Vec<u8>,
    /// The pending text came after a `\r`: it is a status.
    after_cr: bool,
}

impl Segments {
    /// The segments that `bytes` completes.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Segment> {
        let mut out = Vec::new();
        for &b in bytes {
            match b {
                b'\r' => {
                    if let Some(text) = self.take() {
                        out.push(if self.after_cr {
                            Segment::Status(text)
                        } else {
                            Segment::Line(text)
                        });
                    }
                    self.after_cr = true;
                }
                b'\n' => {
                    let text = self.take().unwrap_or_default();
                    out.push(if self.after_cr && !text.is_empty() {
                        Segment::FinalStatus(text)
                    } else {
                        Segment::Line(text)
                    });
                    self.after_cr = false;
                }
                _ => self.pending.push(b),
            }
        }
        out
    }

    /// What is left at the end of the stream, as a line.
    pub fn end(&mut self) -> Option<Segment> {
        self.take().map(Segment::Line)
    }

    /// The pending text, trailing blanks cut; `None` when there is none.
    fn take(&mut self) -> Option<String> {
        let text = String::from_utf8_lossy(&self.pending)
            .trim_end()
            .to_string();
        self.pending.clear();
        (!text.is_empty()).then_some(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_redraws_become_segments_whatever_the_chunks() {
        let stream = b"monitor: up\n\rt 1 s  \rt 2 s  \rt 3 s  \ndone\nrest";
        let want = vec![
            Segment::Line("monitor: up".into()),
            Segment::Status("t 1 s".into()),
            Segment::Status("t 2 s".into()),
            Segment::FinalStatus("t 3 s".into()),
            Segment::Line("done".into()),
        ];
        for chunk in [1, 3, 7, stream.len()] {
            let mut s = Segments::default();
            let mut got = Vec::new();
            for c in stream.chunks(chunk) {
                got.extend(s.feed(c));
            }
            assert_eq!(got, want, "chunks of {chunk}");
            assert_eq!(s.end(), Some(Segment::Line("rest".into())));
            assert_eq!(s.end(), None);
        }
    }

    #[test]
    fn an_empty_line_stays_a_line_and_text_before_a_cr_is_a_line() {
        let mut s = Segments::default();
        assert_eq!(
            s.feed(b"\nabc\r\r\n"),
            vec![
                Segment::Line(String::new()),
                Segment::Line("abc".into()),
                Segment::Line(String::new()),
            ]
        );
    }

    #[test]
    fn the_templates_parse() {
        for t in [BAR_TEMPLATE, SPINNER_TEMPLATE] {
            assert!(ProgressStyle::with_template(t).is_ok(), "{t}");
        }
    }

    #[test]
    fn the_plain_line_counts_and_estimates() {
        let mut p = Progress::new("table", 4);
        p.bar = ProgressBar::hidden();
        std::thread::sleep(Duration::from_millis(5));
        let line = p.plain(1, "kT-0.90/qp");
        assert!(line.starts_with("table: 1/4 kT-0.90/qp done, "), "{line}");
        assert!(line.contains("/s, ETA "), "{line}");
        assert!(!line.contains('\r'));
    }
}
