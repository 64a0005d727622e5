//! The one work queue of a batch (`cosim table`, `cosim compare`, `cosim campaign`): `J`
//! threads taking [`FlightSpec`]s off one list, each flying them with its own
//! [`FlightRunner`] (made by the caller's factory), one [`Progress`] display, stopping on
//! SIGINT/SIGTERM (the runners stop the flights under way), and a callback per finished
//! flight for what the caller does with it.

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};

use crate::batch::progress::Progress;
use crate::batch::records::ReadError;
use crate::batch::runner::{FlightRun, RunnerError, RunnerFactory};
use crate::batch::spec::FlightSpec;
use crate::run::signals;

/// How a queue ended.
#[derive(Debug)]
pub struct QueueEnd {
    /// Flights flown (each given to the callback).
    pub flown: usize,
    /// The jobs whose runner could not be made, and why (their share was flown by the
    /// others, if any).
    pub runner_errors: Vec<(usize, RunnerError)>,
    /// The SIGINT/SIGTERM that stopped the queue, if one did.
    pub signal: Option<i32>,
    /// Wall time of the queue, s.
    pub wall_s: f64,
}

/// Flies `specs`, `jobs` at a time, each job with the runner `factory(job)` makes; shows
/// them under `title`; calls `done(index, spec, run)` for every flight flown (from the job's
/// thread, as soon as it ends). A SIGINT/SIGTERM stops the queue: no flight is started after
/// it.
pub fn fly_queue(
    specs: &[FlightSpec],
    jobs: usize,
    title: &str,
    factory: &RunnerFactory,
    done: &(dyn Fn(usize, &FlightSpec, FlightRun) + Sync),
) -> QueueEnd {
    signals::install();
    let next = AtomicUsize::new(0);
    let flown = AtomicUsize::new(0);
    let errors = Mutex::new(Vec::new());
    let progress = Progress::new(title, specs.len());
    std::thread::scope(|sc| {
        for slot in 0..jobs.clamp(1, specs.len().max(1)) {
            let (next, flown, errors, progress) = (&next, &flown, &errors, &progress);
            sc.spawn(move || {
                let mut runner = match factory(slot) {
                    Ok(r) => r,
                    Err(e) => return lock(errors).push((slot, e)),
                };
                while signals::received().is_none() {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(spec) = specs.get(i) else { break };
                    progress.started(&spec.label);
                    let run = runner.fly(i, spec);
                    done(i, spec, run);
                    flown.fetch_add(1, Ordering::SeqCst);
                    progress.finished(&spec.label);
                }
            });
        }
    });
    progress.end();
    QueueEnd {
        flown: flown.into_inner(),
        runner_errors: errors.into_inner().unwrap_or_else(PoisonError::into_inner),
        signal: signals::received(),
        wall_s: progress.elapsed_s(),
    }
}

/// [`fly_queue`] keeping every flight's [`FlightRun`]: one entry per spec, `None` for the
/// ones not flown (a signal, or no runner); the runners that could not be made are named on
/// stderr.
pub fn fly_collect(
    specs: &[FlightSpec],
    jobs: usize,
    title: &str,
    factory: &RunnerFactory,
) -> (Vec<Option<FlightRun>>, QueueEnd) {
    let runs: Mutex<Vec<Option<FlightRun>>> = Mutex::new(vec![None; specs.len()]);
    let end = fly_queue(specs, jobs, title, factory, &|i, _, run| {
        lock(&runs)[i] = Some(run);
    });
    for (slot, e) in &end.runner_errors {
        eprintln!("cosim: job {slot}: {e}");
    }
    (
        runs.into_inner().unwrap_or_else(PoisonError::into_inner),
        end,
    )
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
