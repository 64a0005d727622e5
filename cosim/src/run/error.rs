//! Why `cosim run` did not fly: each reason with its exit status (README "Failure
//! behaviour": 2 for bad input, nothing started or written; 1 when the flight cannot be
//! flown at all).

use std::path::PathBuf;

use crate::cli::UsageError;
use crate::exit::USAGE;

use super::binaries::BinaryError;
use super::outdir::OutDirError;

/// The errors one per line, each after the first with the `cosim: ` prefix main gives the
/// first.
fn lines(errors: &[BinaryError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("\ncosim: ")
}
use super::owner::ForeignRunId;

/// A `cosim run` that was not flown.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A bad flag or scenario.
    #[error(transparent)]
    Usage(#[from] UsageError),
    /// One line per missing process binary.
    #[error("{}", lines(.0))]
    MissingBinaries(Vec<BinaryError>),
    /// The scenario's reference cannot be computed (the guidance's own line, which names the
    /// scenario keys).
    #[error("{0}")]
    Reference(String),
    /// `guidance reference` could not be run to check the scenario.
    #[error("{0}")]
    ReferenceCheck(String),
    /// Another user owns the run id's shared memory.
    #[error(transparent)]
    ForeignRunId(#[from] ForeignRunId),
    /// Live processes still use the run id.
    #[error("--run-id: run {run} is in use by {alive} live process(es); pick another id")]
    RunIdLive {
        /// The run id.
        run: String,
        /// Live processes of that run.
        alive: usize,
    },
    /// The run folder cannot be used.
    #[error(transparent)]
    OutDir(#[from] OutDirError),
    /// A file of the run folder cannot be written or removed before the start.
    #[error("--out: cannot {action} {}: {source}", path.display())]
    RunFile {
        /// `write` or `remove`.
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The brought guidance's `reference.json` cannot be prepared.
    #[error("--guidance-exec: {0}")]
    GuidanceExec(#[from] super::guidance_exec::GuidanceExecError),
}

impl RunError {
    /// The exit status of `cosim run` for this error.
    pub fn code(&self) -> u8 {
        match self {
            RunError::MissingBinaries(_)
            | RunError::ReferenceCheck(_)
            | RunError::GuidanceExec(_) => 1,
            RunError::Usage(_)
            | RunError::Reference(_)
            | RunError::ForeignRunId(_)
            | RunError::RunIdLive { .. }
            | RunError::OutDir(_)
            | RunError::RunFile { .. } => USAGE,
        }
    }
}
