//! The command line of `cosim campaign`.

use std::path::PathBuf;

use clap::{Args, Subcommand};
use shared_types::service::{RunId, RunIdError};

use super::{CampaignError, Shard};

/// Largest number of shards.
pub const MAX_SHARDS: u64 = 100_000;
/// The shard count of a Kubernetes Indexed Job (which gives each pod its
/// `JOB_COMPLETION_INDEX` but not the number of completions): set it to `completions`.
pub const K8S_COUNT_VAR: &str = "COSIM_SHARD_COUNT";

/// `cosim campaign`: fly a campaign spec (or a subcommand).
#[derive(Args, Debug, Clone)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct CampaignCmd {
    /// A subcommand; without one, the campaign (or its shard) is flown.
    #[command(subcommand)]
    pub sub: Option<CampaignSub>,
    /// Flags of the campaign itself.
    #[command(flatten)]
    pub run: RunArgs,
}

/// The subcommands of `cosim campaign`.
#[derive(Subcommand, Debug, Clone)]
pub enum CampaignSub {
    /// Fly one flight of a campaign alone (in all its modes), to the files of a shard
    /// (rows.csv, hist.hlog, shard.json) and its run folders under flights/.
    Flight(FlightArgs),
    /// Merge shard folders into campaign.json, campaign.csv, rows.csv, hist.hlog and plots/.
    Merge(MergeArgs),
    /// Write a Slurm array job (one task per shard) and a merge job depending on it into
    /// DIR/slurm; --submit submits both.
    Slurm(crate::campaign::cluster::slurm::SlurmCmd),
    /// Print the Kubernetes Indexed Job of the shards (or, with --merge, the merge Job).
    K8s(crate::campaign::cluster::k8s::K8sCmd),
}

/// Flags of `cosim campaign SPEC`.
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// The campaign spec (TOML).
    #[arg(value_name = "SPEC", required = true)]
    pub spec: Option<PathBuf>,
    /// Output folder: rows.csv, hist.hlog and shard.json (and for an unsharded campaign the
    /// merged results).
    #[arg(long, value_name = "DIR", required = true)]
    pub out: Option<PathBuf>,
    /// This shard K of N (1 <= K <= N <= 100000): flights i with i mod N = K - 1. Default:
    /// from SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT (minus SLURM_ARRAY_TASK_MIN) or
    /// JOB_COMPLETION_INDEX/COSIM_SHARD_COUNT when set, else 1/1.
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Flights flown at once: integer in [1, 64]. Default: the number of cores.
    #[arg(long, value_name = "J", value_parser = clap::value_parser!(u64).range(1..=64))]
    pub jobs: Option<u64>,
    /// Keep every flight's run folder under flights/ (default: only those that failed or
    /// missed a primary condition).
    #[arg(long = "keep-flights")]
    pub keep_flights: bool,
    /// Empty a non-empty --out folder first.
    #[arg(long)]
    pub overwrite: bool,
    /// Fly each flight as a fresh `cosim run` does (its three processes started and stopped
    /// for it) instead of back to back on persistent workers: the same files, slower; the
    /// baseline of BENCHMARKS.md's campaign throughput.
    #[arg(long = "launch-each")]
    pub launch_each: bool,
    /// What flies the flights: `memory` (each lockstep flight of a built-in mode flown in this
    /// process with no IPC and no files, its row made from the flight; a flight whose folder
    /// is kept is flown again on the processes into it, and the two rows must agree) or
    /// `processes` (the plant, guidance and monitor processes over iceoryx2, the row read from
    /// the run folder). Both give the same rows.csv, campaign.json and campaign.csv
    /// (tests/tests/campaign_engine.rs). Default: the spec's [campaign] engine, else memory
    /// for a lockstep campaign of built-in modes; a real-time clock, the mode brought and
    /// --launch-each need processes.
    #[arg(long, value_name = "ENGINE", value_parser = super::engine::parse_engine_flag)]
    pub engine: Option<super::engine::Engine>,
    /// Prefix of the flights' run ids: 1 to 20 characters of [a-z0-9-]. Default: generated.
    #[arg(long = "run-id", value_name = "ID", value_parser = parse_run_base)]
    pub run_id: Option<RunId>,
    /// The program the mode `brought` flies, "PROGRAM ARGS..." (as `cosim run
    /// --guidance-exec`; it wins over the spec's [campaign] guidance_exec). Its flights are
    /// launched fresh, one `cosim run` each; the built-in modes keep the workers.
    #[arg(long = "guidance-exec", value_name = "\"PROGRAM ARGS...\"")]
    pub guidance_exec: Option<String>,
}

/// Flags of `cosim campaign flight`.
#[derive(Args, Debug, Clone)]
pub struct FlightArgs {
    /// The campaign spec (TOML).
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// The flight's index: integer in [0, flights).
    #[arg(long, value_name = "I")]
    pub index: u64,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Empty a non-empty --out folder first.
    #[arg(long)]
    pub overwrite: bool,
    /// Prefix of the flights' run ids (as for the campaign).
    #[arg(long = "run-id", value_name = "ID", value_parser = parse_run_base)]
    pub run_id: Option<RunId>,
    /// The program the mode `brought` flies, "PROGRAM ARGS..." (as `cosim run
    /// --guidance-exec`; it wins over the spec's [campaign] guidance_exec). Its flights are
    /// launched fresh, one `cosim run` each; the built-in modes keep the workers.
    #[arg(long = "guidance-exec", value_name = "\"PROGRAM ARGS...\"")]
    pub guidance_exec: Option<String>,
}

/// Flags of `cosim campaign merge`.
#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// Shard folders (each with rows.csv, hist.hlog, shard.json).
    #[arg(value_name = "DIR", required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Empty a non-empty --out folder first.
    #[arg(long)]
    pub overwrite: bool,
}

/// `--shard` is not `K/N` with `1 <= K <= N <= MAX_SHARDS`; holds the value given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected K/N with 1 <= K <= N <= {max}, got {0:?}", max = MAX_SHARDS)]
pub struct ShardFlagError(pub String);

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> Result<Shard, ShardFlagError> {
    let bad = || ShardFlagError(s.to_owned());
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (u64, u64) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k >= 1 && k <= n && n <= MAX_SHARDS {
        Ok(Shard { k, n })
    } else {
        Err(bad())
    }
}

/// Why a run-id prefix was refused.
#[derive(Debug, thiserror::Error)]
pub enum RunBaseError {
    /// Too long for `-<job>-<n>` to be added; holds its length.
    #[error("at most 20 characters, got {0}")]
    TooLong(usize),
    /// Not a valid run id.
    #[error(transparent)]
    RunId(#[from] RunIdError),
}

/// A run-id prefix: a valid run id short enough for `-<job>-<n>` to be added.
fn parse_run_base(s: &str) -> Result<RunId, RunBaseError> {
    if s.len() > 20 {
        return Err(RunBaseError::TooLong(s.len()));
    }
    Ok(shared_types::service::validate_run_id(s)?)
}

/// The shard: the flag, else the array task of Slurm or Kubernetes from `env`, else 1/1.
pub fn resolve_shard(
    flag: Option<Shard>,
    env: impl Fn(&str) -> Option<String>,
) -> Result<Shard, CampaignError> {
    if let Some(s) = flag {
        return Ok(s);
    }
    let num = |var: &str| -> Result<Option<u64>, CampaignError> {
        env(var)
            .map(|v| {
                v.trim().parse::<u64>().map_err(|_| {
                    CampaignError::Usage(format!("{var}: expected an integer, got {v:?}"))
                })
            })
            .transpose()
    };
    let (index0, count, vars) = match (num("SLURM_ARRAY_TASK_ID")?, num("JOB_COMPLETION_INDEX")?) {
        (Some(id), _) => {
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = num("SLURM_ARRAY_TASK_COUNT")?;
            (
                id.checked_sub(min),
                count,
                "SLURM_ARRAY_TASK_ID - SLURM_ARRAY_TASK_MIN / SLURM_ARRAY_TASK_COUNT",
            )
        }
        (None, Some(idx)) => (
            Some(idx),
            num(K8S_COUNT_VAR)?,
            "JOB_COMPLETION_INDEX / COSIM_SHARD_COUNT",
        ),
        (None, None) => return Ok(Shard::ALL),
    };
    match (index0, count) {
        (Some(i), Some(n)) if i < n && n <= MAX_SHARDS => Ok(Shard { k: i + 1, n }),
        _ => Err(CampaignError::Usage(format!(
            "--shard: from {vars}: index {index0:?} of count {count:?} is not a shard (0 <= index < count <= {MAX_SHARDS}); give --shard K/N"
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_from_flags_and_environment() {
        assert_eq!(parse_shard("2/7"), Ok(Shard { k: 2, n: 7 }));
        for bad in ["0/3", "4/3", "1", "a/b", "1/100001"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(resolve_shard(None, env(&[])).unwrap(), Shard::ALL);
        let slurm = env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(resolve_shard(None, slurm).unwrap(), Shard { k: 4, n: 4 });
        let slurm1 = env(&[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ]);
        assert_eq!(resolve_shard(None, slurm1).unwrap(), Shard { k: 1, n: 4 });
        let k8s = env(&[("JOB_COMPLETION_INDEX", "0"), ("COSIM_SHARD_COUNT", "2")]);
        assert_eq!(resolve_shard(None, k8s).unwrap(), Shard { k: 1, n: 2 });
        assert!(resolve_shard(None, env(&[("JOB_COMPLETION_INDEX", "0")])).is_err());
        let flag = Shard { k: 1, n: 3 };
        let bad_env = env(&[("SLURM_ARRAY_TASK_ID", "x")]);
        assert_eq!(resolve_shard(Some(flag), bad_env).unwrap(), flag);
    }
}
