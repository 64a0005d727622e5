//! Why `cosim campaign slurm` or `cosim campaign k8s` did not write (or submit) its
//! scripts, with the exit status of each reason.

use std::path::PathBuf;
use std::process::ExitStatus;

use crate::campaign::spec::SpecError;
use crate::exit::USAGE;
use crate::run::outdir::OutDirError;
use crate::run::supervise::describe_status;

use super::slurm::{SUBMIT_SCRIPT, ScriptError};

/// A cluster command that stopped before its closing line.
#[derive(Debug, thiserror::Error)]
pub enum ClusterError {
    /// The spec is not a campaign spec.
    #[error(transparent)]
    Spec(#[from] SpecError),
    /// The spec file cannot be read.
    #[error("SPEC: cannot read {}: {source}", path.display())]
    SpecRead {
        /// The spec file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The spec's path cannot be made absolute.
    #[error("SPEC: {}: {source}", path.display())]
    SpecPath {
        /// The spec file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// `--cosim-bin` cannot be made absolute.
    #[error("--cosim-bin: {0}")]
    CosimBin(#[source] std::io::Error),
    /// The `cosim` executable cannot be located.
    #[error("cannot locate the cosim executable: {0}")]
    Exe(#[source] std::io::Error),
    /// `--out` cannot be made absolute.
    #[error("--out: {0}")]
    OutPath(#[source] std::io::Error),
    /// A flag the scripts cannot carry.
    #[error(transparent)]
    Script(#[from] ScriptError),
    /// An engine that cannot fly the spec (`memory` with a real-time clock or the mode
    /// `brought`).
    #[error("{0}")]
    Engine(String),
    /// The output folder cannot be used.
    #[error(transparent)]
    OutDir(#[from] OutDirError),
    /// The scripts or their folders cannot be written.
    #[error("--out: cannot write into {}: {source}", out.display())]
    WriteInto {
        /// The campaign folder.
        out: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// `--submit` without `sbatch` on PATH.
    #[error(
        "--submit: sbatch is not on PATH (is this a Slurm login node?); nothing is written. Without --submit the scripts are written for a submission elsewhere (bash DIR/slurm/{script})",
        script = SUBMIT_SCRIPT
    )]
    NoSbatch,
    /// The jobs could not be submitted.
    #[error(transparent)]
    Submit(#[from] SubmitError),
    /// The manifest cannot be written on stdout.
    #[error("cannot write the manifest: {0}")]
    Manifest(#[source] std::io::Error),
}

impl ClusterError {
    /// The exit status: 2 for bad input (nothing written), 1 when the submission or the
    /// output failed.
    pub fn code(&self) -> u8 {
        match self {
            ClusterError::NoSbatch | ClusterError::Submit(_) | ClusterError::Manifest(_) => 1,
            _ => USAGE,
        }
    }
}

/// The array or the merge job could not be submitted.
#[derive(Debug, thiserror::Error)]
pub enum SubmitError {
    /// The array job.
    #[error(transparent)]
    Array(SbatchError),
    /// The merge job, after the array was submitted.
    #[error("{source}; the array job {array} is submitted without its merge (scancel {array})")]
    Merge {
        /// The array's job id.
        array: u64,
        /// Why.
        source: SbatchError,
    },
}

/// One `sbatch --parsable` that gave no job id.
#[derive(Debug, thiserror::Error)]
pub enum SbatchError {
    /// It could not be run.
    #[error("cannot run {}: {source}", sbatch.display())]
    Run {
        /// The `sbatch` found on PATH.
        sbatch: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// It refused the script.
    #[error(
        "sbatch refused {} ({}): {}",
        script.display(),
        describe_status(*status),
        shared_types::cli::one_line(stderr.trim())
    )]
    Refused {
        /// The script.
        script: PathBuf,
        /// Its exit status.
        status: ExitStatus,
        /// Its stderr.
        stderr: String,
    },
    /// Its output is not a job id.
    #[error(transparent)]
    JobId(ScriptError),
}
