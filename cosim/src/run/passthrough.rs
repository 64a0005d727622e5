//! `cosim reference` and `cosim best`: the guidance binary's own subcommands, run with the
//! same flags.

use std::ffi::OsString;

use std::path::PathBuf;
use std::process::ExitStatus;

use super::binaries::{BinaryError, sibling};
use super::supervise::describe_status;
use crate::cli::{BestCmd, ReferenceCmd};

/// Why `guidance` gave no exit status of its own (exit status 1).
#[derive(Debug, thiserror::Error)]
pub enum PassthroughError {
    /// The binary is not there.
    #[error(transparent)]
    Binary(#[from] BinaryError),
    /// It could not be started.
    #[error("cannot start {}: {source}", path.display())]
    Start {
        /// The binary.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// It ended without an exit code (a signal).
    #[error("guidance {}", describe_status(*.0))]
    Killed(ExitStatus),
}

/// `cosim reference`: `guidance reference` with the same flags.
pub fn reference(cmd: &ReferenceCmd) -> Result<u8, PassthroughError> {
    let mut args: Vec<OsString> = vec!["reference".into()];
    push_path(&mut args, "--scenario", &cmd.scenario);
    push_path(&mut args, "--out", &cmd.out);
    guidance_subcommand(&args)
}

/// `cosim best`: `guidance best` with the same flags.
pub fn best(cmd: &BestCmd) -> Result<u8, PassthroughError> {
    let mut args: Vec<OsString> = vec!["best".into()];
    push_path(&mut args, "--flight", &cmd.flight);
    push_path(&mut args, "--scenario", &cmd.scenario);
    if cmd.from_fault {
        args.push("--from-fault".into());
    }
    push_path(&mut args, "--out", &cmd.out);
    guidance_subcommand(&args)
}

/// Passes a path flag on as it was given: `flag PATH` when it was, nothing when it was not.
fn push_path(args: &mut Vec<OsString>, flag: &str, path: &Option<PathBuf>) {
    if let Some(p) = path {
        args.extend([flag.into(), p.into()]);
    }
}

/// Runs the `guidance` binary next to this one with `args` (its output straight to the
/// terminal) and exits with its status.
fn guidance_subcommand(args: &[OsString]) -> Result<u8, PassthroughError> {
    let guidance = sibling("guidance")?;
    let status = std::process::Command::new(&guidance)
        .args(args)
        .status()
        .map_err(|source| PassthroughError::Start {
            path: guidance,
            source,
        })?;
    match status.code() {
        Some(code) => Ok(u8::try_from(code).unwrap_or(1)),
        None => Err(PassthroughError::Killed(status)),
    }
}
