//! Many flights at once: one typed flight spec ([`spec`]), one work queue that `cosim table`,
//! `compare` and `campaign` fly through ([`queue`]) with one progress display
//! ([`progress`]), the runners that fly a spec ([`runner`]: a `cosim run` child, an
//! in-process launch, the campaign worker of [`worker`], or a lockstep flight in memory,
//! [`memory`]), the records each flight leaves
//! ([`records`]) and their judgement ([`judge`]), and how the numbers are printed
//! ([`format`]).

pub mod error;
pub mod format;
pub mod judge;
pub mod memory;
pub mod progress;
pub mod pursuit;
pub mod queue;
pub mod records;
pub mod runner;
pub mod spec;
pub mod worker;

pub use error::*;
pub use format::*;
pub use judge::*;
pub use queue::*;
pub use records::*;
pub use runner::{
    FlightEnd, FlightError, FlightFailure, FlightRun, FlightRunner, RUN_ID_FILE, RunnerError,
    RunnerFactory, STDERR_FILE, STDOUT_FILE,
};
pub use spec::{FlightSpec, SpecError};
