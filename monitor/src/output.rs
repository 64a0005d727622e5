//! Writing the run folder: `summary.json`, `hist/<name>.hgrm`, `latency.hlog`. Every file is
//! written to a temporary file in its destination folder and renamed into place, so a reader
//! never sees a half-written file.

use std::fs;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use crate::hist::{
    HGRM_SCALING_RATIO, HGRM_TICKS_PER_HALF_DISTANCE, Histograms, IntervalLogError, interval_log,
    percentile_distribution,
};
use crate::summary::Summary;

/// File name of the summary.
pub const SUMMARY_FILE: &str = "summary.json";
/// Folder of the percentile distribution files.
pub const HIST_DIR: &str = "hist";
/// File name of the interval log.
pub const HLOG_FILE: &str = "latency.hlog";

/// Failure to write an output file.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// An I/O operation on `path` failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The summary could not be serialised.
    #[error("cannot serialise the summary: {0}")]
    Json(#[from] serde_json::Error),
    /// A histogram could not be encoded.
    #[error(transparent)]
    IntervalLog(#[from] IntervalLogError),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        path: path.to_owned(),
        source,
    }
}

/// Writes `bytes` to `path` atomically: a temporary file `.<name>.tmp-<pid>` in the same
/// folder, flushed to disk, then renamed over `path`. On failure the temporary file is
/// removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".to_owned());
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let result = (|| {
        let mut f = fs::File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(bytes).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
        drop(f);
        fs::rename(&tmp, path).map_err(io_err(path))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Writes the outputs of a run into `dir` (created if missing):
///
/// * `summary.json`: `summary`, pretty-printed;
/// * `hist/<name>.hgrm` for every histogram: its percentile distribution in HdrHistogram's
///   `outputPercentileDistribution` format, values in µs (scaling ratio 1000), 5 ticks per
///   half distance;
/// * `latency.hlog`: an HdrHistogram interval log with one interval per histogram, tagged
///   with its name, values in ns, spanning the recording (`summary.recording`).
///
/// The histograms are written first and the summary last, so a `summary.json` present means
/// the whole set is.
pub fn write_outputs(
    dir: &Path,
    summary: &Summary,
    histograms: &Histograms,
) -> Result<(), OutputError> {
    let hist_dir = dir.join(HIST_DIR);
    fs::create_dir_all(&hist_dir).map_err(io_err(&hist_dir))?;
    for (name, h) in histograms.iter() {
        let text = percentile_distribution(h, HGRM_TICKS_PER_HALF_DISTANCE, HGRM_SCALING_RATIO);
        write_atomic(&hist_dir.join(format!("{name}.hgrm")), text.as_bytes())?;
    }
    let started = SystemTime::UNIX_EPOCH
        + Duration::try_from_secs_f64(summary.recording.started_unix_s).unwrap_or_default();
    let duration = Duration::try_from_secs_f64(summary.recording.duration_s).unwrap_or_default();
    let comments = [
        format!("pmpc co-simulation monitor, run {}", summary.run_id),
        format!(
            "scenario {}, mode {}, clock {}; values in ns, Interval_Max in ms",
            summary.scenario,
            summary.mode.as_deref().unwrap_or("unknown"),
            summary.clock
        ),
    ];
    let log = interval_log(histograms, started, duration, &comments)?;
    write_atomic(&dir.join(HLOG_FILE), &log)?;
    let mut json = serde_json::to_vec_pretty(summary)?;
    json.push(b'\n');
    write_atomic(&dir.join(SUMMARY_FILE), &json)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hist::HISTOGRAM_NAMES;
    use crate::summary::tests::{info, recorded};

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("monitor-out-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn writes_every_file_and_leaves_no_temp_file() {
        let dir = temp_dir("all");
        let rec = recorded();
        let summary = Summary::build(&rec, &info(), None);
        write_outputs(&dir, &summary, &rec.histograms).unwrap();
        // Twice: overwriting works too.
        write_outputs(&dir, &summary, &rec.histograms).unwrap();
        let v: serde_json::Value =
            serde_json::from_slice(&fs::read(dir.join(SUMMARY_FILE)).unwrap()).unwrap();
        assert_eq!(v["run_id"], "r-1");
        for name in HISTOGRAM_NAMES {
            let text = fs::read_to_string(dir.join(HIST_DIR).join(format!("{name}.hgrm"))).unwrap();
            assert!(text.starts_with("       Value     Percentile TotalCount 1/(1-Percentile)"));
            assert!(text.contains("#[Buckets = "));
        }
        let log = fs::read_to_string(dir.join(HLOG_FILE)).unwrap();
        assert_eq!(log.matches("\nTag=").count(), HISTOGRAM_NAMES.len());
        let mut leftovers = Vec::new();
        for d in [dir.clone(), dir.join(HIST_DIR)] {
            for e in fs::read_dir(&d).unwrap() {
                let n = e.unwrap().file_name().to_string_lossy().into_owned();
                if n.contains(".tmp-") {
                    leftovers.push(n);
                }
            }
        }
        assert!(leftovers.is_empty(), "{leftovers:?}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn failed_write_removes_the_temp_file() {
        let dir = temp_dir("fail");
        fs::create_dir_all(dir.join("summary.json")).unwrap();
        // Renaming a file over a non-empty directory fails.
        fs::write(dir.join("summary.json").join("x"), b"x").unwrap();
        let err = write_atomic(&dir.join("summary.json"), b"{}").unwrap_err();
        assert!(err.to_string().contains("summary.json"), "{err}");
        let names: Vec<String> = fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["summary.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }
}
