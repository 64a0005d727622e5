//! Many flights at once: one work queue that `cosim table`, `compare` and `campaign` fly
//! through, the records each flight leaves and their judgement, the progress display, and
//! the campaign worker.

pub mod progress;
pub mod queue;
pub mod worker;
