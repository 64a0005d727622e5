//! Helpers of the fault, bad-message and bad-input tests: the real binaries started by hand
//! (so that each can be killed on its own), unique run ids, a scratch folder whose runs are
//! cleaned up on drop, children killed on drop, scenario files, and readers for the run
//! folder's files.
//!
//! The binaries come from [`tests::bins`], which builds them (once per test executable) from
//! the current sources into this executable's target folder.

#![allow(dead_code)]

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use shared_types::service::{Liveness, RunId, liveness_of, run_config, run_resource_paths};
pub use tests::bins::bin;
pub use tests::scratch::{Done, Scratch, p};

static SPAWNED: AtomicUsize = AtomicUsize::new(0);

/// A child process whose stdout and stderr go to files (no pipe can fill up); killed
/// (SIGKILL) on drop if it still runs.
pub struct Proc {
    pub name: String,
    child: Child,
    out: PathBuf,
    err: PathBuf,
    start: Instant,
    done: Option<ExitStatus>,
}

impl Proc {
    /// Starts `bin_name` (a workspace binary) with `args`; its output files go to `dir`.
    pub fn spawn(name: &str, bin_name: &str, args: &[&str], dir: &Path) -> Proc {
        let exe = bin(bin_name);
        let n = SPAWNED.fetch_add(1, Ordering::Relaxed);
        let out = dir.join(format!(".{name}-{n}.stdout"));
        let err = dir.join(format!(".{name}-{n}.stderr"));
        let mut cmd = Command::new(&exe);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(File::create(&out).unwrap())
            .stderr(File::create(&err).unwrap());
        let start = Instant::now();
        let child = loop {
            match cmd.spawn() {
                Ok(c) => break c,
                // ETXTBSY: an executable still open for writing in a concurrently forked
                // process.
                Err(e)
                    if e.raw_os_error() == Some(26) && start.elapsed() < Duration::from_secs(2) =>
                {
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(e) => panic!("cannot start {}: {e}", exe.display()),
            }
        };
        Proc {
            name: name.to_owned(),
            child,
            out,
            err,
            start,
            done: None,
        }
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// SIGKILL (if it still runs) and reap.
    pub fn kill9(&mut self) {
        if self.done.is_none() {
            let _ = self.child.kill();
            self.done = self.child.wait().ok();
        }
    }

    /// Whether it is still running.
    pub fn running(&mut self) -> bool {
        if self.done.is_some() {
            return false;
        }
        match self.child.try_wait() {
            Ok(Some(s)) => {
                self.done = Some(s);
                false
            }
            _ => true,
        }
    }

    /// The stderr written so far.
    pub fn stderr_now(&self) -> String {
        fs::read_to_string(&self.err).unwrap_or_default()
    }

    /// Waits for the exit (killing it after `limit`, which fails the test) and returns what
    /// it did.
    pub fn wait(&mut self, limit: Duration) -> Done {
        let status = loop {
            if let Some(s) = self.done {
                break s;
            }
            if let Some(s) = self.child.try_wait().unwrap() {
                self.done = Some(s);
                break s;
            }
            if self.start.elapsed() > limit {
                self.kill9();
                panic!(
                    "{} still running after {limit:?}: killed\n--- stderr\n{}",
                    self.name,
                    self.stderr_now()
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        Done {
            name: self.name.clone(),
            status,
            stdout: fs::read_to_string(&self.out).unwrap_or_default(),
            stderr: fs::read_to_string(&self.err).unwrap_or_default(),
            took: self.start.elapsed(),
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill9();
    }
}

/// Clock flag values.
pub const LOCKSTEP: &str = "lockstep";
pub const REALTIME: &str = "realtime";

/// The three processes of one flight, started by hand in the order the launcher uses
/// (monitor, guidance, then the plant once the guidance has written `reference.json`).
pub struct Flight {
    pub run: RunId,
    pub out: PathBuf,
    pub scenario: PathBuf,
    pub clock: &'static str,
    pub mode: &'static str,
    pub monitor: Option<Proc>,
    pub guidance: Option<Proc>,
    pub plant: Option<Proc>,
    /// Process-log folder.
    pub logs: PathBuf,
    /// Flags added to [`Flight::common`] (e.g. a short `--timeout-s`).
    pub extra: Vec<String>,
}

impl Flight {
    /// The common flags of the run.
    pub fn common(&self) -> Vec<String> {
        vec![
            "--run-id".into(),
            self.run.as_str().into(),
            "--out".into(),
            p(&self.out).into(),
            "--scenario".into(),
            p(&self.scenario).into(),
            "--clock".into(),
            self.clock.into(),
        ]
        .into_iter()
        .chain(self.extra.iter().cloned())
        .collect()
    }

    /// A flight not started yet.
    pub fn new(
        s: &mut Scratch,
        tag: &str,
        scenario: &Path,
        clock: &'static str,
        mode: &'static str,
    ) -> Flight {
        let run = s.run(tag);
        let out = s.path(tag);
        let logs = s.path(&format!("{tag}-logs"));
        fs::create_dir_all(&logs).unwrap();
        Flight {
            run,
            out,
            scenario: scenario.to_owned(),
            clock,
            mode,
            monitor: None,
            guidance: None,
            plant: None,
            logs,
            extra: Vec::new(),
        }
    }

    pub fn start_monitor(&mut self) {
        let mut a = self.common();
        a.push("--quiet".into());
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        self.monitor = Some(Proc::spawn("monitor", "monitor", &a, &self.logs));
    }

    /// Starts a guidance (also a restarted one) and returns when it wrote `reference.json`
    /// (it subscribes before), or panics after `limit`.
    pub fn start_guidance(&mut self, limit: Duration) -> Proc {
        let ready = self.out.join("reference.json");
        let _ = fs::remove_file(&ready);
        let mut a = self.common();
        a.extend(["--mode".into(), self.mode.into()]);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let mut g = Proc::spawn("guidance", "guidance", &a, &self.logs);
        let start = Instant::now();
        while !ready.is_file() {
            assert!(
                g.running(),
                "guidance exited before it was ready: {}",
                g.wait(limit).show()
            );
            assert!(
                start.elapsed() < limit,
                "guidance not ready after {limit:?}: {}",
                g.stderr_now()
            );
            std::thread::sleep(Duration::from_millis(2));
        }
        g
    }

    pub fn start_plant(&mut self) {
        let a = self.common();
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        self.plant = Some(Proc::spawn("plant", "plant", &a, &self.logs));
    }

    /// Waits until the monitor's node is alive, plus 20 ms for its four subscribers.
    pub fn wait_monitor_ready(&mut self, limit: Duration) {
        let config = run_config(&self.run);
        let start = Instant::now();
        while liveness_of(&config, ["monitor"]) != Some([Liveness::Alive]) {
            let m = self.monitor.as_mut().expect("no monitor started");
            assert!(m.running(), "monitor exited: {}", m.wait(limit).show());
            assert!(start.elapsed() < limit, "monitor not up after {limit:?}");
            std::thread::sleep(Duration::from_millis(2));
        }
        std::thread::sleep(Duration::from_millis(20));
    }

    /// Monitor, guidance, plant.
    pub fn start_all(&mut self) {
        self.start_monitor();
        // The monitor subscribes first so that it sees the first state.
        self.wait_monitor_ready(Duration::from_secs(20));
        let g = self.start_guidance(Duration::from_secs(30));
        self.guidance = Some(g);
        self.start_plant();
    }

    /// Asserts that no process log of the flight (`.<process>-<n>.stderr`/`.stdout` in
    /// [`Flight::logs`]) holds iceoryx2 log output: no warning, no `Debug` dump, no "No
    /// config file" (issue 11); and that there were logs to check.
    pub fn assert_quiet_logs(&self) {
        let n = tests::logs::assert_no_iceoryx2_noise(&self.logs);
        assert!(n >= 2, "only {n} log files in {}", self.logs.display());
    }

    /// Waits for every process still held.
    pub fn wait_all(&mut self, limit: Duration) -> (Option<Done>, Option<Done>, Option<Done>) {
        let w = |p: &mut Option<Proc>| p.as_mut().map(|p| p.wait(limit));
        let plant = w(&mut self.plant);
        let guidance = w(&mut self.guidance);
        let monitor = w(&mut self.monitor);
        (plant, guidance, monitor)
    }
}

/// A CSV file: header and rows of strings.
pub struct Csv {
    pub header: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Csv {
    pub fn load(path: &Path) -> Csv {
        let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let mut lines = text.lines();
        let header = lines
            .next()
            .unwrap_or_else(|| panic!("{} is empty", path.display()))
            .split(',')
            .map(str::to_owned)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(str::to_owned).collect())
            .collect();
        Csv { header, rows }
    }

    pub fn col(&self, name: &str) -> usize {
        self.header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {:?}", self.header))
    }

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

    pub fn floats(&self, name: &str) -> Vec<f64> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c].parse().unwrap()).collect()
    }

    /// The rows without the given columns (e.g. wall-clock timings).
    pub fn without(&self, drop: &[&str]) -> Vec<Vec<String>> {
        let idx: Vec<usize> = drop.iter().map(|c| self.col(c)).collect();
        self.rows
            .iter()
            .map(|r| {
                r.iter()
                    .enumerate()
                    .filter(|(i, _)| !idx.contains(i))
                    .map(|(_, v)| v.clone())
                    .collect()
            })
            .collect()
    }
}

pub fn read_json(path: &Path) -> serde_json::Value {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

pub fn uint(v: &serde_json::Value, ptr: &str) -> u64 {
    v.pointer(ptr)
        .and_then(serde_json::Value::as_u64)
        .unwrap_or_else(|| panic!("{ptr} missing or not an unsigned integer in {v:#}"))
}

pub fn num(v: &serde_json::Value, ptr: &str) -> f64 {
    v.pointer(ptr)
        .and_then(serde_json::Value::as_f64)
        .unwrap_or_else(|| panic!("{ptr} missing or not a number in {v:#}"))
}

/// Checks the plant's own files of a flight that reached cut-off: `plant.json` complete,
/// `trajectory.csv` with every tick 0..=N and only the last row marked last, `ticks.csv`
/// with every tick 0..N. Returns (`plant.json`, trajectory).
pub fn check_plant_files(out: &Path) -> (serde_json::Value, Csv) {
    let pj = read_json(&out.join("plant.json"));
    assert_eq!(pj["complete"], true, "{pj:#}");
    let n = uint(&pj, "/ticks");
    let traj = Csv::load(&out.join("trajectory.csv"));
    assert_eq!(
        traj.ints("tick"),
        (0..=n as i64).collect::<Vec<_>>(),
        "trajectory.csv does not hold every tick 0..={n}"
    );
    let last = traj.ints("last");
    assert_eq!(last.last(), Some(&1), "last row not marked last");
    assert!(last[..last.len() - 1].iter().all(|&l| l == 0));
    let ticks = Csv::load(&out.join("ticks.csv"));
    assert_eq!(
        ticks.ints("tick"),
        (0..n as i64).collect::<Vec<_>>(),
        "ticks.csv does not hold every tick 0..{n}"
    );
    (pj, traj)
}

/// The files of a run left in `/dev/shm` and the iceoryx2 root.
pub fn leftovers(run: &RunId) -> Vec<PathBuf> {
    run_resource_paths(run)
}

/// A small deterministic generator (xorshift64*), for reproducible "random" ticks.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed.max(1))
    }

    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }

    /// Uniform in `lo..hi`.
    pub fn range(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next_u64() % (hi - lo)
    }
}

/// A scenario body: the thrust-loss case `kT` with `extra` TOML appended.
pub fn scenario_kt(name: &str, kt: f64, extra: &str) -> String {
    format!("name = \"{name}\"\n{extra}\n[perturbation]\nkT = {kt:?}\n")
}
