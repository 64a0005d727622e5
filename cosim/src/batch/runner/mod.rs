//! The runners of a batch: a [`FlightRunner`] flies one [`FlightSpec`] into its run folder
//! and says how it ended ([`FlightRun`]). Three of them:
//!
//! - [`child::ChildRunner`]: each flight a real `cosim run` child process (its stdout and
//!   stderr into files of its folder, its run id in a file, a watchdog, stopped on
//!   SIGINT/SIGTERM): `cosim table` and `cosim compare`;
//! - [`launch::LaunchRunner`]: the three processes launched in this process exactly as
//!   `cosim run` does (`crate::run::fly_plan`): `cosim campaign --launch-each`;
//! - [`pooled::WorkerRunner`]: one persistent plant, guidance and monitor flying flights back
//!   to back ([`crate::batch::worker`]): `cosim campaign --engine processes`;
//! - [`memory::MemoryRunner`]: a lockstep flight flown in this thread with no IPC and no
//!   files ([`crate::batch::memory`]), and on a worker too when its folder is wanted:
//!   `cosim campaign` (`--engine memory`, the default for lockstep built-in modes).

pub mod child;
pub mod launch;
pub mod memory;
pub mod pooled;

use std::path::PathBuf;
use std::process::ExitStatus;
use std::sync::Arc;
use std::time::Duration;

use crate::batch::error::ExeError;
use crate::batch::spec::FlightSpec;
use crate::batch::worker::WorkerError;
use crate::run::signals;
use crate::run::supervise::describe_status;

pub use child::{
    CHILD_TIMEOUT_S, ChildRunner, RUN_ID_FILE, STDERR_FILE, STDOUT_FILE, child_factory,
};
pub use launch::LaunchRunner;
pub use memory::{MemoryFlight, MemoryFlightError, MemoryOutcome, MemoryRunner};
pub use pooled::WorkerRunner;

/// The peer timeout of a campaign's processes, s (`cosim run --timeout-s`): generous, since
/// a campaign loads every core.
pub const CAMPAIGN_TIMEOUT_S: f64 = 20.0;

/// Something that flies flights, one at a time (a batch runs one runner per job).
pub trait FlightRunner {
    /// Flies `spec`, the `index`-th flight of its batch (0-based).
    fn fly(&mut self, index: usize, spec: &FlightSpec) -> FlightRun;
}

/// Makes the runner of job `slot` (0-based) of a batch.
pub type RunnerFactory<'a> =
    dyn Fn(usize) -> Result<Box<dyn FlightRunner + Send>, RunnerError> + Sync + 'a;

/// How one flight ended.
#[derive(Debug, Clone)]
pub struct FlightRun {
    /// Its run folder.
    pub dir: PathBuf,
    /// Its run id.
    pub run_id: String,
    /// `Ok(0)`: success; `Ok(code)`: the status `cosim run` exited (or would have exited)
    /// with; `Err`: the flight could not be set up or started, was killed by a signal or
    /// stopped by the watchdog.
    pub exit: Result<i32, FlightError>,
    /// Wall time of the flight, s.
    pub wall_s: f64,
    /// The memory engine's flight ([`MemoryRunner`]); `None` from the other runners. With
    /// it, `exit` and `dir` are those of the worker's flight of the same spec when the
    /// folder was flown too, else `Ok(0)` and a folder that was never made.
    pub memory: Option<MemoryOutcome>,
}

/// Why a flight has no exit status of its own.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FlightError {
    /// Its folder or its output files could not be made.
    #[error("cannot prepare {}: {source}", dir.display())]
    Prepare {
        /// The case folder.
        dir: PathBuf,
        /// Why.
        source: Arc<std::io::Error>,
    },
    /// The executable could not be started.
    #[error("cannot start {}: {source}", exe.display())]
    Start {
        /// The executable.
        exe: PathBuf,
        /// Why.
        source: Arc<std::io::Error>,
    },
    /// Its status could not be read.
    #[error("cannot wait for cosim run: {0}")]
    Wait(Arc<std::io::Error>),
    /// It ended without an exit code (a signal).
    #[error("{}", describe_status(*.0))]
    Killed(ExitStatus),
    /// It was stopped because this process got a signal.
    #[error("stopped: cosim got {}", signals::name(*.0))]
    Interrupted(i32),
    /// It ran longer than its watchdog.
    #[error("stopped by the watchdog after {:.0} s", .0.as_secs_f64())]
    Watchdog(Duration),
    /// Its run id is not a valid one.
    #[error("run id {0}")]
    RunId(Arc<shared_types::service::RunIdError>),
    /// The persistent worker could not be started or refused the flight.
    #[error("the worker's flight: {0}")]
    Worker(Arc<WorkerError>),
    /// The worker flies the built-in guidance only.
    #[error("a campaign worker cannot fly a brought guidance program (--guidance-exec)")]
    GuidanceExecOnWorker,
}

/// Why a runner cannot be made (nothing was flown).
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// The `cosim` executable cannot be located.
    #[error(transparent)]
    Exe(#[from] ExeError),
    /// The process binaries are missing (one line naming them).
    #[error("{0}")]
    Binaries(String),
    /// The run id made for the runner is not valid.
    #[error("run id {0}")]
    RunId(#[from] shared_types::service::RunIdError),
    /// The worker's options cannot be made.
    #[error(transparent)]
    Worker(#[from] WorkerError),
}

/// What a flight that did not succeed did, with the last lines of its stderr.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{what}{}", tail_suffix(tail))]
pub struct FlightFailure {
    /// How the flight ended.
    pub what: FlightEnd,
    /// The last two non-empty lines of its stderr.
    pub tail: Vec<String>,
}

/// How a flight that did not succeed ended.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FlightEnd {
    /// `cosim run` exited with this non-zero status.
    #[error("cosim run exited with status {0}")]
    Exited(i32),
    /// It has no exit status.
    #[error(transparent)]
    Child(FlightError),
}

/// `: line | line`, or nothing for no lines.
fn tail_suffix(tail: &[String]) -> String {
    if tail.is_empty() {
        String::new()
    } else {
        format!(": {}", tail.join(" | "))
    }
}

impl FlightRun {
    /// `None` when the flight exited 0, else what happened (with the tail of its stderr
    /// file, when the runner wrote one).
    pub fn failure(&self) -> Option<FlightFailure> {
        let what = match &self.exit {
            Ok(0) => return None,
            Ok(c) => FlightEnd::Exited(*c),
            Err(e) => FlightEnd::Child(e.clone()),
        };
        // A missing stderr file only loses the tail, not the failure.
        let text = std::fs::read_to_string(self.dir.join(STDERR_FILE)).unwrap_or_default();
        let last: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
        let start = last.len().saturating_sub(2);
        let tail = last[start..].iter().map(|l| l.to_string()).collect();
        Some(FlightFailure { what, tail })
    }

    /// The status `cosim run` would exit with: the code, or 1 (the launcher could not run
    /// the flight) when there is none.
    pub fn code(&self) -> u8 {
        match &self.exit {
            Ok(c) => u8::try_from(*c).unwrap_or(1),
            Err(_) => 1,
        }
    }
}

/// The missing binaries on one line.
fn join_errors(errors: &[crate::run::binaries::BinaryError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
