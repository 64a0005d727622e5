//! The library half of the `cosim` crate: the SVG plots of a run's output files
//! ([`plot`]), drawn by `cosim run`, `table` and `compare` (the binary, `src/main.rs` and its
//! modules) and kept in the library so that their readers and drawings are testable on their
//! own and reusable by the experiments to come; the campaign [`worker`], which flies flights
//! back to back on one plant, guidance and monitor; and the batch scripts of a campaign
//! ([`campaign`]), pure functions the integration tests call directly.

pub mod plot;
pub mod worker;

/// Campaigns on a cluster: the scripts and manifests of `cosim campaign slurm` and
/// `cosim campaign k8s` (the campaign itself is the binary's `campaign` module).
pub mod campaign {
    pub mod k8s;
    pub mod slurm;
}
