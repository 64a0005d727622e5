//! The monitor: observes a run's four message streams and turns them into HDR latency
//! histograms, counters, terminal errors, `summary.json`, `.hgrm` percentile files, an
//! interval log and a console report.
//!
//! The library is pure (no iceoryx2, no clock, no I/O) and testable without IPC: feed
//! messages to a [`Recorder`], build a [`Summary`], print [`report_text`]. The `process`
//! feature (default) adds the process around it: the live loop over iceoryx2 ([`live`]), the
//! files it writes ([`output`]: `write_outputs`).

pub mod hist;
#[cfg(feature = "process")]
pub mod live;
#[cfg(feature = "process")]
pub mod output;
pub mod recorder;
pub mod summary;

pub use hist::{HISTOGRAM_NAMES, Histograms, LatencyStats, percentile_distribution};
#[cfg(feature = "process")]
pub use output::{OutputError, write_outputs};
pub use recorder::{Counters, Recorder};
pub use summary::{Peers, RunInfo, Summary, Terminal, report_text};
