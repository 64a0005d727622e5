//! The library half of the `cosim` crate: the SVG plots of a run's output files
//! ([`plot`]), drawn by `cosim run`, `table` and `compare` (the binary, `src/main.rs` and its
//! modules) and kept in the library so that their readers and drawings are testable on their
//! own and reusable by the experiments to come; the batch scripts of a campaign
//! ([`campaign`]), pure functions the integration tests call directly.

pub mod plot;

/// Campaigns on a cluster: the scripts and manifests of `cosim campaign slurm` and
/// `cosim campaign k8s`.
// MERGE NOTE (h-c3): when the campaign core (cosim/src/campaign/mod.rs) arrives, these two
// lines move into it if it is part of the library, or stay here as they are if it is not.
pub mod campaign {
    pub mod k8s;
    pub mod slurm;
}
