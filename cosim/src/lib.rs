//! `cosim`: the launcher and experiment tool, as a library the `cosim` binary dispatches to.
//!
//! - [`cli`]: the command line (clap) and its resolution into a flight plan.
//! - [`run`]: `cosim run`, one scenario flown as three supervised processes (launch order,
//!   supervision, the run folder, run ids, signals, `cosim.json`), and the guidance's own
//!   subcommands (`cosim reference`, `cosim best`).
//! - [`batch`]: many flights at once: the one typed flight spec, work queue and progress
//!   display that `table`, `compare` and `campaign` fly through, the runners that fly a spec
//!   (a `cosim run` child, an in-process launch, the campaign worker that flies flights back
//!   to back on one set of processes), the records each flight leaves and their judgement.
//! - [`experiments`]: `cosim table` (the paper's Tables 4-8 and the fault section) and
//!   `cosim compare`.
//! - [`campaign`]: Monte Carlo campaigns, their shards and merge, and the cluster scripts
//!   ([`campaign::cluster`]: Slurm and Kubernetes).
//! - [`plot`]: the SVG plots of the output files.
//!
//! The launcher talks to the processes only through their command lines, their exit codes
//! and the run folder (`docs/design.md` §2). Of the plant, guidance and monitor crates it
//! uses the pure libraries only: the memory engine of campaigns flies the plant tick and the
//! guidance driver in one thread ([`batch::memory`]), and `summary.json` is the monitor's type.

pub mod batch;
pub mod campaign;
pub mod cli;
pub mod error;
pub mod exit;
pub mod experiments;
pub mod plot;
pub mod run;

pub use batch::worker;
pub use error::Error;

/// Test helpers shared by the modules.
#[cfg(test)]
mod test_dirs {
    use std::path::PathBuf;

    /// `<temp>/<tag>-<pid>`, removed if an earlier run left it.
    pub fn fresh(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }
}
