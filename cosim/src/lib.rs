//! The library half of the `cosim` crate: the SVG plots of a run's output files
//! ([`plot`]), drawn by `cosim run`, `table` and `compare` (the binary, `src/main.rs` and its
//! modules) and kept in the library so that their readers and drawings are testable on their
//! own and reusable by the experiments to come; and the campaign [`worker`], which flies
//! flights back to back on one plant, guidance and monitor.

pub mod plot;
pub mod worker;
