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
    if let Some(s) = &cmd.scenario {
        args.extend(["--scenario".into(), s.into()]);
    }
    if let Some(o) = &cmd.out {
        args.extend(["--out".into(), o.into()]);
    }
    guidance_subcommand(&args)
}

/// `cosim best`: `guidance best` with the same flags.
pub fn best(cmd: &BestCmd) -> Result<u8, PassthroughError> {
    let mut args: Vec<OsString> = vec!["best".into()];
    if let Some(f) = &cmd.flight {
        args.extend(["--flight".into(), f.into()]);
    }
    if let Some(s) = &cmd.scenario {
        args.extend(["--scenario".into(), s.into()]);
    }
    if cmd.from_fault {
        args.push("--from-fault".into());
    }
    if let Some(o) = &cmd.out {
        args.extend(["--out".into(), o.into()]);
    }
    guidance_subcommand(&args)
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
