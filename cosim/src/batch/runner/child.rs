//! The `cosim run` child runner: each flight a real `cosim run` of this executable (three
//! processes with their own run id and run folder), its stdout and stderr into files of its
//! folder, its run id in a file (for whoever has to clean up after a crash), stopped by its
//! watchdog or when this process gets SIGINT/SIGTERM.
//!
//! The child gets the flight's scenario as a file (`--scenario`, the spec's scenario as
//! TOML, in the temporary folder and removed once the child is done) and its mode, so that it
//! flies exactly the spec; the batch depends on nothing but `cosim run`'s command line and
//! run folder (`docs/design.md` §2).

use std::ffi::OsString;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::Instant;

use shared_types::cli::clock_name;

use super::{FlightError, FlightRun, FlightRunner, RunnerError};
use crate::batch::error::ExeError;
use crate::batch::spec::FlightSpec;
use crate::run::guidance_exec::GuidanceExec;
use crate::run::signals;
use crate::run::supervise::{KILL_GRACE, POLL};

/// The peer timeout every child `cosim run` gets, s.
pub const CHILD_TIMEOUT_S: f64 = 20.0;
/// The file of a case folder holding its run id (for whoever has to clean up after a crash).
pub const RUN_ID_FILE: &str = "run-id";
/// The child's stdout (the monitor's report) in its case folder.
pub const STDOUT_FILE: &str = "cosim-run.stdout";
/// The child's stderr in its case folder.
pub const STDERR_FILE: &str = "cosim-run.stderr";

/// Flies each flight as a `cosim run` child; run ids `<run_base>-<index>`.
pub struct ChildRunner {
    exe: PathBuf,
    run_base: String,
}

impl ChildRunner {
    /// A runner of this executable's `cosim run`, run ids starting with `run_base`.
    pub fn new(run_base: &str) -> Result<ChildRunner, ExeError> {
        Ok(ChildRunner {
            exe: std::env::current_exe()?,
            run_base: run_base.to_string(),
        })
    }
}

impl FlightRunner for ChildRunner {
    fn fly(&mut self, index: usize, spec: &FlightSpec) -> FlightRun {
        let run_id = format!("{}-{index}", self.run_base);
        fly_child(&self.exe, spec, &run_id)
    }
}

/// The runners of a batch of `cosim run` children (`cosim table`, `cosim compare`): one
/// [`ChildRunner`] per job, run ids `<run_base>-<index>`; this executable is located once
/// here, before anything is flown.
pub fn child_factory(
    run_base: &str,
) -> Result<impl Fn(usize) -> Result<Box<dyn FlightRunner + Send>, RunnerError> + Sync, ExeError> {
    ChildRunner::new(run_base)?;
    let base = run_base.to_string();
    Ok(
        move |_slot: usize| -> Result<Box<dyn FlightRunner + Send>, RunnerError> {
            Ok(Box::new(ChildRunner::new(&base)?))
        },
    )
}

/// The `--guidance-exec` value that gives `g` back: each word in single quotes (a quote in
/// a word closed, given in double quotes, and opened again).
pub fn exec_line(g: &GuidanceExec) -> String {
    std::iter::once(g.program.as_os_str())
        .chain(g.args.iter().map(OsString::as_os_str))
        .map(|w| format!("'{}'", w.to_string_lossy().replace('\'', "'\"'\"'")))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The `cosim run` flags of `spec` after the batch's own (clock, quiet, run id, out,
/// timeout): its scenario file and its mode (or its brought guidance).
fn spec_args(spec: &FlightSpec, scenario_file: &Path) -> Vec<OsString> {
    let mut args: Vec<OsString> = vec!["--scenario".into(), scenario_file.into()];
    match &spec.guidance_exec {
        // `--guidance-exec` replaces the mode (the flags conflict).
        Some(g) => args.extend(["--guidance-exec".into(), exec_line(g).into()]),
        None => args.extend(["--mode".into(), spec.mode.name().into()]),
    }
    args
}

/// One `cosim run` child, its stdout and stderr into files of its folder.
fn fly_child(exe: &Path, spec: &FlightSpec, run_id: &str) -> FlightRun {
    let dir = spec.out_dir.clone();
    let start = Instant::now();
    let done = |exit: Result<i32, FlightError>| FlightRun {
        dir: dir.clone(),
        run_id: run_id.to_string(),
        exit,
        wall_s: start.elapsed().as_secs_f64(),
        memory: None,
    };
    let scenario_file =
        std::env::temp_dir().join(format!("cosim-flight-{}-{run_id}.toml", std::process::id()));
    let files = std::fs::create_dir_all(&dir)
        .and_then(|()| std::fs::write(dir.join(RUN_ID_FILE), format!("{run_id}\n")))
        .and_then(|()| std::fs::write(&scenario_file, spec.scenario.to_toml_string()))
        .and_then(|()| {
            Ok((
                File::create(dir.join(STDOUT_FILE))?,
                File::create(dir.join(STDERR_FILE))?,
            ))
        });
    let exit = match files {
        Ok((out, err)) => supervise_child(exe, spec, run_id, &scenario_file, out, err, start),
        Err(e) => Err(FlightError::Prepare {
            dir: dir.clone(),
            source: Arc::new(e),
        }),
    };
    let _ = std::fs::remove_file(&scenario_file);
    done(exit)
}

/// Starts the child and waits for it, stopping it on a signal to this process or at its
/// watchdog.
fn supervise_child(
    exe: &Path,
    spec: &FlightSpec,
    run_id: &str,
    scenario_file: &Path,
    out: File,
    err: File,
    start: Instant,
) -> Result<i32, FlightError> {
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .args([
            "--clock",
            clock_name(spec.clock),
            "--quiet",
            "--no-plots",
            "--run-id",
            run_id,
        ])
        .arg("--out")
        .arg(&spec.out_dir)
        .args(["--timeout-s", &CHILD_TIMEOUT_S.to_string()])
        .args(spec_args(spec, scenario_file))
        .stdin(Stdio::null())
        .stdout(Stdio::from(out))
        .stderr(Stdio::from(err));
    signals::terminate_with_parent(&mut cmd);
    let mut child = cmd.spawn().map_err(|e| FlightError::Start {
        exe: exe.to_path_buf(),
        source: Arc::new(e),
    })?;
    // Stopped (by a signal to us or the watchdog) at this instant.
    let mut stopped: Option<(Instant, FlightError)> = None;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => {
                return match (stopped, status.code()) {
                    (Some((_, why)), _) => Err(why),
                    (None, Some(c)) => Ok(c),
                    (None, None) => Err(FlightError::Killed(status)),
                };
            }
            Ok(None) => {}
            Err(e) => return Err(FlightError::Wait(Arc::new(e))),
        }
        match &stopped {
            None => {
                let why = if let Some(sig) = signals::received() {
                    Some(FlightError::Interrupted(sig))
                } else if start.elapsed() > spec.watchdog {
                    Some(FlightError::Watchdog(spec.watchdog))
                } else {
                    None
                };
                if let Some(why) = why {
                    signals::terminate(child.id());
                    stopped = Some((Instant::now(), why));
                }
            }
            // `cosim run` stops its three processes and cleans up on SIGTERM; it gets a
            // generous grace before it is killed.
            Some((at, _)) if at.elapsed() > KILL_GRACE * 10 => {
                let _ = child.kill();
            }
            Some(_) => {}
        }
        std::thread::sleep(POLL);
    }
}

#[cfg(test)]
mod tests {
    use clap::Parser as _;

    use super::*;
    use crate::cli::{Cli, Command as CliCommand};
    use shared_types::scenario::ClockMode;

    /// What `cosim run` resolves from `args`.
    fn resolved(args: &[OsString]) -> crate::cli::Plan {
        let argv = [OsString::from("cosim"), OsString::from("run")];
        let cli = Cli::try_parse_from(argv.iter().chain(args)).unwrap();
        let CliCommand::Run(cmd) = cli.command else {
            panic!("not run")
        };
        cmd.resolve(crate::run::runid::generate).unwrap()
    }

    #[test]
    fn the_child_flies_the_scenario_of_the_spec() {
        let dir = crate::test_dirs::fresh("child-spec");
        std::fs::create_dir_all(&dir).unwrap();
        let flags = [
            "--mode",
            "unguided",
            "--kT",
            "1",
            "--fault-alpha",
            "hard-over-max",
            "--fault-start-s",
            "20",
        ];
        let spec =
            FlightSpec::from_run_flags("f-unguided", ClockMode::Lockstep, &flags, dir.join("f"))
                .unwrap();
        let file = dir.join("s.toml");
        std::fs::write(&file, spec.scenario.to_toml_string()).unwrap();
        let plan = resolved(&spec_args(&spec, &file));
        assert_eq!(plan.scenario, spec.scenario);
        assert_eq!(plan.mode, spec.mode);
        assert_eq!(
            plan.scenario.to_toml_string(),
            spec.scenario.to_toml_string()
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_brought_guidance_is_passed_on_word_for_word() {
        let g = GuidanceExec {
            program: PathBuf::from("/bin/sh"),
            args: vec!["-c".into(), "echo 'a b'".into()],
        };
        let line = exec_line(&g);
        assert_eq!(GuidanceExec::parse(&line).unwrap(), g, "{line}");
    }
}
