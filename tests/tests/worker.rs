//! The campaign worker (`cosim::worker::Worker`): one plant, guidance and monitor flying
//! flights back to back over the same iceoryx2 services give, flight by flight, the files of
//! a lone `cosim run` of the same scenario; a peer that dies during a worker flight ends the
//! flight as `cosim run` would, and the worker starts its processes again for the next one.
//!
//! Build the binaries first (`cargo build --release --workspace`; [`tests::bins`] builds them
//! when missing); `cargo test --release -p tests --test integration worker::`.

use crate::common;

use std::path::Path;
use std::time::{Duration, Instant};

use common::*;
use cosim::worker::{FlightSpec, Worker, WorkerOptions};
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ClockMode, Scenario};
use tests::bins::bin;

const LIMIT: Duration = Duration::from_secs(60);

/// Three different scenarios: the built-in thrust loss (kT = 0.90), a stronger one with a
/// loss of alpha effectiveness, and a nominal flight (all three share their reference
/// inputs: the worker's guidance computes the reference once and reuses it).
const SCENARIOS: [(&str, &str); 3] = [
    ("kt090", "name = \"kT-0.90\"\n[perturbation]\nkT = 0.90\n"),
    (
        "kt085",
        "name = \"kT-0.85-loe\"\n[perturbation]\nkT = 0.85\n[perturbation.alpha_fault]\nkind = \"loe\"\nkc = 0.9\n",
    ),
    ("nominal", "name = \"nominal\"\n"),
];

/// The files every flight must give byte for byte as a lone `cosim run` does.
const SAME_BYTES: [&str; 6] = [
    "trajectory.csv",
    "ticks.csv",
    "plant.json",
    "guidance.json",
    "reference.json",
    "scenario.toml",
];

/// Columns of `commands.csv` that hold wall-clock compute times.
const TIMING_COLUMNS: [&str; 3] = ["predict_ns", "linearize_ns", "solve_ns"];

fn options(s: &mut Scratch, tag: &str) -> WorkerOptions {
    let run = s.run(tag);
    WorkerOptions {
        bin_dir: bin("plant")
            .parent()
            .expect("the binaries' folder")
            .to_path_buf(),
        run,
        work_dir: s.path(&format!("{tag}-work")),
        timeout_s: 10.0,
        wake: "event",
    }
}

/// A worker started in a scratch folder of its own, `name`, with the run tag `tag`; the
/// bindings drop in the order the test needs: the worker, its options, then the folder.
fn started(name: &str, tag: &str) -> (Scratch, WorkerOptions, Worker) {
    let mut s = Scratch::new(name);
    let opts = options(&mut s, tag);
    let w = Worker::start(&opts).expect("starting the worker");
    (s, opts, w)
}

fn spec(toml: &str, out: &Path) -> FlightSpec {
    let scenario = Scenario::from_toml_str(toml).expect("a scenario");
    let id = scenario.name.clone();
    FlightSpec::new(
        &id,
        scenario,
        GuidanceMode::Linear,
        ClockMode::Lockstep,
        out.to_path_buf(),
    )
}

/// `commands.csv` without its timing columns.
fn deterministic_commands(path: &Path) -> Vec<Vec<String>> {
    let csv = Csv::load(path);
    let timing: Vec<usize> = TIMING_COLUMNS.iter().map(|c| csv.col(c)).collect();
    std::iter::once(&csv.header)
        .chain(&csv.rows)
        .map(|r| {
            r.iter()
                .enumerate()
                .filter(|(i, _)| !timing.contains(i))
                .map(|(_, v)| v.clone())
                .collect()
        })
        .collect()
}

/// `summary.json` without what is wall time or names the run: the run id, the recording's
/// start and length, the latency histograms.
fn deterministic_summary(dir: &Path) -> serde_json::Value {
    let mut v = read_json(&dir.join("summary.json"));
    let m = v.as_object_mut().expect("summary.json is an object");
    m.remove("run_id");
    m.remove("latency_ns");
    if let Some(r) = m.get_mut("recording").and_then(|r| r.as_object_mut()) {
        r.remove("started_unix_s");
        r.remove("duration_s");
    }
    v
}

/// The JSON pointers at which `a` and `b` differ, with both values.
fn differing_values(
    a: &serde_json::Value,
    b: &serde_json::Value,
    at: &str,
) -> Vec<(String, String, String)> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(ma), Value::Object(mb)) => {
            let mut keys: Vec<&String> = ma.keys().chain(mb.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter()
                .flat_map(|k| {
                    let (va, vb) = (&ma.get(k), &mb.get(k));
                    let here = format!("{at}/{k}");
                    match (va, vb) {
                        (Some(x), Some(y)) => differing_values(x, y, &here),
                        _ => vec![(here, format!("{va:?}"), format!("{vb:?}"))],
                    }
                })
                .collect()
        }
        _ if a == b => Vec::new(),
        _ => vec![(at.to_string(), a.to_string(), b.to_string())],
    }
}

/// Whether the monitor of the flight in `dir` lost messages (a loaded machine: nobody waits
/// for the monitor in lockstep, so its counts are short; such a pair is flown again).
fn lost_messages(dir: &Path) -> bool {
    uint(
        &read_json(&dir.join("summary.json")),
        "/counts/lost_messages",
    ) > 0
}

/// Asserts that the worker flight in `w` has the files of the lone run in `lone`.
fn assert_same_flight(w: &Path, lone: &Path) {
    for f in SAME_BYTES {
        let (a, b) = (read(&w.join(f)), read(&lone.join(f)));
        assert!(
            a == b,
            "{f} differs: worker {} vs lone {}",
            w.display(),
            lone.display()
        );
    }
    assert_eq!(
        deterministic_commands(&w.join("commands.csv")),
        deterministic_commands(&lone.join("commands.csv")),
        "commands.csv"
    );
    let (sw, sl) = (deterministic_summary(w), deterministic_summary(lone));
    assert!(
        sw == sl,
        "summary.json differs (worker {} vs lone {}): {:?}",
        w.display(),
        lone.display(),
        differing_values(&sw, &sl, "")
    );
    let cw = read_json(&w.join("cosim.json"));
    assert_eq!(cw["exit_status"], 0, "{cw:#}");
    assert_eq!(
        cw["restarts"],
        read_json(&lone.join("cosim.json"))["restarts"]
    );
}

/// Three different scenarios flown back to back by one worker, each compared with a lone
/// `cosim run` of its scenario; the worker's processes are the same for all three.
#[test]
fn three_scenarios_back_to_back_equal_lone_runs() {
    let _slot = tests::cpu::lockstep_slot();
    let (mut s, opts, mut w) = started("worker3", "w3");
    let pids = w.pids();
    assert_eq!(pids.len(), 3);
    for (attempt, &(tag, toml)) in SCENARIOS.iter().enumerate() {
        let file = s.scenario(tag, toml);
        let mut tries = 0;
        loop {
            tries += 1;
            let wout = s.path(&format!("{tag}-worker-{tries}"));
            let end = w.fly(&spec(toml, &wout)).expect("a worker flight");
            assert_eq!(end.status, 0, "{tag}: {end:?}");
            assert_eq!(end.out_dir, wout);
            let run = s.run(&format!("l{attempt}-{tries}"));
            let lone = s.path(&format!("{tag}-lone-{tries}"));
            cosim_run(
                &s,
                &run,
                &lone,
                &[
                    "--scenario",
                    p(&file),
                    "--clock",
                    "lockstep",
                    "--mode",
                    "linear",
                    "--no-plots",
                ],
                LIMIT,
            );
            if (lost_messages(&wout) || lost_messages(&lone)) && tries < 3 {
                continue;
            }
            assert_same_flight(&wout, &lone);
            break;
        }
    }
    // The same processes flew every flight (none was restarted).
    assert_eq!(w.pids(), pids);
    assert_eq!(w.starts(), 1);
    // Different scenarios gave different flights (the comparison can fail).
    let t0 = read(&s.path("kt090-worker-1").join("plant.json"));
    let t1 = read(&s.path("kt085-worker-1").join("plant.json"));
    assert_ne!(t0, t1);
    w.stop();
    assert!(w.pids().is_empty());
    assert_no_leftovers(&opts.run);
}

/// A flight order into a folder that is not empty or with a bad scenario is refused before
/// anything is flown, naming what is wrong; the worker flies the next flight.
#[test]
fn bad_flights_are_refused_and_the_worker_goes_on() {
    let _slot = tests::cpu::lockstep_slot();
    let (s, _opts, mut w) = started("workerbad", "wb");
    let full = s.path("full");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::write(full.join("x"), b"").unwrap();
    let e = w.fly(&spec(SCENARIOS[0].1, &full)).unwrap_err();
    assert!(e.to_string().contains("not empty"), "{e}");
    let mut bad = spec(SCENARIOS[0].1, &s.path("bad"));
    bad.scenario.perturbation.k_t = -3.0;
    let e = w.fly(&bad).unwrap_err();
    assert!(e.to_string().contains("kT"), "{e}");
    assert!(!s.path("bad").exists());
    let end = w.fly(&spec(SCENARIOS[0].1, &s.path("ok"))).unwrap();
    assert_eq!(end.status, 0);
    assert_eq!(w.starts(), 1);
}

/// Stops (SIGSTOP) or resumes (SIGCONT) or kills (SIGKILL) a process of the test's worker.
fn signal(pid: u32, sig: i32) {
    // SAFETY: a plain kill(2) on a pid of this test's own child.
    let r = unsafe { libc::kill(pid as libc::pid_t, sig) };
    assert_eq!(r, 0, "kill({pid}, {sig})");
}

/// The guidance killed in the middle of a worker flight: the lockstep plant flies on with the
/// last profile (as under `cosim run`), so the flight is complete with status 4; the worker
/// then starts new processes, and the next flight is a normal one again (status 0, the files
/// of a lone run).
#[test]
fn a_guidance_killed_mid_flight_gives_status_4_and_a_fresh_worker() {
    let _slot = tests::cpu::lockstep_slot();
    let (s, opts, mut w) = started("workerdeath", "wd");
    let toml = SCENARIOS[0].1;
    assert_eq!(w.fly(&spec(toml, &s.path("f1"))).unwrap().status, 0);
    let [_, guidance, plant] = w.pids()[..] else {
        panic!("three processes expected");
    };
    let out = s.path("f2");
    let killed = std::thread::scope(|scope| {
        let out = &out;
        let killer = scope.spawn(move || {
            // Some commands in: the flight is under way. Freeze the plant, check that the
            // flight is not over, kill the guidance, let the plant fly on.
            let start = Instant::now();
            let rows = || {
                std::fs::read_to_string(out.join("commands.csv"))
                    .map(|t| t.lines().count())
                    .unwrap_or(0)
            };
            while rows() < 20 && start.elapsed() < LIMIT {
                std::thread::sleep(Duration::from_micros(200));
            }
            signal(plant, libc::SIGSTOP);
            let under_way = !out.join("plant.json").exists();
            signal(guidance, libc::SIGKILL);
            signal(plant, libc::SIGCONT);
            under_way
        });
        let end = w.fly(&spec(toml, out)).unwrap();
        let under_way = killer.join().unwrap();
        (end, under_way)
    });
    let (end, under_way) = killed;
    assert!(under_way, "the flight ended before the guidance was killed");
    assert_eq!(end.status, 4, "{end:?}");
    let plant_json = read_json(&out.join("plant.json"));
    assert_eq!(plant_json["complete"], true, "{plant_json:#}");
    assert!(
        uint(&plant_json, "/guidance_gone_ticks") > 0,
        "{plant_json:#}"
    );
    assert_eq!(read_json(&out.join("cosim.json"))["exit_status"], 4);
    // The next flight: new processes, a normal flight equal to the first one.
    let f3 = s.path("f3");
    assert_eq!(w.fly(&spec(toml, &f3)).unwrap().status, 0);
    assert_eq!(w.starts(), 2);
    assert!(!w.pids().contains(&plant));
    for f in SAME_BYTES {
        assert_eq!(read(&f3.join(f)), read(&s.path("f1").join(f)), "{f}");
    }
    drop(w);
    assert_no_leftovers(&opts.run);
}
