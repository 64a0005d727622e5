//! The one error type of `cosim`'s commands, and the exit status of each (README "Failure
//! behaviour"): the binary prints the error on one line per cause and exits with
//! [`Error::exit_code`].

use crate::batch::BatchError;
use crate::campaign::CampaignError;
use crate::run::RunError;
use crate::run::passthrough::PassthroughError;

/// Why a `cosim` command did not do its work.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// `cosim run` did not fly.
    #[error(transparent)]
    Run(#[from] RunError),
    /// A campaign, its shard, flight or merge did not complete.
    #[error(transparent)]
    Campaign(#[from] CampaignError),
    /// `cosim table` or `cosim compare` stopped before its closing line.
    #[error(transparent)]
    Batch(#[from] BatchError),
    /// `cosim reference` or `cosim best` could not run the guidance's subcommand.
    #[error(transparent)]
    Passthrough(#[from] PassthroughError),
}

impl Error {
    /// The exit status for this error.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Run(e) => e.code(),
            Error::Campaign(e) => e.code(),
            Error::Batch(e) => e.code(),
            Error::Passthrough(_) => 1,
        }
    }
}
