//! The launcher's own record of a run, `cosim.json`: its exit status and what it means, and
//! how each process ended (with the deaths of the restarted ones), and the restart counts.
//!
//! The restart counts are in this record only: `summary.json` is the monitor's record, which
//! only the monitor writes (one owner per run-folder file), and the monitor cannot know how
//! often it was itself started again.

use std::collections::BTreeMap;
use std::path::Path;

use shared_types::records::ProcessEnding;

use crate::run::supervise::Supervisor;

/// What an exit status of `cosim run` means (README "Failure behaviour").
pub fn meaning(code: u8) -> &'static str {
    crate::batch::worker::status_meaning(code)
}

/// Writes `cosim.json`. A failure to write is a warning: the processes' own records are
/// complete without it.
pub fn write(dir: &Path, sup: &Supervisor, code: u8) {
    let restarts: BTreeMap<String, u32> = sup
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
    crate::batch::worker::write_cosim_record(dir, code, processes, restarts);
}
