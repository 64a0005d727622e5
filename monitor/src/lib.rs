//! The monitor: observes a run's four message streams and turns them into HDR latency
//! histograms, counters, terminal errors, `summary.json`, `.hgrm` percentile files, an
//! interval log and a console report.
//!
//! Everything but [`live`] is pure and testable without IPC: feed messages to a
//! [`Recorder`], build a [`Summary`], write it with [`write_outputs`], print
//! [`report_text`].

pub mod hist;
pub mod live;
pub mod output;
pub mod recorder;
pub mod summary;

pub use hist::{HISTOGRAM_NAMES, Histograms, LatencyStats, percentile_distribution};
pub use output::{OutputError, write_outputs};
pub use recorder::{Counters, Recorder};
pub use summary::{Peers, RunInfo, Summary, Terminal, report_text};
