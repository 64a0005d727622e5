//! The launcher's own record of a run, `cosim.json`: its exit status and what it means, and
//! how each process ended (with the deaths of the restarted ones), the restart counts, and
//! where the run's wall time went.
//!
//! The restart counts are in this record only: `summary.json` is the monitor's record, which
//! only the monitor writes (one owner per run-folder file), and the monitor cannot know how
//! often it was itself started again.

use std::collections::BTreeMap;
use std::path::Path;

use shared_types::records::{ProcessEnding, RunPhases};

use crate::run::supervise::Supervisor;

/// What an exit status of `cosim run` means (README "Failure behaviour").
pub fn meaning(code: u8) -> &'static str {
    crate::batch::worker::status_meaning(code)
}

/// How a flight's processes ended, taken from its supervisor once they have: `cosim.json`
/// less the phases, which go on after the flight (the best-achievable solve, the plots).
#[derive(Debug, Clone)]
pub struct Ending {
    code: u8,
    processes: Vec<ProcessEnding>,
    restarts: BTreeMap<String, u32>,
}

impl Ending {
    /// The ending of `sup`'s processes, with the run's exit status `code`.
    pub fn of(sup: &Supervisor, code: u8) -> Ending {
        let restarts = sup
            .restarts()
            .into_iter()
            .filter(|(name, _)| *name != "plant")
            .map(|(name, n)| (name.to_string(), n))
            .collect();
        let processes = sup
            .endings()
            .into_iter()
            .map(|(name, earlier_deaths, ended)| ProcessEnding {
                earlier_deaths,
                ended,
                name: name.to_string(),
            })
            .collect();
        Ending {
            code,
            processes,
            restarts,
        }
    }

    /// Writes `cosim.json` into `dir`, with the run's `phases`. A failure to write is a
    /// warning: the processes' own records are complete without it.
    pub fn write(self, dir: &Path, phases: RunPhases) {
        crate::batch::worker::write_cosim_record(
            dir,
            self.code,
            Some(phases),
            self.processes,
            self.restarts,
        );
    }
}
