//! `cosim campaign`: Monte Carlo campaigns. A spec ([`spec`]) gives a base scenario, the
//! distributions of any of its numeric keys, the number of flights, the modes and the clock;
//! flight `i`'s scenario is a pure function of (seed, i) ([`rng`]). A shard ([`shard`])
//! flies its flights `--jobs` at a time through the batch queue and its runners
//! ([`crate::batch::queue`], [`crate::batch::runner`]), in memory or on the processes
//! ([`engine`]), and writes one
//! row per flight and mode ([`row`]), its latency histograms ([`hist`]) and `shard.json`;
//! [`merge`] turns shards into `campaign.json`, `campaign.csv` and the plots, the same bytes
//! whatever the sharding and the order.
//!
//! Exit status: 0 when every flight flew (whatever its verdict); 1 when a flight failed or
//! could not be flown (the outputs are still written); 2 for a bad flag, a bad spec, an
//! unusable output folder or a bad input file (a shard's `rows.csv`, `hist.hlog`,
//! `shard.json` or journal; nothing is written); 130 after SIGINT/SIGTERM.

pub mod best;
pub mod cli;
pub mod cluster;
pub mod engine;
pub mod hist;
pub mod journal;
pub mod merge;
pub mod mode;
pub mod plots;
pub mod results;
pub mod rng;
pub mod row;
pub mod scratch;
pub mod select;
pub mod shard;
pub mod spec;
pub mod stats;

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use cluster::{k8s, slurm};

pub use cli::CampaignCmd;

/// Product version of the build (`cosim --version`).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
/// Git commit of the build.
pub const GIT_COMMIT: &str = env!("COSIM_GIT_COMMIT");

/// What can go wrong in a campaign, by exit status.
#[derive(Debug, thiserror::Error)]
pub enum CampaignError {
    /// Bad flag, bad spec, unusable output folder: exit 2, nothing written.
    #[error("{0}")]
    Usage(String),
    /// A shard's file that cannot be read or is not what it should be: exit 2, like any bad
    /// input.
    #[error("{0}")]
    Input(String),
    /// An output that cannot be written.
    #[error("{0}")]
    Output(String),
    /// The flights cannot be flown at all (a missing binary).
    #[error("{0}")]
    Launch(String),
    /// Stopped by SIGINT/SIGTERM.
    #[error("interrupted by {0}; the flights under way were stopped")]
    Interrupted(&'static str),
    /// `campaign slurm` or `campaign k8s` did not write or submit its scripts.
    #[error(transparent)]
    Cluster(#[from] cluster::ClusterError),
}

impl CampaignError {
    /// The exit status.
    pub fn code(&self) -> u8 {
        match self {
            CampaignError::Usage(_) | CampaignError::Input(_) => crate::exit::USAGE,
            CampaignError::Interrupted(_) => crate::exit::INTERRUPTED,
            CampaignError::Cluster(e) => e.code(),
            _ => 1,
        }
    }
}

/// Which part of the campaign a shard flies: flights `i` with `i % n == k - 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based shard number.
    pub k: u64,
    /// Number of shards.
    pub n: u64,
}

impl Shard {
    /// The whole campaign.
    pub const ALL: Shard = Shard { k: 1, n: 1 };

    /// Whether flight `index` is this shard's.
    pub fn owns(&self, index: u64) -> bool {
        index % self.n == self.k - 1
    }
}

/// Writes `bytes` to `path` atomically (a temporary file renamed), the error naming the file.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), CampaignError> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| CampaignError::Output(format!("cannot write {}: {e}", path.display())))
}

/// `cosim campaign ...`: the exit status once the flights flew (or the scripts were written).
pub fn campaign(cmd: &CampaignCmd) -> Result<u8, CampaignError> {
    match &cmd.sub {
        Some(cli::CampaignSub::Flight(f)) => shard::flight(f),
        Some(cli::CampaignSub::Merge(m)) => merge::merge_cmd(m),
        Some(cli::CampaignSub::Slurm(s)) => Ok(cluster::slurm(s)?),
        Some(cli::CampaignSub::K8s(k)) => Ok(cluster::k8s(k)?),
        None => shard::run(&cmd.run),
    }
}
