//! Helpers for the tests that spawn the real binaries (`cosim`, `plant`, `guidance`,
//! `monitor`): where the binaries are, unique run ids, a scratch folder that cleans up the
//! runs' iceoryx2 files on drop, child processes that are killed on drop, and readers for the
//! run folder's files.
//!
//! The binaries come from [`tests::bins`], which builds them (once per test executable) from
//! the current sources into this executable's target folder.

#![allow(dead_code)]

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use shared_types::service::{RunId, run_resource_paths};
pub use tests::bins::bin;
pub use tests::scratch::{Done, Scratch, p};

/// The repository's documented thrust-loss scenario file (`scenarios/kT-0.90.toml`), for
/// processes started by hand (which default to the nominal scenario).
pub fn kt090_scenario() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/kT-0.90.toml");
    assert!(p.is_file(), "{} missing", p.display());
    p
}

/// A running child process whose stdout and stderr go to files in a scratch folder. It is
/// killed (SIGKILL) and reaped on drop if it is still running.
pub struct Proc {
    pub name: String,
    args: Vec<String>,
    child: Child,
    stdout: PathBuf,
    stderr: PathBuf,
    started: Instant,
}

impl Proc {
    /// Starts binary `exe` (a binary name, see [`bin`]) with `args`; `name` (unique within `dir`)
    /// names its output files `dir/<name>.stdout` and `dir/<name>.stderr`.
    pub fn spawn(exe: &str, name: &str, args: &[&str], dir: &Path) -> Proc {
        let stdout = dir.join(format!("{name}.stdout"));
        let stderr = dir.join(format!("{name}.stderr"));
        let started = Instant::now();
        let child = Command::new(bin(exe))
            .args(args)
            .stdin(Stdio::null())
            .stdout(File::create(&stdout).unwrap())
            .stderr(File::create(&stderr).unwrap())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {exe}: {e}"));
        Proc {
            name: name.to_owned(),
            args: args.iter().map(|s| s.to_string()).collect(),
            child,
            stdout,
            stderr,
            started,
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Kills the process with SIGKILL (`Child::kill` on Unix) and reaps it.
    pub fn kill9(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Kills it (if it still runs) and returns what it did.
    pub fn stop(&mut self) -> Done {
        self.kill9();
        self.collect(None)
    }

    /// Whether it is still running.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// Waits for the exit; kills it and panics (with its output) after `limit`.
    pub fn wait(&mut self, limit: Duration) -> Done {
        self.wait_or(limit, String::new)
    }

    /// [`Proc::wait`], adding `diagnose()` (called after the kill) to the panic message.
    pub fn wait_or(&mut self, limit: Duration, diagnose: impl FnOnce() -> String) -> Done {
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if self.started.elapsed() > limit {
                self.kill9();
                let done = self.collect(None);
                panic!(
                    "{} {:?} still running after {limit:?}: killed\n{}\n{}",
                    self.name,
                    self.args,
                    done.show(),
                    diagnose()
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        self.collect(Some(status))
    }

    fn collect(&mut self, status: Option<ExitStatus>) -> Done {
        let status = status.unwrap_or_else(|| self.child.wait().unwrap());
        Done {
            name: self.name.clone(),
            status,
            stdout: fs::read_to_string(&self.stdout).unwrap_or_default(),
            stderr: fs::read_to_string(&self.stderr).unwrap_or_default(),
            took: self.started.elapsed(),
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if self.running() {
            self.kill9();
        }
    }
}

/// Starts `cosim run --run-id <run> --out <out> --quiet <extra>`.
pub fn spawn_cosim_run(s: &Scratch, run: &RunId, out: &Path, extra: &[&str]) -> Proc {
    let mut args = vec!["run", "--run-id", run.as_str(), "--out", p(out), "--quiet"];
    args.extend_from_slice(extra);
    Proc::spawn("cosim", &format!("cosim-{run}"), &args, &s.dir)
}

/// Runs `cosim run ...` to its end, asserts success and that the launcher left no iceoryx2
/// file of the run behind.
pub fn cosim_run(s: &Scratch, run: &RunId, out: &Path, extra: &[&str], limit: Duration) -> Done {
    let done = spawn_cosim_run(s, run, out, extra).wait(limit);
    check_cosim_success(&done, run, out);
    done
}

/// The checks after a successful `cosim run`: status 0, the last stdout line names the run
/// folder, the processes' logs (`<out>/<process>.log`) hold no iceoryx2 log output, no
/// iceoryx2 file of the run remains.
pub fn check_cosim_success(done: &Done, run: &RunId, out: &Path) {
    assert!(done.status.success(), "{}", done.show());
    let logs = tests::logs::assert_no_iceoryx2_noise(out);
    assert!(logs >= 3, "{logs} process logs in {}", out.display());
    assert_eq!(
        done.stdout.lines().last(),
        Some(format!("run {run}: {}", out.display()).as_str()),
        "{}",
        done.show()
    );
    assert_no_leftovers(run);
}

pub fn assert_no_leftovers(run: &RunId) {
    let left = run_resource_paths(run);
    assert!(left.is_empty(), "run {run} left files behind: {left:?}");
}

pub fn read(path: &Path) -> String {
    fs::read_to_string(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()))
}

pub fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&read(path))
        .unwrap_or_else(|e| panic!("{} is not JSON: {e}", path.display()))
}

/// A number of a JSON document at a `/`-separated pointer; panics with the document when it
/// is missing or not a number.
pub fn num(v: &serde_json::Value, pointer: &str) -> f64 {
    v.pointer(pointer)
        .and_then(|x| x.as_f64())
        .unwrap_or_else(|| panic!("{pointer} missing or not a number in {v:#}"))
}

/// An unsigned integer of a JSON document at a pointer.
pub fn uint(v: &serde_json::Value, pointer: &str) -> u64 {
    v.pointer(pointer)
        .and_then(|x| x.as_u64())
        .unwrap_or_else(|| panic!("{pointer} missing or not an unsigned integer in {v:#}"))
}

/// A comma-separated file with a header line (the run folder's files have no quoting).
pub struct Csv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    pub fn load(path: &Path) -> Csv {
        let text = read(path);
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap_or_else(|| panic!("{} is empty", path.display()))
            .split(',')
            .map(str::to_owned)
            .collect();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(str::to_owned).collect::<Vec<_>>())
            .collect();
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(
                r.len(),
                header.len(),
                "{} row {i} has {} fields, the header {}",
                path.display(),
                r.len(),
                header.len()
            );
        }
        Csv { header, rows }
    }

    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

    /// Column `name` parsed as integers.
    pub fn ints(&self, name: &str) -> Vec<i64> {
        let c = self.col(name);
        self.rows
            .iter()
            .map(|r| {
                r[c].parse()
                    .unwrap_or_else(|e| panic!("{name} = {:?}: {e}", r[c]))
            })
            .collect()
    }
}

/// The histograms `summary.json` always holds (docs/monitor.md).
pub const HISTOGRAMS: [&str; 10] = [
    "wake_lateness",
    "state_to_guidance",
    "compute",
    "compute_predict",
    "compute_linearize",
    "compute_solve",
    "command_to_plant",
    "end_to_end",
    "deadline_slack",
    "deadline_overrun",
];

/// Every `latency_ns.<name>` of a summary has `count`, `p50`, `p90`, `p99`, `p999`, `max`
/// (non-negative integers) with `p50 <= p90 <= p99 <= p999 <= max`; all documented
/// histograms are present. Returns a printable table.
pub fn check_latency(summary: &serde_json::Value, what: &str) -> String {
    let lat = summary["latency_ns"]
        .as_object()
        .unwrap_or_else(|| panic!("{what}: no latency_ns object in {summary:#}"));
    for name in HISTOGRAMS {
        assert!(lat.contains_key(name), "{what}: latency_ns.{name} missing");
    }
    let mut table = format!(
        "{what}: {:<18} {:>7} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
        "latency (us)", "count", "p50", "p90", "p99", "p999", "max"
    );
    for (name, h) in lat {
        let get = |f: &str| {
            h.get(f).and_then(|x| x.as_u64()).unwrap_or_else(|| {
                panic!("{what}: latency_ns.{name}.{f} missing or not a u64: {h}")
            })
        };
        let count = get("count");
        let q = [get("p50"), get("p90"), get("p99"), get("p999"), get("max")];
        assert!(
            q.windows(2).all(|w| w[0] <= w[1]),
            "{what}: latency_ns.{name} not ordered (p50 p90 p99 p999 max = {q:?})"
        );
        if count == 0 {
            assert_eq!(q, [0; 5], "{what}: empty latency_ns.{name} not all zeros");
        }
        table += &format!(
            "{what}: {name:<18} {count:>7} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>10.1}\n",
            q[0] as f64 / 1e3,
            q[1] as f64 / 1e3,
            q[2] as f64 / 1e3,
            q[3] as f64 / 1e3,
            q[4] as f64 / 1e3
        );
    }
    table
}

/// Polls until `cond` holds or `limit` passes; returns whether it held.
pub fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    cond()
}
