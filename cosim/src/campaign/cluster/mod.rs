//! `cosim campaign slurm` and `cosim campaign k8s`: a campaign's Slurm batch scripts (and
//! their submission) and its Kubernetes manifests, from the pure writers of
//! [`slurm`] and [`k8s`].
//!
//! Exit status of `cosim campaign slurm`: 0 when the scripts are written (and, with
//! `--submit`, both jobs submitted); 2 for a bad flag, spec or output folder (nothing is
//! written); 1 when sbatch is missing (nothing is written) or refuses a job (the scripts stay;
//! an array job already submitted is named so that it can be cancelled). `cosim campaign
//! k8s`: 0, or 2 for a bad flag or spec (nothing is printed).

pub mod error;
pub mod k8s;
pub mod slurm;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

use k8s::{K8sCmd, K8sPlan, merge_manifest, shards_manifest};
use slurm::{
    ARRAY_SCRIPT, MERGE_SCRIPT, SUBMIT_SCRIPT, SlurmCmd, SlurmPlan, dependency_flag, parse_job_id,
    write_scripts,
};

pub use error::{ClusterError, SbatchError, SubmitError};

/// The spec's number of flights and its text; the mode `brought` and a program
/// (`guidance_exec`, the flag or the spec's key) go together, and the engine (the flag's,
/// else the spec's) can fly the spec.
fn spec_flights(
    path: &Path,
    guidance_exec: Option<&str>,
    engine: Option<crate::campaign::engine::Engine>,
) -> Result<(u64, String), ClusterError> {
    let spec = crate::campaign::spec::CampaignSpec::load(path)?;
    crate::campaign::mode::brought_line(&spec, guidance_exec)?;
    crate::campaign::engine::resolve(engine, &spec, false)
        .map_err(|e| ClusterError::Engine(e.to_string()))?;
    let text = std::fs::read_to_string(path).map_err(|source| ClusterError::SpecRead {
        path: path.to_path_buf(),
        source,
    })?;
    Ok((spec.flights, text))
}

/// `cosim campaign slurm`.
pub fn slurm(cmd: &SlurmCmd) -> Result<u8, ClusterError> {
    let (plan, out) = slurm_plan(cmd)?;
    let sbatch = if cmd.submit {
        Some(on_path("sbatch").ok_or(ClusterError::NoSbatch)?)
    } else {
        None
    };
    crate::run::outdir::prepare(&out, cmd.overwrite)?;
    let dir = out.join("slurm");
    // Slurm does not create the folder of a job's --output: a missing one fails the job
    // without a log.
    let made = ["logs", "shards"]
        .iter()
        .try_for_each(|d| std::fs::create_dir_all(out.join(d)))
        .and_then(|()| write_scripts(&plan, &dir));
    made.map_err(|source| ClusterError::WriteInto {
        out: out.clone(),
        source,
    })?;
    println!(
        "wrote {} ({} array tasks) and {}",
        dir.join(ARRAY_SCRIPT).display(),
        plan.shards,
        dir.join(MERGE_SCRIPT).display()
    );
    match sbatch {
        Some(sbatch) => {
            let (array, merge) = submit(&sbatch, &dir)?;
            println!(
                "submitted: array job {array} ({} tasks), merge job {merge} (after {array} succeeds); the result goes to {}",
                plan.shards,
                out.join("merged").display()
            );
        }
        None => {
            println!(
                "submit them with: bash {}",
                dir.join(SUBMIT_SCRIPT).display()
            );
        }
    }
    Ok(0)
}

/// The validated plan and the absolute campaign folder (nothing written).
fn slurm_plan(cmd: &SlurmCmd) -> Result<(SlurmPlan, PathBuf), ClusterError> {
    let (flights, _) = spec_flights(&cmd.spec, cmd.guidance_exec.as_deref(), cmd.engine)?;
    let spec = std::fs::canonicalize(&cmd.spec).map_err(|source| ClusterError::SpecPath {
        path: cmd.spec.clone(),
        source,
    })?;
    // The nodes may see cosim elsewhere (--cosim-bin), so a given path is made absolute but
    // not required to exist here.
    let cosim = match &cmd.cosim_bin {
        Some(p) => std::path::absolute(p).map_err(ClusterError::CosimBin)?,
        None => std::env::current_exe().map_err(ClusterError::Exe)?,
    };
    let out = std::path::absolute(&cmd.out).map_err(ClusterError::OutPath)?;
    let plan = SlurmPlan::new(cmd, &cosim, &spec, &out, flights)?;
    Ok((plan, out))
}

/// Submits the array, then the merge depending on it; their job ids. The ids are also
/// written to `dir/jobs` (for `squeue -j` and `scancel` later).
fn submit(sbatch: &Path, dir: &Path) -> Result<(u64, u64), SubmitError> {
    let array =
        sbatch_parsable(sbatch, &[], &dir.join(ARRAY_SCRIPT)).map_err(SubmitError::Array)?;
    let merge = sbatch_parsable(sbatch, &[dependency_flag(array)], &dir.join(MERGE_SCRIPT))
        .map_err(|source| SubmitError::Merge { array, source })?;
    let jobs = dir.join("jobs");
    if let Err(e) = std::fs::write(&jobs, format!("array={array}\nmerge={merge}\n")) {
        eprintln!("cosim: warning: cannot write {}: {e}", jobs.display());
    }
    Ok((array, merge))
}

/// `sbatch --parsable [extra] script`: the job id.
fn sbatch_parsable(sbatch: &Path, extra: &[String], script: &Path) -> Result<u64, SbatchError> {
    let out = Command::new(sbatch)
        .arg("--parsable")
        .args(extra)
        .arg(script)
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|source| SbatchError::Run {
            sbatch: sbatch.to_path_buf(),
            source,
        })?;
    if !out.status.success() {
        return Err(SbatchError::Refused {
            script: script.to_path_buf(),
            status: out.status,
            stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        });
    }
    parse_job_id(&String::from_utf8_lossy(&out.stdout)).map_err(SbatchError::JobId)
}

/// The first executable `name` in PATH.
fn on_path(name: &str) -> Option<PathBuf> {
    use std::os::unix::fs::PermissionsExt;
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| {
            std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
        })
}

/// `cosim campaign k8s`: the manifest on stdout.
pub fn k8s(cmd: &K8sCmd) -> Result<u8, ClusterError> {
    let (flights, text) = spec_flights(&cmd.spec, cmd.guidance_exec.as_deref(), cmd.engine)?;
    let plan = K8sPlan::new(cmd, text, flights)?;
    let text = if cmd.merge {
        merge_manifest(&plan)
    } else {
        shards_manifest(&plan)
    };
    let mut stdout = std::io::stdout().lock();
    stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
        .map_err(ClusterError::Manifest)?;
    Ok(0)
}
