//! cyclictest (Debian package rt-tests) at the plant's period: the OS's wake-up floor.
//!
//! Run with `-v -N`, so every sample is printed in ns (`thread: loop: latency`) and the
//! percentiles are computed here exactly as for the plant, instead of from cyclictest's
//! 1 us histogram buckets.

use std::os::unix::process::CommandExt as _;
use std::process::{Command, Stdio};

use crate::stats::Pct;

/// One cyclictest run.
#[derive(Debug, Clone)]
pub struct CtResult {
    /// The command line, as a shell would take it.
    pub command: String,
    pub stats: Pct,
}

/// Why cyclictest gave no samples.
#[derive(Debug, thiserror::Error)]
pub enum CyclicError {
    /// It could not be started (not installed).
    #[error("cannot run cyclictest ({0}); install it with `apt-get install -y rt-tests`")]
    Run(#[source] std::io::Error),
    /// It failed; the last line of its stderr.
    #[error("`{command}` exited with {status}: {last_line}")]
    Failed {
        /// The command line.
        command: String,
        /// Its exit status.
        status: std::process::ExitStatus,
        /// The last line of its stderr.
        last_line: String,
    },
    /// It printed no samples.
    #[error("`{0}` printed no samples")]
    NoSamples(String),
    /// Its thread did not get the asked SCHED_FIFO priority.
    #[error("`{command}` did not run at priority {priority}")]
    Priority {
        /// The command line.
        command: String,
        /// The priority asked.
        priority: u32,
    },
}

/// Runs `cyclictest -q -l loops -i period_us -t1 -m -v -N [-p prio]`; with `tight_slack` its
/// timer slack is 1 ns (set in the child before exec; the measuring thread inherits it), as
/// the plant sets its own. cyclictest sets its threads' policy to SCHED_FIFO only with `-p`.
pub fn run(
    loops: u64,
    period_us: u64,
    fifo_priority: Option<u32>,
    tight_slack: bool,
) -> Result<CtResult, CyclicError> {
    let mut args: Vec<String> = [
        "-q",
        "-l",
        &loops.to_string(),
        "-i",
        &period_us.to_string(),
        "-t1",
        "-m",
        "-v",
        "-N",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    if let Some(p) = fifo_priority {
        args.extend(["-p".to_string(), p.to_string()]);
    }
    let mut command = format!("cyclictest {}", args.join(" "));
    if tight_slack {
        command = format!("(timer slack 1 ns) {command}");
    }
    let mut cmd = Command::new("cyclictest");
    cmd.args(&args).stdin(Stdio::null());
    if tight_slack {
        // SAFETY: prctl is async-signal-safe; called in the forked child before exec.
        unsafe {
            cmd.pre_exec(|| {
                if libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    let out = cmd.output().map_err(CyclicError::Run)?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(CyclicError::Failed {
            command,
            status: out.status,
            last_line: stderr.trim().lines().last().unwrap_or("").to_string(),
        });
    }
    let samples = parse_verbose(&stdout);
    if samples.is_empty() {
        return Err(CyclicError::NoSamples(command));
    }
    if let Some(p) = fifo_priority {
        // The summary line `T: 0 (pid) P:80 ...` says which priority the thread really got.
        let want = format!("P:{p}");
        if !stdout
            .lines()
            .any(|l| l.starts_with("T:") && l.contains(&want))
        {
            return Err(CyclicError::Priority {
                command,
                priority: p,
            });
        }
    }
    Ok(CtResult {
        command,
        stats: Pct::of_samples(&samples),
    })
}

/// The per-sample lines `   0:   17:   52331` of `-v` output: the third field.
fn parse_verbose(out: &str) -> Vec<u64> {
    out.lines()
        .filter_map(|l| {
            let mut f = l.split(':').map(str::trim);
            let (t, c, v) = (f.next()?, f.next()?, f.next()?);
            if f.next().is_some() {
                return None;
            }
            t.parse::<u32>().ok()?;
            c.parse::<u64>().ok()?;
            v.parse::<u64>().ok()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_verbose_lines_only() {
        let out = "Max CPUs = 2\n# /dev/cpu_dma_latency set to 0us\nThread 0 Interval: 10500\n       0:       0:   68634\n       0:       1:      75\nT: 0 ( 6381) P: 0 I:10000 C:    2 Min:  30671 Act:   73968 Avg:   82167 Max:  929283\n";
        assert_eq!(parse_verbose(out), vec![68634, 75]);
    }
}
