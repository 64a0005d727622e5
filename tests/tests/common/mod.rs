//! Helpers for the tests that spawn the real binaries (`cosim`, `plant`, `guidance`,
//! `monitor`): where the binaries are, unique run ids, a scratch folder that cleans up the
//! runs' iceoryx2 files on drop, child processes that are killed on drop, and readers for the
//! run folder's files.
//!
//! The binaries come from [`tests::bins`], which builds them (once per test process) from
//! the current sources into this executable's target folder.

// Shared by the test modules, each of which uses a part of it.
#![allow(dead_code, unused_imports)]

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use shared_types::service::{RunId, run_resource_paths};
pub use tests::files::*;
pub use tests::proc::Proc;
pub use tests::scratch::{Done, Scratch, p, run_flags};

/// The repository's documented thrust-loss scenario file (`scenarios/kT-0.90.toml`), for
/// processes started by hand (which default to the nominal scenario).
pub fn kt090_scenario() -> PathBuf {
    tests::scenarios::kt090()
}

/// The repository's short scenario ([`tests::scenarios::short_burn`]).
pub fn short_scenario() -> PathBuf {
    tests::scenarios::short_burn()
}

/// Starts `cosim run --run-id <run> --out <out> --quiet <extra>`.
pub fn spawn_cosim_run(s: &Scratch, run: &RunId, out: &Path, extra: &[&str]) -> Proc {
    spawn_cosim(s, run, out, &[&["--quiet"], extra].concat())
}

fn spawn_cosim(s: &Scratch, run: &RunId, out: &Path, extra: &[&str]) -> Proc {
    let mut args = vec!["run", "--run-id", run.as_str(), "--out", p(out)];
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

/// A lockstep `cosim run` of `scenario` without plots and with `extra` flags, into the
/// scratch folder `tag`; asserts success (as [`cosim_run`]) and returns the folder.
pub fn fly_lockstep(
    s: &mut Scratch,
    tag: &str,
    scenario: &Path,
    extra: &[&str],
    limit: Duration,
) -> PathBuf {
    let (run, out) = (s.run(tag), s.path(tag));
    let mut args = vec![
        "--clock",
        "lockstep",
        "--no-plots",
        "--scenario",
        p(scenario),
    ];
    args.extend_from_slice(extra);
    cosim_run(s, &run, &out, &args, limit);
    out
}

/// Asserts that the flights in `a` and `b` wrote the same `trajectory.csv`, byte for byte,
/// and not a short one; `what` names `b` in the message.
pub fn assert_same_trajectory(a: &Path, b: &Path, what: &str) {
    let ta = std::fs::read(a.join("trajectory.csv")).expect("trajectory.csv");
    let tb = std::fs::read(b.join("trajectory.csv")).expect("trajectory.csv");
    assert!(ta.len() > 1000, "a short trajectory");
    assert!(
        ta == tb,
        "{what}'s trajectory.csv ({}) differs from {}",
        b.display(),
        a.display()
    );
}

/// Whether the plant of the run in `out` flew to its cut-off without finding its guidance
/// gone (`plant.json` has no `guidance_gone_at_tick`): a kill meant for mid-flight landed
/// after the flight, as a loaded machine can make a lockstep flight of a second outrun it.
pub fn plant_never_lost_its_guidance(out: &Path) -> bool {
    read_json(&out.join("plant.json"))["guidance_gone_at_tick"].is_null()
}

/// [`cosim_run`] with the monitor's live status line (no `--quiet`).
pub fn cosim_run_with_status(
    s: &Scratch,
    run: &RunId,
    out: &Path,
    extra: &[&str],
    limit: Duration,
) -> Done {
    let done = spawn_cosim(s, run, out, extra).wait(limit);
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

/// The histograms `summary.json` always holds (docs/monitor.md).
pub use monitor::hist::HISTOGRAM_NAMES as HISTOGRAMS;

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

/// The pid of the built-in guidance of run `run` (its command line starts with its run id),
/// looked for in `/proc` every `poll` for at most `limit`; `Duration::ZERO` spins, for a
/// test that must act within a millisecond of the process's start.
pub fn builtin_pid(run: &RunId, limit: Duration, poll: Duration) -> Option<u32> {
    let needle = format!("guidance\0--run-id\0{run}\0");
    let start = Instant::now();
    while start.elapsed() < limit {
        for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
            let cmd = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
            if String::from_utf8_lossy(&cmd).contains(&needle) {
                return e.file_name().to_str().and_then(|n| n.parse().ok());
            }
        }
        if !poll.is_zero() {
            std::thread::sleep(poll);
        }
    }
    None
}
