//! The launch runner: each flight as a fresh `cosim run` would fly it, in this process
//! (`crate::run::fly_plan`): monitor, guidance and plant started for the flight, in a run of
//! its own (`<base>-<slot>-<n>`), cleaned up after it. No best-achievable solve, no plots.

use std::sync::Arc;
use std::time::Instant;

use shared_types::service::validate_run_id;

use super::{CAMPAIGN_TIMEOUT_S, FlightError, FlightRun, FlightRunner, RunnerError, join_errors};
use crate::batch::spec::FlightSpec;
use crate::cli::{DEFAULT_WAKE, Plan};
use crate::run::binaries::Binaries;

/// Flies each flight as a fresh launch of the three processes.
pub struct LaunchRunner {
    bins: Binaries,
    run_base: String,
    slot: usize,
    flown: u64,
}

impl LaunchRunner {
    /// A runner for job `slot` of a batch whose run ids start with `run_base`.
    pub fn new(run_base: &str, slot: usize) -> Result<LaunchRunner, RunnerError> {
        let bins = Binaries::find().map_err(|e| RunnerError::Binaries(join_errors(&e)))?;
        Ok(LaunchRunner {
            bins,
            run_base: run_base.to_string(),
            slot,
            flown: 0,
        })
    }
}

impl FlightRunner for LaunchRunner {
    fn fly(&mut self, _index: usize, spec: &FlightSpec) -> FlightRun {
        let start = Instant::now();
        let id = format!("{}-{}-{}", self.run_base, self.slot, self.flown);
        self.flown += 1;
        let exit = match validate_run_id(&id) {
            Err(e) => Err(FlightError::RunId(Arc::new(e))),
            Ok(run) => {
                let plan = Plan {
                    run,
                    scenario: spec.scenario.clone(),
                    out: spec.out_dir.clone(),
                    mode: spec.mode,
                    clock: spec.clock,
                    timeout_s: CAMPAIGN_TIMEOUT_S,
                    wake: DEFAULT_WAKE,
                    quiet: true,
                    plots: false,
                    restart_guidance: 0,
                    restart_monitor: 0,
                    overwrite: true,
                    guidance_exec: spec.guidance_exec.clone(),
                };
                // Not started (`Err`) or flown (`Ok`): the status says which.
                let code = crate::run::fly_plan(&plan, &self.bins, false).unwrap_or_else(|e| {
                    eprintln!("cosim: {e}");
                    e.code()
                });
                Ok(i32::from(code))
            }
        };
        FlightRun {
            dir: spec.out_dir.clone(),
            run_id: id,
            exit,
            wall_s: start.elapsed().as_secs_f64(),
            memory: None,
        }
    }
}
