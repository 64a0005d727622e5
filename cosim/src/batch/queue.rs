//! The work queue of a batch: each flight a real `cosim run` child (three processes with
//! their own run id and run folder), taken from the queue by `J` threads, with a progress bar
//! on stderr.
//!
//! The children are this executable (`cosim run`), so the batch commands depend on nothing
//! but the command line and the run folder of a flight, like `cosim run` itself
//! (`docs/design.md` §2).

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use shared_types::cli::clock_name;
use shared_types::scenario::ClockMode;

use crate::batch::error::ExeError;
use crate::batch::progress::Progress;
use crate::batch::records::ReadError;
use crate::run::signals;
use crate::run::supervise::{KILL_GRACE, POLL, describe_status};

/// The peer timeout every child `cosim run` gets, s.
pub const CHILD_TIMEOUT_S: f64 = 20.0;
/// The file of a case folder holding its run id (for whoever has to clean up after a crash).
pub const RUN_ID_FILE: &str = "run-id";
/// The child's stdout (the monitor's report) in its case folder.
pub const STDOUT_FILE: &str = "cosim-run.stdout";
/// The child's stderr in its case folder.
pub const STDERR_FILE: &str = "cosim-run.stderr";

/// One flight to fly.
#[derive(Debug, Clone)]
pub struct FlightSpec {
    /// Folder name under the batch's root, and the scenario name (`--name`).
    pub id: String,
    /// What the progress bar shows (`kT-0.90/qp`).
    pub label: String,
    /// Lockstep or real time.
    pub clock: ClockMode,
    /// The `cosim run` flags that make the case (`--mode qp --kT 0.9 --kc 1`).
    pub args: Vec<String>,
    /// The child is stopped (SIGTERM) if it runs longer than this.
    pub watchdog: Duration,
}

/// How one child ended.
#[derive(Debug, Clone)]
pub struct FlightRun {
    /// Its run folder.
    pub dir: PathBuf,
    /// Its run id.
    pub run_id: String,
    /// `Ok(0)`: success; `Ok(code)`: `cosim run`'s exit status; `Err`: it could not be
    /// started, was killed by a signal or stopped by the watchdog.
    pub exit: Result<i32, ChildError>,
    /// Wall time of the child, s.
    pub wall_s: f64,
}

/// Why a `cosim run` child has no exit status of its own.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ChildError {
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
}

/// What a flight that did not succeed did, with the last lines of its stderr.
#[derive(Debug, Clone, thiserror::Error)]
#[error("{what}{}", tail_suffix(tail))]
pub struct FlightFailure {
    /// How the child ended.
    pub what: FlightEnd,
    /// The last two non-empty lines of its stderr.
    pub tail: Vec<String>,
}

/// How a child that did not succeed ended.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FlightEnd {
    /// `cosim run` exited with this non-zero status.
    #[error("cosim run exited with status {0}")]
    Exited(i32),
    /// It has no exit status.
    #[error(transparent)]
    Child(ChildError),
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
    /// `None` when the child exited 0, else what happened (with the tail of its stderr).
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
}

/// Flies `specs` under `root` (each in `root/<id>`), `jobs` at a time; run ids are
/// `<run_base>-<index>`. Returns one entry per spec, `None` for the ones not flown because a
/// SIGINT/SIGTERM arrived (the running ones are stopped then).
pub fn fly_all(
    specs: &[FlightSpec],
    root: &Path,
    run_base: &str,
    jobs: usize,
    title: &str,
) -> Result<Vec<Option<FlightRun>>, ExeError> {
    let exe = std::env::current_exe()?;
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<FlightRun>>> = Mutex::new(vec![None; specs.len()]);
    let bar = Mutex::new(Progress::new(title, specs.len()));
    std::thread::scope(|sc| {
        let workers: Vec<_> = (0..jobs.clamp(1, specs.len().max(1)))
            .map(|_| {
                sc.spawn(|| {
                    loop {
                        if signals::received().is_some() {
                            break;
                        }
                        let i = next.fetch_add(1, Ordering::SeqCst);
                        let Some(spec) = specs.get(i) else { break };
                        lock(&bar).started(&spec.label);
                        let run = fly_one(&exe, spec, root, &format!("{run_base}-{i}"));
                        lock(&bar).finished(&spec.label);
                        lock(&results)[i] = Some(run);
                    }
                })
            })
            .collect();
        for w in workers {
            let _ = w.join();
        }
    });
    lock(&bar).end();
    Ok(results.into_inner().unwrap_or_else(PoisonError::into_inner))
}

/// The end of a batch command: `head` (`14 flights in 12.3 s wall`) and the two files it
/// wrote on stdout, then every failed flight (id, error) named on stderr; the command's exit
/// code (failure when a flight failed).
pub fn close_batch<'a>(
    head: &str,
    wrote: &[&Path],
    flights: impl Iterator<Item = (String, Option<&'a ReadError>)>,
) -> u8 {
    println!("\n{head}; wrote {}", list_paths(wrote));
    let mut failed = false;
    for (id, e) in flights {
        if let Some(e) = e {
            eprintln!("cosim: flight {id} failed: {e}");
            failed = true;
        }
    }
    if failed { 1 } else { 0 }
}

/// `a`, `a and b`, `a, b and c`: the files a batch wrote, for its closing line.
fn list_paths(paths: &[&Path]) -> String {
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    match names.split_last() {
        None => String::from("nothing"),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// One `cosim run` child, its stdout and stderr into files of its folder.
fn fly_one(exe: &Path, spec: &FlightSpec, root: &Path, run_id: &str) -> FlightRun {
    let dir = root.join(&spec.id);
    let start = Instant::now();
    let done = |exit: Result<i32, ChildError>| FlightRun {
        dir: dir.clone(),
        run_id: run_id.to_string(),
        exit,
        wall_s: start.elapsed().as_secs_f64(),
    };
    let files = std::fs::create_dir_all(&dir)
        .and_then(|()| std::fs::write(dir.join(RUN_ID_FILE), format!("{run_id}\n")))
        .and_then(|()| {
            Ok((
                File::create(dir.join(STDOUT_FILE))?,
                File::create(dir.join(STDERR_FILE))?,
            ))
        });
    let (out, err) = match files {
        Ok(f) => f,
        Err(e) => {
            return done(Err(ChildError::Prepare {
                dir: dir.clone(),
                source: Arc::new(e),
            }));
        }
    };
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
        .arg(&dir)
        .args(["--name", &spec.id])
        .args(["--timeout-s", &CHILD_TIMEOUT_S.to_string()])
        .args(&spec.args)
        .stdin(Stdio::null())
        .stdout(Stdio::from(out))
        .stderr(Stdio::from(err));
    signals::terminate_with_parent(&mut cmd);
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => {
            return done(Err(ChildError::Start {
                exe: exe.to_path_buf(),
                source: Arc::new(e),
            }));
        }
    };
    // Stopped (by a signal to us or the watchdog) at this instant.
    let mut stopped: Option<(Instant, ChildError)> = None;
    loop {
        match child.try_wait() {
            Ok(Some(status)) => {
                return done(match (stopped, status.code()) {
                    (Some((_, why)), _) => Err(why),
                    (None, Some(c)) => Ok(c),
                    (None, None) => Err(ChildError::Killed(status)),
                });
            }
            Ok(None) => {}
            Err(e) => return done(Err(ChildError::Wait(Arc::new(e)))),
        }
        match &stopped {
            None => {
                let why = if let Some(sig) = signals::received() {
                    Some(ChildError::Interrupted(sig))
                } else if start.elapsed() > spec.watchdog {
                    Some(ChildError::Watchdog(spec.watchdog))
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
    use super::*;

    #[test]
    fn the_closing_line_names_every_file_written() {
        let (a, b, c) = (
            Path::new("t/a.json"),
            Path::new("t/b.csv"),
            Path::new("t/c.csv"),
        );
        assert_eq!(list_paths(&[]), "nothing");
        assert_eq!(list_paths(&[a]), "t/a.json");
        assert_eq!(list_paths(&[a, b]), "t/a.json and t/b.csv");
        assert_eq!(list_paths(&[a, b, c]), "t/a.json, t/b.csv and t/c.csv");
    }
}
