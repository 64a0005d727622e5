//! The memory runner: a lockstep flight of a built-in mode flown in this thread
//! ([`crate::batch::memory`]: the plant tick and the guidance driver alternating, no IPC,
//! no files), its outcome handed to the caller in [`FlightRun::memory`]. A flight whose
//! folder is wanted (`keep_all`, a primary condition missed) or that the memory flight could
//! not fly is flown again on a persistent worker ([`WorkerRunner`], whose processes start at
//! the first such flight only) into its folder, so that its files are those of a lone
//! `cosim run`; the caller then has both and checks that they agree.

use std::path::PathBuf;
use std::time::Instant;

use shared_types::scenario::Scenario;
use shared_types::verdict::{Priority, judge};

use super::{FlightRun, FlightRunner, RunnerError, WorkerRunner};
use crate::batch::memory::{Flight, MemoryError, ReferenceCache, fly_lockstep};
use crate::batch::spec::FlightSpec;

/// What the memory engine made of a flight.
#[derive(Debug, Clone)]
pub enum MemoryOutcome {
    /// Flown to its cut-off.
    Flown(Box<MemoryFlight>),
    /// Not flown (no reference, a guidance cycle that failed, no cut-off): why.
    Failed(String),
}

/// Why the memory engine could not fly a flight (the flight is then flown on a worker).
#[derive(Debug, thiserror::Error)]
pub enum MemoryFlightError {
    /// The flight's scenario did not read back from its TOML (the message on one line).
    #[error("scenario: {0}")]
    Scenario(String),
    /// No reference trajectory for the scenario.
    #[error("no reference: {0}")]
    Reference(#[source] guidance::error::GuidanceError),
    /// The lockstep flight did not reach its cut-off.
    #[error(transparent)]
    Flight(#[from] MemoryError),
}

/// A memory flight and the scenario it flew.
#[derive(Debug, Clone)]
pub struct MemoryFlight {
    /// The scenario as the processes read it (the flight's `scenario.toml` read back).
    pub scenario: Scenario,
    /// What it flew.
    pub flight: Flight,
}

/// Flies the flights in memory, and on a worker those that need a folder.
pub struct MemoryRunner {
    references: ReferenceCache,
    keep_all: bool,
    worker: WorkerRunner,
}

impl MemoryRunner {
    /// A runner for job `slot` of a batch whose run ids start with `run_base`; its worker's
    /// processes (started only for a flight that needs its folder) log to `work_dir`;
    /// `keep_all`: every flight needs its folder (`--keep-flights`).
    pub fn new(
        run_base: &str,
        slot: usize,
        work_dir: PathBuf,
        keep_all: bool,
    ) -> Result<MemoryRunner, RunnerError> {
        Ok(MemoryRunner {
            references: ReferenceCache::default(),
            keep_all,
            worker: WorkerRunner::new(run_base, slot, work_dir)?,
        })
    }

    /// The flight of `spec` in memory.
    fn fly_in_memory(&mut self, spec: &FlightSpec) -> Result<MemoryFlight, MemoryFlightError> {
        // The scenario the processes fly is the one they read back from scenario.toml.
        let scenario = Scenario::from_toml_str(&spec.scenario.to_toml_string()).map_err(|e| {
            MemoryFlightError::Scenario(shared_types::cli::one_line(&e.to_string()))
        })?;
        let mission = self
            .references
            .get(&scenario)
            .map_err(MemoryFlightError::Reference)?;
        let flight = fly_lockstep(&scenario, &mission, spec.mode, &mut |_, _, _| {})?;
        Ok(MemoryFlight { scenario, flight })
    }
}

/// Whether a flight with these errors misses a primary condition of `s` (its folder is
/// kept, as `campaign::row::Row::missed_primary` decides for a row).
pub fn misses_primary(s: &Scenario, f: &Flight) -> bool {
    judge(s, &f.errors)
        .iter()
        .any(|o| !o.met && o.priority == Priority::Primary)
}

impl FlightRunner for MemoryRunner {
    fn fly(&mut self, index: usize, spec: &FlightSpec) -> FlightRun {
        let start = Instant::now();
        let memory = match self.fly_in_memory(spec) {
            Ok(m) => MemoryOutcome::Flown(Box::new(m)),
            Err(why) => MemoryOutcome::Failed(why.to_string()),
        };
        let needs_folder = match &memory {
            MemoryOutcome::Flown(m) => self.keep_all || misses_primary(&m.scenario, &m.flight),
            MemoryOutcome::Failed(_) => true,
        };
        let mut run = if needs_folder {
            self.worker.fly(index, spec)
        } else {
            FlightRun {
                dir: spec.out_dir.clone(),
                run_id: String::new(),
                exit: Ok(0),
                wall_s: 0.0,
                memory: None,
            }
        };
        run.memory = Some(memory);
        run.wall_s = start.elapsed().as_secs_f64();
        run
    }
}
