//! Why a batch command (`cosim table`, `cosim compare`) did not finish, with its exit status.

use crate::exit::{INTERRUPTED, USAGE};
use crate::experiments::paper::PaperError;
use crate::run::outdir::OutDirError;
use crate::run::signals;

use super::records::WriteError;

/// The `cosim` executable, which the batch runs as its children, cannot be located.
#[derive(Debug, thiserror::Error)]
#[error("cannot locate the cosim executable: {0}")]
pub struct ExeError(#[from] pub std::io::Error);

/// A batch command that stopped before its closing line.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    /// The paper's tables, which give the cases, cannot be read.
    #[error(transparent)]
    Paper(#[from] PaperError),
    /// The output folder cannot be used.
    #[error(transparent)]
    OutDir(#[from] OutDirError),
    /// The children cannot be started.
    #[error(transparent)]
    Exe(#[from] ExeError),
    /// A flight's flags do not make a flight.
    #[error(transparent)]
    Spec(#[from] super::spec::SpecError),
    /// SIGINT/SIGTERM stopped the batch.
    #[error("interrupted by {}: {flown} of {total} {what}", signals::name(*.signal))]
    Interrupted {
        /// The signal.
        signal: i32,
        /// Flights flown.
        flown: usize,
        /// Flights of the batch (or of its part).
        total: usize,
        /// What was flown and what is lost, after the counts.
        what: &'static str,
    },
    /// A JSON output cannot be serialised.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// An output file cannot be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

impl BatchError {
    /// The exit status for this error.
    pub fn code(&self) -> u8 {
        match self {
            BatchError::OutDir(_) => USAGE,
            BatchError::Interrupted { .. } => INTERRUPTED,
            BatchError::Paper(_)
            | BatchError::Exe(_)
            | BatchError::Spec(_)
            | BatchError::Json(_)
            | BatchError::Write(_) => 1,
        }
    }
}
