//! The flight abstraction of a campaign: a [`FlightRunner`] flies one scenario in one mode
//! into a run folder and says how it ended. [`LaunchRunner`] flies each flight as the three
//! processes launched exactly as `cosim run` does (`crate::run::fly_plan`); a persistent worker
//! that keeps the processes alive between flights is another implementation.

use std::path::PathBuf;

use anyhow::Context as _;
use shared_types::messages::GuidanceMode;
use shared_types::scenario::Scenario;
use shared_types::service::validate_run_id;

use crate::cli::{DEFAULT_WAKE, Plan};
use crate::run::binaries::Binaries;
use crate::run::record;

/// The peer timeout of a campaign's processes, s (`cosim run --timeout-s`): generous, since
/// a campaign loads every core.
pub const TIMEOUT_S: f64 = 20.0;

/// One flight to fly: the worker's flight order (the same fields a lone `cosim run` takes).
pub use crate::batch::worker::FlightSpec;

/// How a flight ended.
#[derive(Debug, Clone)]
pub struct FlightEnd {
    /// `cosim run`'s exit status for the flight (0 complete, 1 lost, 2 bad input, 3 a peer
    /// timed out, 4 complete with a peer lost, 130 interrupted).
    pub code: u8,
    /// What the status means (`cosim.json`'s `meaning`).
    pub meaning: &'static str,
}

/// The scenario `job` flies: its text with the job's mode, as `cosim run --mode` sets it
/// (so that its scenario.toml reads the same); an unguided flight keeps the scenario's solve
/// mode.
fn flown_scenario(job: &FlightSpec) -> anyhow::Result<Scenario> {
    let mut scenario =
        Scenario::from_toml_str(&job.scenario_toml).context("the flight's scenario")?;
    if job.mode != GuidanceMode::Unguided {
        scenario.guidance.mode = job.mode;
    }
    Ok(scenario)
}

/// Something that flies flights, one at a time (a campaign runs one runner per job).
pub trait FlightRunner {
    /// Flies `job`; an error is a flight that could not even be set up (its folder, its run
    /// id), a flight that flew and failed is a [`FlightEnd`] with a non-zero code.
    fn fly(&mut self, job: &FlightSpec) -> anyhow::Result<FlightEnd>;
}

/// Flies each flight as a fresh `cosim run` would: monitor, guidance and plant started for
/// the flight, in a run of its own (`<base>-<slot>-<n>`), cleaned up after it.
pub struct LaunchRunner {
    bins: Binaries,
    run_base: String,
    slot: usize,
    flown: u64,
}

impl LaunchRunner {
    /// A runner for job `slot` of a campaign whose run ids start with `run_base`.
    pub fn new(run_base: &str, slot: usize) -> anyhow::Result<LaunchRunner> {
        let bins = Binaries::find().map_err(|e| anyhow::anyhow!(join_errors(&e)))?;
        Ok(LaunchRunner {
            bins,
            run_base: run_base.to_string(),
            slot,
            flown: 0,
        })
    }
}

impl FlightRunner for LaunchRunner {
    fn fly(&mut self, job: &FlightSpec) -> anyhow::Result<FlightEnd> {
        let scenario = flown_scenario(job)?;
        let id = format!("{}-{}-{}", self.run_base, self.slot, self.flown);
        self.flown += 1;
        let run = validate_run_id(&id).with_context(|| format!("run id {id}"))?;
        let plan = Plan {
            run,
            scenario,
            out: job.out_dir.clone(),
            mode: job.mode,
            clock: job.clock,
            timeout_s: TIMEOUT_S,
            wake: DEFAULT_WAKE,
            quiet: true,
            plots: false,
            restart_guidance: 0,
            restart_monitor: 0,
            overwrite: true,
            guidance_exec: None,
        };
        // Not started (`Err`) or flown (`Ok`): the status says which.
        let code = crate::run::fly_plan(&plan, &self.bins, false).unwrap_or_else(|e| {
            eprintln!("cosim: {e}");
            e.code()
        });
        Ok(FlightEnd {
            code,
            meaning: record::meaning(code),
        })
    }
}

/// Flies the flights back to back on one persistent plant, guidance and monitor
/// ([`crate::batch::worker::Worker`], the flight-reset handshake): the start-up is paid once per job,
/// not once per flight, and each flight gives the files of a lone `cosim run` of its
/// scenario. The processes start at the first flight (making the runner checks only that
/// the executables are there) and again after a flight that failed.
pub struct WorkerRunner {
    opts: crate::batch::worker::WorkerOptions,
    worker: Option<crate::batch::worker::Worker>,
}

impl WorkerRunner {
    /// A runner for job `slot` of a campaign whose run ids start with `run_base`; the
    /// processes' logs go to `work_dir`.
    pub fn new(run_base: &str, slot: usize, work_dir: PathBuf) -> anyhow::Result<WorkerRunner> {
        Binaries::find().map_err(|e| anyhow::anyhow!(join_errors(&e)))?;
        let id = format!("{run_base}-w{slot}");
        let run = validate_run_id(&id).with_context(|| format!("run id {id}"))?;
        let mut opts = crate::batch::worker::WorkerOptions::beside_current_exe(run, work_dir)?;
        opts.timeout_s = TIMEOUT_S;
        Ok(WorkerRunner { opts, worker: None })
    }
}

impl FlightRunner for WorkerRunner {
    fn fly(&mut self, job: &FlightSpec) -> anyhow::Result<FlightEnd> {
        let scenario = flown_scenario(job)?;
        let worker = match self.worker.as_mut() {
            Some(w) => w,
            None => self.worker.insert(
                crate::batch::worker::Worker::start(&self.opts).context("starting a worker")?,
            ),
        };
        let end = worker
            .fly(&crate::batch::worker::FlightSpec {
                scenario_toml: scenario.to_toml_string(),
                mode: job.mode,
                clock: job.clock,
                out_dir: job.out_dir.clone(),
            })
            .context("the worker's flight")?;
        Ok(FlightEnd {
            code: end.status,
            meaning: record::meaning(end.status),
        })
    }
}

/// The missing binaries on one line.
fn join_errors(errors: &[crate::run::binaries::BinaryError]) -> String {
    errors
        .iter()
        .map(ToString::to_string)
        .collect::<Vec<_>>()
        .join("; ")
}
