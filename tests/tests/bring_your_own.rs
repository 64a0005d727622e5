//! `cosim run --guidance-exec`: a brought guidance in place of the built-in one. The Rust
//! template (`examples/rust-guidance`) flies the unguided trajectory byte for byte; a
//! brought guidance killed mid-flight ends the run as the built-in one does; a program that
//! is missing, not executable or exits at once is named with what is wrong.

use crate::common;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use common::*;
use serde_json::Value;
use shared_types::service::RunId;

const LIMIT: Duration = Duration::from_secs(300);
/// Exit status of `cosim run` for a flight that reached its end while a peer died.
const PEER_DIED: i32 = 4;

fn template() -> String {
    p(&tests::bins::bin("rust-guidance")).to_string()
}

#[test]
fn the_rust_template_flies_the_unguided_trajectory_byte_for_byte() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("byo-template");
    let scenario = kt090_scenario();
    let builtin = fly_lockstep(
        &mut s,
        "tpl-builtin",
        &scenario,
        &["--mode", "unguided"],
        LIMIT,
    );
    let exe = template();
    let brought = fly_lockstep(
        &mut s,
        "tpl-rust",
        &scenario,
        &["--guidance-exec", &exe],
        LIMIT,
    );
    assert_same_trajectory(&builtin, &brought, "the template");
}

/// The pid of the process whose environment names run `run` (a brought guidance's command
/// line carries no run id).
fn pid_with_run(run: &RunId, limit: Duration) -> Option<u32> {
    let needle = format!("PMPC_RUN_ID={run}\0");
    let start = Instant::now();
    while start.elapsed() < limit {
        for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
            let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else {
                continue;
            };
            let env = std::fs::read(e.path().join("environ")).unwrap_or_default();
            if String::from_utf8_lossy(&env).contains(&needle) {
                return Some(pid);
            }
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    None
}

/// Rows of `trajectory.csv` written so far.
fn rows(out: &Path) -> usize {
    std::fs::read(out.join("trajectory.csv"))
        .map(|b| b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1))
        .unwrap_or(0)
}

/// A lockstep flight whose guidance (found by `find`) is SIGKILLed once the trajectory has
/// `at` rows; returns the run folder and `cosim run`'s end.
fn killed_flight(
    s: &mut Scratch,
    tag: &str,
    extra: &[&str],
    find: fn(&RunId, Duration) -> Option<u32>,
    at: usize,
) -> (PathBuf, Done) {
    // A loaded machine can let the lockstep flight (about a second) reach its cut-off
    // before the kill lands; such a flight is flown again (at most 3 attempts).
    for attempt in 1..=3 {
        let tag = format!("{tag}-{attempt}");
        let (run, out) = (s.run(&tag), s.path(&tag));
        let mut args = vec!["--clock", "lockstep", "--no-plots", "--scenario"];
        let scenario = kt090_scenario();
        args.push(p(&scenario));
        args.extend_from_slice(extra);
        let mut proc = spawn_cosim_run(s, &run, &out, &args);
        let pid = find(&run, LIMIT).unwrap_or_else(|| panic!("{tag}: no guidance process"));
        let start = Instant::now();
        while rows(&out) < at && start.elapsed() < LIMIT {
            std::thread::sleep(Duration::from_micros(200));
        }
        // SAFETY: kill has no memory-safety preconditions.
        unsafe {
            libc::kill(pid as libc::pid_t, libc::SIGKILL);
        }
        let done = proc.wait(LIMIT);
        if !plant_never_lost_its_guidance(&out) || attempt == 3 {
            return (out, done);
        }
        println!("NOTE: {tag}: the flight ended before the kill; flying again");
    }
    unreachable!("the last attempt returns")
}

#[test]
fn a_brought_guidance_killed_mid_flight_ends_the_run_as_the_built_in_one() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("byo-kill");
    let exe = template();
    let (b_out, b_done) = killed_flight(
        &mut s,
        "kill-builtin",
        &["--mode", "unguided"],
        |run, limit| builtin_pid(run, limit, Duration::from_millis(5)),
        1500,
    );
    let (y_out, y_done) = killed_flight(
        &mut s,
        "kill-brought",
        &["--guidance-exec", &exe],
        pid_with_run,
        1500,
    );
    b_done.assert_code(PEER_DIED, "built-in guidance killed");
    y_done.assert_code(PEER_DIED, "brought guidance killed");
    y_done.assert_stderr_has("guidance: killed by SIGKILL", "brought guidance killed");
    let (bp, yp) = (
        read_json(&b_out.join("plant.json")),
        read_json(&y_out.join("plant.json")),
    );
    for plant in [&bp, &yp] {
        assert_eq!(plant["complete"], Value::Bool(true), "{plant:#}");
        assert!(
            plant["guidance_gone_at_tick"]
                .as_u64()
                .is_some_and(|g| g < uint(plant, "/ticks")),
            "the plant did not find the guidance gone: {plant:#}"
        );
    }
    assert_eq!(bp["ticks"], yp["ticks"]);
    assert_eq!(bp["final_state"], yp["final_state"]);
    // The same open-loop profile before and after the kill: the same states, tick by tick
    // (which command flew, and from when, depends on the moment of the kill).
    let cmd = ["cmd_seq", "cmd_answers_tick"];
    let bt = Csv::load(&b_out.join("trajectory.csv"));
    let yt = Csv::load(&y_out.join("trajectory.csv"));
    assert!(
        bt.without(&cmd) == yt.without(&cmd),
        "the trajectories differ"
    );
    for out in [&b_out, &y_out] {
        let cosim = read_json(&out.join("cosim.json"));
        assert_eq!(uint(&cosim, "/exit_status"), PEER_DIED as u64, "{cosim:#}");
        assert_eq!(
            read_json(&out.join("summary.json"))["complete"],
            Value::Bool(true)
        );
    }
}

/// `cosim run --guidance-exec <line>` in `s`, which fails.
fn refused(s: &mut Scratch, tag: &str, line: &str) -> (PathBuf, Done) {
    let (run, out) = (s.run(tag), s.path(tag));
    let done = spawn_cosim_run(
        s,
        &run,
        &out,
        &["--clock", "lockstep", "--no-plots", "--guidance-exec", line],
    )
    .wait(Duration::from_secs(60));
    (out, done)
}

#[test]
fn a_missing_unexecutable_or_quitting_program_is_named() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("byo-bad");
    let missing = s.path("no-such-law");
    let (out, done) = refused(
        &mut s,
        "bad-missing",
        &format!("{} --gain 2", missing.display()),
    );
    done.assert_code(2, "missing program");
    done.assert_stderr_has("--guidance-exec: program", "missing program");
    done.assert_stderr_has("not found", "missing program");
    assert!(!out.exists(), "bad input left {}", out.display());

    let (_, done) = refused(&mut s, "bad-path", "no-such-law-on-path");
    done.assert_code(2, "a name not on PATH");
    done.assert_stderr_has("\"no-such-law-on-path\" not found", "a name not on PATH");

    let plain = s.scenario("law", "print('hi')\n");
    let (_, done) = refused(&mut s, "bad-mode", p(&plain));
    done.assert_code(2, "not executable");
    done.assert_stderr_has("is not executable (mode 644)", "not executable");

    let start = Instant::now();
    let (_, done) = refused(&mut s, "bad-quits", "/bin/sh -c 'echo bye; exit 0'");
    done.assert_code(1, "a program that exits at once");
    done.assert_stderr_has(
        "exited before it joined the run (exit status 0",
        "exits at once",
    );
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "took {:?}",
        start.elapsed()
    );

    let (_, done) = refused(&mut s, "bad-fails", "/bin/sh -c 'exit 7'");
    done.assert_code(1, "a program that fails at once");
    done.assert_stderr_has(
        "exited before it joined the run (exit status 7",
        "fails at once",
    );
}
