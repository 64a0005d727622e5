//! The worker runner: the flights back to back on one persistent plant, guidance and monitor
//! ([`crate::batch::worker::Worker`], the flight-reset handshake), so that the start-up is
//! paid once per job, not once per flight; each flight gives the files of a lone `cosim run`
//! of its scenario. The processes start at the first flight (making the runner checks only
//! that the executables are there) and again after a flight that failed.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use shared_types::service::validate_run_id;

use super::{CAMPAIGN_TIMEOUT_S, FlightError, FlightRun, FlightRunner, RunnerError, join_errors};
use crate::batch::spec::FlightSpec;
use crate::batch::worker::{Worker, WorkerOptions};
use crate::run::binaries::Binaries;

/// Flies the flights on one persistent worker.
pub struct WorkerRunner {
    opts: WorkerOptions,
    worker: Option<Worker>,
}

impl WorkerRunner {
    /// A runner for job `slot` of a batch whose run ids start with `run_base` (the worker's
    /// is `<run_base>-w<slot>`); the processes' logs go to `work_dir`.
    pub fn new(
        run_base: &str,
        slot: usize,
        work_dir: PathBuf,
    ) -> Result<WorkerRunner, RunnerError> {
        Binaries::find().map_err(|e| RunnerError::Binaries(join_errors(&e)))?;
        let run = validate_run_id(&format!("{run_base}-w{slot}"))?;
        let mut opts = WorkerOptions::beside_current_exe(run, work_dir)?;
        opts.timeout_s = CAMPAIGN_TIMEOUT_S;
        Ok(WorkerRunner { opts, worker: None })
    }

    fn fly_on_worker(&mut self, spec: &FlightSpec) -> Result<i32, FlightError> {
        // The worker's processes are the built-in ones.
        if spec.guidance_exec.is_some() {
            return Err(FlightError::GuidanceExecOnWorker);
        }
        let worker = match self.worker.as_mut() {
            Some(w) => w,
            None => self
                .worker
                .insert(Worker::start(&self.opts).map_err(|e| FlightError::Worker(Arc::new(e)))?),
        };
        let end = worker
            .fly(spec)
            .map_err(|e| FlightError::Worker(Arc::new(e)))?;
        Ok(i32::from(end.status))
    }
}

impl FlightRunner for WorkerRunner {
    fn fly(&mut self, _index: usize, spec: &FlightSpec) -> FlightRun {
        let start = Instant::now();
        let exit = self.fly_on_worker(spec);
        FlightRun {
            dir: spec.out_dir.clone(),
            run_id: self.opts.run.as_str().to_string(),
            exit,
            wall_s: start.elapsed().as_secs_f64(),
            memory: None,
        }
    }
}
