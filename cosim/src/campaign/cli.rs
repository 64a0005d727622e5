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
    #[arg(long, conflicts_with = "resume")]
    pub overwrite: bool,
    /// Go on with the stopped campaign (or shard) in --out: fly only the flights its
    /// journal does not hold, then write its files as an uninterrupted run does. Refused on
    /// a folder of another spec or shard; a new or empty --out is flown from the start.
    #[arg(long)]
    pub resume: bool,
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
    /// How the flights are named and what the mode `brought` flies.
    #[command(flatten)]
    pub flights: FlightFlags,
}

/// The flags a campaign and its lone flight (`cosim campaign flight`) share: how their
/// flights' run ids begin and what the mode `brought` flies.
#[derive(Args, Debug, Clone)]
pub struct FlightFlags {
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
    /// How the flights are named and what the mode `brought` flies.
    #[command(flatten)]
    pub flights: FlightFlags,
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
    /// Merge even when shards or flights are missing (campaign.json then says which); without
    /// it such a merge is refused.
    #[arg(long)]
    pub partial: bool,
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
    resolve_shard_said(flag, env).map(|(s, _)| s)
}

/// [`resolve_shard`], with the sentence that says where a shard taken from the environment
/// came from (`shard 6 of 100, from SLURM_ARRAY_TASK_ID=5 of SLURM_ARRAY_TASK_COUNT=100`).
/// Its errors say in words which variables are set, to what, and what is wrong.
pub fn resolve_shard_said(
    flag: Option<Shard>,
    env: impl Fn(&str) -> Option<String>,
) -> Result<(Shard, Option<String>), CampaignError> {
    if let Some(s) = flag {
        return Ok((s, None));
    }
    let num = |var: &str| -> Result<Option<u64>, CampaignError> {
        env(var)
            .map(|v| {
                v.trim().parse::<u64>().map_err(|_| {
                    CampaignError::Usage(format!(
                        "--shard: {var}={v:?} is not a non-negative integer; give --shard K/N"
                    ))
                })
            })
            .transpose()
    };
    let usage = |m: String| CampaignError::Usage(format!("--shard: {m}; give --shard K/N"));
    let (index0, n, from) = match (num("SLURM_ARRAY_TASK_ID")?, num("JOB_COMPLETION_INDEX")?) {
        (Some(id), _) => {
            let min = num("SLURM_ARRAY_TASK_MIN")?;
            let Some(count) = num("SLURM_ARRAY_TASK_COUNT")? else {
                return Err(usage(format!(
                    "SLURM_ARRAY_TASK_ID={id} is set but SLURM_ARRAY_TASK_COUNT is not, so the number of shards is unknown"
                )));
            };
            let from = match min {
                Some(m) => format!(
                    "SLURM_ARRAY_TASK_ID={id} minus SLURM_ARRAY_TASK_MIN={m} of SLURM_ARRAY_TASK_COUNT={count}"
                ),
                None => format!("SLURM_ARRAY_TASK_ID={id} of SLURM_ARRAY_TASK_COUNT={count}"),
            };
            let Some(i) = id.checked_sub(min.unwrap_or(0)) else {
                return Err(usage(format!(
                    "{from}: the task id is below the array's first"
                )));
            };
            (i, count, from)
        }
        (None, Some(idx)) => {
            let Some(count) = num(K8S_COUNT_VAR)? else {
                return Err(usage(format!(
                    "JOB_COMPLETION_INDEX={idx} is set but {K8S_COUNT_VAR} is not (set it to the Job's completions), so the number of shards is unknown"
                )));
            };
            (
                idx,
                count,
                format!("JOB_COMPLETION_INDEX={idx} of {K8S_COUNT_VAR}={count}"),
            )
        }
        (None, None) => {
            for var in ["SLURM_ARRAY_TASK_COUNT", K8S_COUNT_VAR] {
                if let Some(v) = env(var) {
                    return Err(usage(format!(
                        "no shard index: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set, but {var}={v} is"
                    )));
                }
            }
            return Ok((Shard::ALL, None));
        }
    };
    if n == 0 || n > MAX_SHARDS {
        return Err(usage(format!(
            "from {from}: {n} shards is not a number of shards in [1, {MAX_SHARDS}]"
        )));
    }
    if index0 >= n {
        return Err(usage(format!(
            "from {from}: index {index0} is not below the {n} shards (indices 0 to {})",
            n - 1
        )));
    }
    let shard = Shard { k: index0 + 1, n };
    Ok((
        shard,
        Some(format!("shard {} of {n}, from {from}", shard.k)),
    ))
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
        let said = |pairs| match resolve_shard_said(None, env(pairs)) {
            Ok((_, m)) => m.unwrap_or_default(),
            Err(e) => e.to_string(),
        };
        assert_eq!(
            said(&[
                ("SLURM_ARRAY_TASK_ID", "5"),
                ("SLURM_ARRAY_TASK_COUNT", "100")
            ]),
            "shard 6 of 100, from SLURM_ARRAY_TASK_ID=5 of SLURM_ARRAY_TASK_COUNT=100"
        );
        assert_eq!(
            said(&[("COSIM_SHARD_COUNT", "4")]),
            "--shard: no shard index: neither SLURM_ARRAY_TASK_ID nor JOB_COMPLETION_INDEX is set, but COSIM_SHARD_COUNT=4 is; give --shard K/N"
        );
        for bad in [
            said(&[("SLURM_ARRAY_TASK_ID", "5")]),
            said(&[("JOB_COMPLETION_INDEX", "4"), ("COSIM_SHARD_COUNT", "4")]),
        ] {
            assert!(!bad.contains("Some(") && !bad.contains("None"), "{bad}");
            assert!(bad.contains("=4") || bad.contains("=5"), "{bad}");
        }
        let flag = Shard { k: 1, n: 3 };
        let bad_env = env(&[("SLURM_ARRAY_TASK_ID", "x")]);
        assert_eq!(resolve_shard(Some(flag), bad_env).unwrap(), flag);
    }
}
