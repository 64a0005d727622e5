//! A campaign on a Slurm cluster: the batch scripts of `cosim campaign slurm`, written by pure
//! functions, and their submission.
//!
//! Two scripts: an array job, one task per shard (`--array=0-(N-1)`; task K runs
//! `cosim campaign SPEC --out DIR/shards/K --resume --shard K+1/N`: the folders are named by
//! the task id, cosim's shards are numbered from 1; `--resume` makes a requeued task go on
//! from the flights its first run journaled), and a merge job
//! (`cosim campaign merge DIR/shards/0 .. DIR/shards/N-1 --out DIR/merged`) submitted with
//! `--dependency=afterok:<array job id>`, so that it starts once every task has succeeded and
//! is cancelled (`--kill-on-invalid-dep=yes`) when one failed. Every path in them is absolute
//! (a batch job starts in whatever folder it was submitted from, on another machine) and
//! quoted for the shell; the logs go to DIR/logs, which the caller creates (Slurm does not
//! create the folder of `--output`, and a job whose log cannot be opened fails without a word).

use std::path::{Path, PathBuf};

use clap::Args;

/// Default `--time` of both jobs.
pub const DEFAULT_TIME: &str = "01:00:00";
/// Default `--cpus-per-task` of the array's tasks (the shard's `--jobs`).
pub const DEFAULT_CPUS: u32 = 2;
/// Largest `--cpus-per-task` (the shard's largest `--jobs`).
pub const MAX_CPUS: u32 = 64;
/// The array job's script in DIR/slurm.
pub const ARRAY_SCRIPT: &str = "campaign.sbatch";
/// The merge job's script in DIR/slurm.
pub const MERGE_SCRIPT: &str = "merge.sbatch";
/// A script that submits both (for a login node without `cosim campaign slurm --submit`).
pub const SUBMIT_SCRIPT: &str = "submit.sh";

/// Flags of `cosim campaign slurm`.
#[derive(Args, Debug, Clone)]
pub struct SlurmCmd {
    /// The campaign spec (TOML); the jobs read it from its absolute path, so it must be on a
    /// file system the cluster's nodes share.
    #[arg(value_name = "SPEC")]
    pub spec: PathBuf,
    /// Shards: array tasks, each flying its share of the flights: integer in [1, the spec's
    /// number of flights].
    #[arg(long, value_name = "N", value_parser = parse_shards)]
    pub shards: u64,
    /// Campaign folder: slurm/ (the scripts), logs/, shards/<K>/ and merged/ (the result).
    /// Must be empty or new (see --overwrite) and shared with the nodes.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Submit the two jobs with sbatch (the array, then the merge depending on it) and print
    /// their job ids. Without it, the scripts are only written.
    #[arg(long)]
    pub submit: bool,
    /// Slurm partition of both jobs (letters, digits, `_`, `-`, `.`). Default: the cluster's.
    #[arg(long, value_name = "P", value_parser = parse_partition)]
    pub partition: Option<String>,
    /// Wall-time limit of each job, in Slurm's forms: M, M:S, H:M:S, D-H, D-H:M, D-H:M:S.
    #[arg(long, value_name = "T", default_value = DEFAULT_TIME, value_parser = parse_time)]
    pub time: String,
    /// CPUs of each array task (also the shard's --jobs): integer in [1, 64].
    #[arg(long = "cpus-per-task", value_name = "C", default_value_t = DEFAULT_CPUS,
          value_parser = clap::value_parser!(u32).range(1..=MAX_CPUS as i64))]
    pub cpus_per_task: u32,
    /// The cosim executable the jobs run, as the nodes see it. Default: this one.
    #[arg(long = "cosim-bin", value_name = "FILE")]
    pub cosim_bin: Option<PathBuf>,
    /// Empty a non-empty --out folder first.
    #[arg(long)]
    pub overwrite: bool,
    /// The program the mode `brought` flies, "PROGRAM ARGS...", as the nodes see it: passed
    /// on to every shard (it wins over the spec's [campaign] guidance_exec).
    #[arg(long = "guidance-exec", value_name = "\"PROGRAM ARGS...\"")]
    pub guidance_exec: Option<String>,
    /// The shards' engine (`memory`, `processes`), passed on to every shard (it wins over
    /// the spec's [campaign] engine); `memory` only for a lockstep campaign of built-in modes.
    #[arg(long, value_name = "ENGINE", value_parser = crate::campaign::engine::parse_engine_flag)]
    pub engine: Option<crate::campaign::engine::Engine>,
}

/// A script that cannot be written as asked: one line naming the flag, exit status 2.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ScriptError {
    /// `--shards` outside [1, flights].
    #[error(
        "--shards: {shards} is out of range: an integer in [1, {flights}] (the spec's number of flights)"
    )]
    Shards {
        /// The value given.
        shards: u64,
        /// The spec's number of flights.
        flights: u64,
    },
    /// `--parallelism` above `--shards` (Kubernetes).
    #[error("--parallelism: {parallelism} is out of range: an integer in [1, {shards}] (--shards)")]
    Parallelism {
        /// The value given.
        parallelism: u64,
        /// `--shards`.
        shards: u64,
    },
    /// A path that is not absolute, not UTF-8, or holds a character a script line cannot
    /// carry.
    #[error("{flag}: {path}: {why}")]
    Path {
        /// The flag (or argument) that gave the path.
        flag: &'static str,
        /// The path as given.
        path: String,
        /// What is wrong with it.
        why: &'static str,
    },
    /// sbatch's `--parsable` output that is not a job id.
    #[error("sbatch printed {0:?} where a job id was expected")]
    JobId(String),
}

/// Everything the two scripts need, validated by [`SlurmPlan::new`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlurmPlan {
    /// The cosim executable (absolute).
    pub cosim: String,
    /// The spec (absolute).
    pub spec: String,
    /// The campaign folder (absolute).
    pub out: String,
    /// Number of shards (array tasks).
    pub shards: u64,
    /// CPUs per array task.
    pub cpus_per_task: u32,
    /// Wall-time limit, in Slurm's form.
    pub time: String,
    /// Partition, when one is asked for.
    pub partition: Option<String>,
    /// `--guidance-exec`, passed on to the shards.
    pub guidance_exec: Option<String>,
    /// `--engine`, passed on to the shards.
    pub engine: Option<crate::campaign::engine::Engine>,
}

impl SlurmPlan {
    /// Checks `--shards` against the spec's number of flights and the paths (absolute, UTF-8,
    /// no control characters; the campaign folder also without `"` or `\`, for the `#SBATCH
    /// --output` lines).
    pub fn new(
        cmd: &SlurmCmd,
        cosim: &Path,
        spec: &Path,
        out: &Path,
        flights: u64,
    ) -> Result<Self, ScriptError> {
        check_shards(cmd.shards, flights)?;
        let cosim = script_path("--cosim-bin", cosim)?;
        let spec = script_path("SPEC", spec)?;
        let out = script_path("--out", out)?;
        if out.contains(['"', '\\']) {
            return Err(ScriptError::Path {
                flag: "--out",
                path: out,
                why: "an #SBATCH --output path cannot hold `\"` or `\\`; pick another folder",
            });
        }
        Ok(SlurmPlan {
            cosim,
            spec,
            out,
            shards: cmd.shards,
            cpus_per_task: cmd.cpus_per_task,
            time: cmd.time.clone(),
            partition: cmd.partition.clone(),
            guidance_exec: cmd.guidance_exec.clone(),
            engine: cmd.engine,
        })
    }
}

/// `--shards` in [1, flights]: a shard without a flight would write an empty result.
pub fn check_shards(shards: u64, flights: u64) -> Result<(), ScriptError> {
    if shards == 0 || shards > flights {
        return Err(ScriptError::Shards { shards, flights });
    }
    Ok(())
}

/// A path for a script: absolute, UTF-8 and without control characters (a newline would end
/// the script's line).
fn script_path(flag: &'static str, path: &Path) -> Result<String, ScriptError> {
    let Some(s) = path.to_str() else {
        return Err(ScriptError::Path {
            flag,
            path: path.display().to_string(),
            why: "not valid UTF-8",
        });
    };
    if !path.is_absolute() {
        return Err(ScriptError::Path {
            flag,
            path: s.to_string(),
            why: "not an absolute path",
        });
    }
    if s.chars().any(char::is_control) {
        return Err(ScriptError::Path {
            flag,
            path: s.escape_debug().to_string(),
            why: "holds a control character (a newline or a tab)",
        });
    }
    Ok(s.to_string())
}

/// `s` as one shell word: in single quotes, each `'` written `'\''`.
pub fn shell_quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A path for `#SBATCH --output`, in double quotes (sbatch strips them), with `%` doubled
/// (Slurm's file-name patterns); `pattern` adds the job's own `%A`/`%a`/`%j`.
fn output_path(out: &str, pattern: &str) -> String {
    format!("\"{}/logs/{pattern}\"", out.replace('%', "%%"))
}

/// The `#SBATCH` lines both jobs share.
fn common_directives(plan: &SlurmPlan, name: &str, cpus: u32) -> String {
    let mut s = format!(
        "#SBATCH --job-name={name}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --time={}\n",
        plan.time
    );
    if let Some(p) = &plan.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    s
}

/// The array job: task K (0 to N-1) flies shard K+1 of N into DIR/shards/K.
pub fn array_script(plan: &SlurmPlan) -> String {
    let last = plan.shards - 1;
    format!(
        "#!/bin/bash
# Written by `cosim campaign slurm`: the campaign {spec} in {n} shards, one per task of this
# job array; task K (0 to {last}) writes shard K+1/{n} into {out}/shards/K. Submit it, then {merge} with
# --dependency=afterok:<this job's id> (as `cosim campaign slurm --submit` and {submit} do).
#SBATCH --array=0-{last}
{common}#SBATCH --output={log}
set -euo pipefail
cosim={cosim}
spec={spec_q}
out={out_q}
k=${{SLURM_ARRAY_TASK_ID:?this script runs as a task of a Slurm job array: submit it with sbatch}}
exec \"$cosim\" campaign \"$spec\" --out \"$out/shards/$k\" --resume --shard \"$((k + 1))/{n}\" --jobs {cpus}{exec}{engine}
",
        spec = plan.spec,
        n = plan.shards,
        out = plan.out,
        merge = MERGE_SCRIPT,
        submit = SUBMIT_SCRIPT,
        common = common_directives(plan, "cosim-campaign", plan.cpus_per_task),
        log = output_path(&plan.out, "campaign-%A_%a.out"),
        cosim = shell_quote(&plan.cosim),
        spec_q = shell_quote(&plan.spec),
        out_q = shell_quote(&plan.out),
        cpus = plan.cpus_per_task,
        exec = guidance_exec_flag(plan.guidance_exec.as_deref()),
        engine = engine_flag(plan.engine),
    )
}

/// ` --engine NAME` for a shard's command line, or nothing.
pub fn engine_flag(engine: Option<crate::campaign::engine::Engine>) -> String {
    engine.map_or_else(String::new, |e| format!(" --engine {}", e.name()))
}

/// ` --guidance-exec 'LINE'` for a shard's command line, or nothing.
pub fn guidance_exec_flag(line: Option<&str>) -> String {
    line.map_or_else(String::new, |l| {
        format!(" --guidance-exec {}", shell_quote(l))
    })
}

/// The merge job: every shard's folder, in order, merged into DIR/merged. A missing shard is
/// an error naming it (the dependency should make that impossible; a hand submission may not).
pub fn merge_script(plan: &SlurmPlan) -> String {
    format!(
        "#!/bin/bash
# Written by `cosim campaign slurm`: merges the {n} shards of {out}/shards into
# {out}/merged. Submit it with --dependency=afterok:<the array job's id> (see {array}).
{common}#SBATCH --kill-on-invalid-dep=yes
#SBATCH --output={log}
set -euo pipefail
cosim={cosim}
out={out_q}
shards=()
for ((k = 0; k < {n}; k++)); do
    if [ ! -f \"$out/shards/$k/shard.json\" ]; then
        echo \"merge: shard $k of {n} is missing: there is no $out/shards/$k/shard.json\" >&2
        exit 1
    fi
    shards+=(\"$out/shards/$k\")
done
exec \"$cosim\" campaign merge \"${{shards[@]}}\" --out \"$out/merged\"
",
        n = plan.shards,
        out = plan.out,
        array = ARRAY_SCRIPT,
        common = common_directives(plan, "cosim-campaign-merge", 1),
        log = output_path(&plan.out, "merge-%j.out"),
        cosim = shell_quote(&plan.cosim),
        out_q = shell_quote(&plan.out),
    )
}

/// A script that submits both jobs from the folder it lies in and prints their ids.
pub fn submit_script() -> String {
    format!(
        "#!/bin/bash
# Written by `cosim campaign slurm`: submits {ARRAY_SCRIPT}, then {MERGE_SCRIPT} after it.
set -euo pipefail
here=$(cd \"$(dirname \"$0\")\" && pwd)
array=$(sbatch --parsable \"$here/{ARRAY_SCRIPT}\")
array=${{array%%;*}}
merge=$(sbatch --parsable --dependency=afterok:\"$array\" \"$here/{MERGE_SCRIPT}\")
merge=${{merge%%;*}}
echo \"submitted: array job $array, merge job $merge\"
"
    )
}

/// The job id in sbatch's `--parsable` output (`<id>` or `<id>;<cluster>`).
pub fn parse_job_id(stdout: &str) -> Result<u64, ScriptError> {
    let line = stdout.trim();
    let id = line.split(';').next().unwrap_or("");
    id.parse::<u64>()
        .map_err(|_| ScriptError::JobId(line.to_string()))
}

/// The merge job's dependency on the array job: every task of it must succeed.
pub fn dependency_flag(array_job: u64) -> String {
    format!("--dependency=afterok:{array_job}")
}

/// The three scripts, written into `dir` (created when missing) as executable files.
pub fn write_scripts(plan: &SlurmPlan, dir: &Path) -> std::io::Result<[PathBuf; 3]> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::create_dir_all(dir)?;
    let files = [
        (ARRAY_SCRIPT, array_script(plan)),
        (MERGE_SCRIPT, merge_script(plan)),
        (SUBMIT_SCRIPT, submit_script()),
    ];
    let mut paths = files.each_ref().map(|(name, _)| dir.join(name));
    for ((_, text), path) in files.iter().zip(paths.iter_mut()) {
        std::fs::write(&*path, text)?;
        std::fs::set_permissions(&*path, std::fs::Permissions::from_mode(0o755))?;
    }
    Ok(paths)
}

/// Parses `--shards`: a positive integer (its upper bound, the spec's number of flights, is
/// checked by [`check_shards`]).
pub fn parse_shards(s: &str) -> Result<u64, ShardsFlagError> {
    match s.parse::<u64>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(ShardsFlagError(s.to_owned())),
    }
}

/// `--shards` is not a positive integer; holds the value given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected an integer in [1, the spec's number of flights], got {0:?}")]
pub struct ShardsFlagError(pub String);

/// `--partition` is not a Slurm partition name; holds the value given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected 1 to 64 letters, digits, `_`, `-` or `.`, got {0:?}")]
pub struct PartitionError(pub String);

/// `--time` is not one of Slurm's wall-time forms, or is zero; holds the value given.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("expected a wall time as M, M:S, H:M:S, D-H, D-H:M or D-H:M:S (not zero), got {0:?}")]
pub struct WallTimeError(pub String);

/// Parses `--partition`: Slurm's partition names (letters, digits, `_`, `-`, `.`).
pub fn parse_partition(s: &str) -> Result<String, PartitionError> {
    let ok = !s.is_empty()
        && s.len() <= 64
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if ok {
        Ok(s.to_string())
    } else {
        Err(PartitionError(s.to_owned()))
    }
}

/// Parses `--time`: one of Slurm's forms M, M:S, H:M:S, D-H, D-H:M, D-H:M:S, not zero.
pub fn parse_time(s: &str) -> Result<String, WallTimeError> {
    let bad = || WallTimeError(s.to_owned());
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, s),
    };
    let fields: Vec<&str> = rest.split(':').collect();
    let numeric = |f: &str| !f.is_empty() && f.len() <= 6 && f.bytes().all(|b| b.is_ascii_digit());
    let shape_ok = match days {
        Some(d) => numeric(d) && (1..=3).contains(&fields.len()),
        None => (1..=3).contains(&fields.len()),
    };
    if !shape_ok || !fields.iter().all(|f| numeric(f)) {
        return Err(bad());
    }
    let all: Vec<u64> = days
        .into_iter()
        .chain(fields.iter().copied())
        .map(|f| f.parse::<u64>().unwrap_or(0))
        .collect();
    if all.iter().all(|&v| v == 0) {
        return Err(bad());
    }
    Ok(s.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quoting_survives_a_single_quote() {
        assert_eq!(shell_quote("/a b/c'd"), r"'/a b/c'\''d'");
    }

    #[test]
    fn times() {
        for ok in ["30", "90:00", "01:00:00", "2-0", "1-12:30", "1-00:00:01"] {
            assert_eq!(parse_time(ok).as_deref(), Ok(ok), "{ok}");
        }
        for bad in ["", "0", "00:00", "1:2:3:4", "a", "1-", "-1", "1h", "1-2-3"] {
            assert!(parse_time(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn job_ids() {
        assert_eq!(parse_job_id("123\n"), Ok(123));
        assert_eq!(parse_job_id("77;pmpc\n"), Ok(77));
        assert!(parse_job_id("Submitted batch job 5").is_err());
        assert!(parse_job_id("").is_err());
    }
}
