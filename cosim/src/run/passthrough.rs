//! `cosim reference` and `cosim best`: the guidance binary's own subcommands, run with the
//! same flags.

use std::ffi::OsString;

use super::binaries::sibling;
use super::supervise::describe_status;
use crate::cli::{BestCmd, ReferenceCmd};

/// `cosim reference`: `guidance reference` with the same flags.
pub fn reference(cmd: &ReferenceCmd) -> u8 {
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
pub fn best(cmd: &BestCmd) -> u8 {
    let mut args: Vec<OsString> = vec!["best".into()];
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
fn guidance_subcommand(args: &[OsString]) -> u8 {
    let guidance = match sibling("guidance") {
        Ok(p) => p,
        Err(e) => {
            eprintln!("cosim: {e}");
            return 1;
        }
    };
    match std::process::Command::new(&guidance).args(args).status() {
        Ok(s) => match s.code() {
            Some(code) => u8::try_from(code).unwrap_or(1),
            None => {
                eprintln!("cosim: guidance {}", describe_status(s));
                1
            }
        },
        Err(e) => {
            eprintln!("cosim: cannot start {}: {e}", guidance.display());
            1
        }
    }
}
