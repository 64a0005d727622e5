//! Helpers of the fault, bad-message and bad-input tests: the real binaries started by hand
//! (so that each can be killed on its own), unique run ids, a scratch folder whose runs are
//! cleaned up on drop, children killed on drop, scenario files, and readers for the run
//! folder's files.
//!
//! The binaries come from [`tests::bins`], which builds them (once per test process) from
//! the current sources into this executable's target folder.

// Shared by the test modules, each of which uses a part of it.
#![allow(dead_code, unused_imports)]

use std::fs;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use shared_types::messages::StateSample;
use shared_types::service::{
    Liveness, RunId, Subscriber, liveness_of, make_node, run_config, run_resource_paths,
    subscriber_for,
};
pub use tests::files::*;
pub use tests::proc::Proc;
pub use tests::scratch::{Done, Scratch, p, run_flags};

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
    /// config file"; and that there were logs to check.
    pub fn assert_quiet_logs(&self) {
        let n = tests::logs::assert_no_iceoryx2_noise(&self.logs);
        assert!(n >= 2, "only {n} log files in {}", self.logs.display());
    }

    /// Starts the three processes, waits for them (each within `limit`) and asserts that
    /// each exited 0.
    pub fn fly_ok(&mut self, limit: Duration) {
        self.start_all();
        self.assert_all_ok(limit);
    }

    /// Waits for the three processes (each within `limit`) and asserts that each exited 0.
    pub fn assert_all_ok(&mut self, limit: Duration) {
        let (p, g, m) = self.wait_all(limit);
        for d in [p, g, m] {
            let d = d.expect("a process of the flight was never started");
            assert!(d.status.success(), "{}", d.show());
        }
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

// What a run leaves in the iceoryx2 folders
// ---------------------------------------------------------------------------------------------

/// Entries of a folder tree (the folder itself not counted).
pub fn count_entries(dir: &Path, depth: usize) -> usize {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return 0;
    };
    let mut n = 0;
    for e in rd.flatten() {
        n += 1;
        if depth > 0 && e.file_type().map(|t| t.is_dir()).unwrap_or(false) {
            n += count_entries(&e.path(), depth - 1);
        }
    }
    n
}

/// The iceoryx2 root of the project's runs.
pub fn ice_root() -> PathBuf {
    shared_types::service::iceoryx2_root()
}

/// Node folders `nodes/<id>/` that are empty (left behind by a node of no run).
pub fn empty_node_dirs() -> usize {
    let Ok(rd) = std::fs::read_dir(ice_root().join("nodes")) else {
        return 0;
    };
    rd.flatten()
        .filter(|e| e.file_type().map(|t| t.is_dir()).unwrap_or(false))
        .filter(|e| {
            std::fs::read_dir(e.path())
                .map(|mut d| d.next().is_none())
                .unwrap_or(false)
        })
        .count()
}

/// A probe node of `run` (the caller keeps it) and its subscriber to the plant's states.
pub fn probe_states(run: &RunId) -> (impl Sized + use<>, Subscriber<StateSample>) {
    let probe = make_node(run, "probe").unwrap();
    let states = subscriber_for::<StateSample>(&probe).unwrap();
    (probe, states)
}

/// The newest tick of the states drained from `sub` (or `seen`).
pub fn newest_tick(sub: &Subscriber<StateSample>, seen: u64) -> u64 {
    let mut t = seen;
    while let Ok(Some(smp)) = sub.receive() {
        t = t.max(smp.payload().tick);
    }
    t
}

/// Waits until the plant's states reach `tick` (or panics after `limit`); returns the newest
/// tick seen.
pub fn wait_for_tick(
    sub: &Subscriber<StateSample>,
    tick: u64,
    limit: Duration,
    f: &mut Flight,
) -> u64 {
    let start = Instant::now();
    let mut seen = 0;
    loop {
        seen = newest_tick(sub, seen);
        if seen >= tick {
            return seen;
        }
        if start.elapsed() > limit {
            let plant = f.plant.as_ref().map(|p| p.stderr_now()).unwrap_or_default();
            panic!(
                "the flight did not reach tick {tick} in {limit:?} (newest {seen}); plant: {plant}"
            );
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}
