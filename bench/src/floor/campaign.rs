//! The same spec flown by `cosim campaign SPEC --out DIR --jobs J [--engine E]`: the command's
//! wall time, its `shard.json` (the shard's own flights/s and the engine that flew them) and
//! its `rows.csv`.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cosim::campaign::row::{Row, read_csv};
use cosim::campaign::shard::ShardRecord;

/// What keeps the campaign's figures from being read.
#[derive(Debug, thiserror::Error)]
pub enum CampaignRunError {
    /// `cosim` could not be started.
    #[error("cannot start {}: {source}", cosim.display())]
    Start {
        /// The binary.
        cosim: PathBuf,
        /// The error.
        source: std::io::Error,
    },
    /// The campaign ended with a non-zero status (a flight failed, a bad spec, a signal).
    #[error("cosim campaign ended with {status}; its last lines:\n{tail}")]
    Failed {
        /// Its exit status.
        status: std::process::ExitStatus,
        /// The last lines of its standard error.
        tail: String,
    },
    /// `shard.json` missing or not a shard record.
    #[error("{}: {detail}", path.display())]
    Record {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// `rows.csv` missing or not a campaign's rows.
    #[error(transparent)]
    Rows(#[from] cosim::campaign::CampaignError),
}

/// A campaign's run.
#[derive(Debug, Clone)]
pub struct CampaignRun {
    /// Wall time of the whole command (spec check, workers, flights, merge, plots).
    pub wall: Duration,
    /// Its `shard.json`: `wall_s` runs from before the workers start to the last row.
    pub record: ShardRecord,
    /// Its rows, sorted by index and mode.
    pub rows: Vec<Row>,
    /// CPU time (user + system) of the command and every process it started and reaped
    /// (workers, their plant, guidance and monitor).
    pub cpu: Duration,
}

impl CampaignRun {
    /// Rows per second of the whole command.
    pub fn command_flights_per_s(&self) -> f64 {
        super::per_second(self.rows.len(), self.wall)
    }
}

/// Flies `spec` with `cosim campaign` (`cosim` is the binary) into `out` (emptied first),
/// `jobs` flights at once, with `--engine engine` (`None`: the command's default), and reads
/// its results.
pub fn fly_campaign(
    cosim: &Path,
    spec: &Path,
    out: &Path,
    jobs: usize,
    engine: Option<&str>,
) -> Result<CampaignRun, CampaignRunError> {
    let (start, cpu0) = (Instant::now(), children_cpu());
    let mut cmd = Command::new(cosim);
    cmd.arg("campaign")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .arg("--jobs")
        .arg(jobs.to_string())
        .arg("--overwrite");
    if let Some(e) = engine {
        cmd.args(["--engine", e]);
    }
    let output = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .map_err(|source| CampaignRunError::Start {
            cosim: cosim.to_path_buf(),
            source,
        })?;
    let (wall, cpu) = (start.elapsed(), children_cpu().saturating_sub(cpu0));
    if !output.status.success() {
        let text = String::from_utf8_lossy(&output.stderr);
        let lines: Vec<&str> = text.lines().collect();
        let tail = lines[lines.len().saturating_sub(10)..].join("\n");
        return Err(CampaignRunError::Failed {
            status: output.status,
            tail,
        });
    }
    let path = out.join("shard.json");
    let record: ShardRecord = std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        .map_err(|detail| CampaignRunError::Record {
            path: path.clone(),
            detail,
        })?;
    let (_, rows) = read_csv(&out.join("rows.csv"))?;
    Ok(CampaignRun {
        wall,
        record,
        rows,
        cpu,
    })
}

/// CPU time (user + system) of this process's finished and reaped descendants so far.
fn children_cpu() -> Duration {
    // SAFETY: getrusage fills the zeroed struct it is given; on a failure it stays zeroed.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    let t = |v: libc::timeval| Duration::new(v.tv_sec as u64, v.tv_usec as u32 * 1000);
    t(u.ru_utime) + t(u.ru_stime)
}
