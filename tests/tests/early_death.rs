//! A guidance that dies before its first command: killed at many moments from its start to
//! its first command (the built-in guidance, and the built-in guidance brought with
//! `--guidance-exec`), and one whose first write fails on a full disk (`/dev/full`). Each
//! time the plant ends within 1 s of the death with its files written, and `cosim run`
//! exits 1 (`docs/failure.md`, "Guidance dies").

mod common;

use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use common::*;
use serde_json::Value;

/// A `cosim run` that hangs is killed after this (the plant's own start timeout is 30 s).
const LIMIT: Duration = Duration::from_secs(60);
/// How long after the guidance's death the plant must have ended, whatever the guidance
/// left half made.
const PLANT_ENDS_WITHIN: Duration = Duration::from_secs(1);
/// Moments at which a guidance must have been killed before its first command.
const MOMENTS: usize = 20;
/// Exit status of `cosim run` for a lost flight.
const LOST: i32 = 1;

/// How a run whose guidance was killed ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Outcome {
    /// Killed before the plant was started: `cosim run` exited 1 without starting it.
    NoPlant,
    /// Killed after the plant was started, before the first command: the plant ended
    /// within [`PLANT_ENDS_WITHIN`], its files written, and `cosim run` exited 1.
    PlantEnded,
    /// Killed after the first command (or after the flight): the flight went on.
    FlewOn,
}

/// A program for `--guidance-exec` that runs the built-in guidance `$1` with the run's
/// variables, writes the time (ns since the epoch) to `$3` and SIGKILLs it `$2` seconds after
/// its start.
const KILL_AFTER: &str = r#"#!/bin/sh
"$1" --run-id "$PMPC_RUN_ID" --scenario "$PMPC_SCENARIO" --out "$PMPC_OUT" --clock "$PMPC_CLOCK" --timeout-s "$PMPC_TIMEOUT_S" &
g=$!
sleep "$2"
date +%s%N > "$3"
kill -KILL $g
wait $g
"#;

/// A program for `--guidance-exec` that runs the built-in guidance `$1` with its output
/// folder `$2`, whose `reference.json` is `/dev/full` (its first write fails: no space left
/// on the device), and writes the time of its end (ns since the epoch) to `$3`.
const FULL_DISK: &str = r#"#!/bin/sh
mkdir -p "$2" && ln -sf /dev/full "$2/reference.json" || exit 9
"$1" --run-id "$PMPC_RUN_ID" --scenario "$PMPC_SCENARIO" --out "$2" --clock "$PMPC_CLOCK" --timeout-s "$PMPC_TIMEOUT_S"
rc=$?
date +%s%N > "$3"
exit $rc
"#;

/// Writes the executable script `text` into `s`.
fn script(s: &Scratch, name: &str, text: &str) -> PathBuf {
    let path = s.path(name);
    std::fs::write(&path, text).expect("writing a script");
    std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755)).expect("chmod");
    path
}

/// The flags of a lockstep flight of the short scenario. The peer timeout is short: a
/// monitor that never heard from a plant gives up on it only after that long (the plant's
/// own start timeout stays 30 s, so a plant that waits for a dead guidance still shows).
fn lockstep_flags(scenario: &Path) -> Vec<&str> {
    vec![
        "--clock",
        "lockstep",
        "--no-plots",
        "--timeout-s",
        "3",
        "--scenario",
        p(scenario),
    ]
}

/// Nanoseconds since the epoch.
fn epoch_ns(t: SystemTime) -> u128 {
    t.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_nanos())
}

/// The instant written by a script (ns since the epoch).
fn stamp(path: &Path) -> u128 {
    let text = read(path);
    text.trim()
        .parse()
        .unwrap_or_else(|e| panic!("{}: {text:?}: {e}", path.display()))
}

/// Checks the run folder `out` and `cosim run`'s end `done` of a flight whose guidance died
/// at `death_ns` (ns since the epoch; `None`: it did not die before the flight's end).
fn outcome(out: &Path, done: &Done, death_ns: Option<u128>, what: &str) -> Outcome {
    let code = done.status.code();
    if code == Some(0) || code == Some(4) {
        let plant = read_json(&out.join("plant.json"));
        assert_eq!(plant["complete"], Value::Bool(true), "{what}: {plant:#}");
        return Outcome::FlewOn;
    }
    done.assert_code(LOST, what);
    if !out.join("plant.log").exists() {
        return Outcome::NoPlant;
    }
    for f in ["trajectory.csv", "ticks.csv", "plant.json"] {
        assert!(out.join(f).is_file(), "{what}: no {f}\n{}", done.show());
    }
    let plant = read_json(&out.join("plant.json"));
    assert_eq!(plant["complete"], Value::Bool(false), "{what}: {plant:#}");
    let reason = plant["stop_reason"].as_str().unwrap_or_default();
    // The guidance found dead or gone, or a node or port it left half made (killed while it
    // created them): either way the plant had no profile to fly.
    let half_made = reason.contains("HangsInCreation") || reason.contains("stale resources");
    assert!(
        reason.contains("died before its first command") || half_made,
        "{what}: {plant:#}"
    );
    let limit = PLANT_ENDS_WITHIN;
    let ended = std::fs::metadata(out.join("plant.json"))
        .and_then(|m| m.modified())
        .expect("plant.json's time");
    let death = death_ns.unwrap_or_else(|| panic!("{what}: no time of death"));
    let after = epoch_ns(ended).saturating_sub(death);
    assert!(
        after < limit.as_nanos(),
        "{what}: the plant ended {:.3} s after the guidance's death\n{}",
        after as f64 * 1e-9,
        done.show()
    );
    eprintln!(
        "{what}: the plant ended {:.3} s after the guidance's death ({reason})",
        after as f64 * 1e-9
    );
    Outcome::PlantEnded
}

/// Kills a guidance at growing moments (`step` apart, from 0) until the flight goes on
/// without noticing (the kill came after the first command) twice, or `max` flights; checks
/// each, and returns the outcomes.
fn sweep(max: usize, mut fly: impl FnMut(usize) -> Outcome) -> Vec<Outcome> {
    let mut outcomes = Vec::new();
    while outcomes.len() < max && outcomes.iter().filter(|&&o| o == Outcome::FlewOn).count() < 2 {
        outcomes.push(fly(outcomes.len()));
    }
    outcomes
}

/// Asserts that `outcomes` hold at least [`MOMENTS`] deaths before the first command, some of
/// them after the plant was started.
fn assert_covered(outcomes: &[Outcome], what: &str) {
    let early = outcomes.iter().filter(|&&o| o != Outcome::FlewOn).count();
    let with_plant = outcomes
        .iter()
        .filter(|&&o| o == Outcome::PlantEnded)
        .count();
    assert!(
        early >= MOMENTS && with_plant >= 3,
        "{what}: {early} deaths before the first command ({with_plant} with the plant up), want {MOMENTS} ({outcomes:?})"
    );
    eprintln!("{what}: {outcomes:?}");
}

#[test]
fn a_brought_guidance_killed_before_its_first_command_loses_the_flight_at_once() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("early-brought");
    let wrapper = script(&s, "kill-after.sh", KILL_AFTER);
    let guidance = tests::bins::bin("guidance");
    let scenario = short_scenario();
    // From the program's start: about 30 ms to its node (the reference comes first), the
    // plant 20 ms later, its first command within milliseconds; 1 ms apart gives 20 moments
    // or more before it even on a quiet machine.
    let outcomes = sweep(80, |k| {
        let tag = format!("b{k}");
        let (run, out) = (s.run(&tag), s.path(&tag));
        let when = s.path(&format!("{tag}.killed"));
        let line = format!(
            "{} {} {:.3} {}",
            p(&wrapper),
            p(&guidance),
            k as f64 * 0.001,
            p(&when)
        );
        let mut args = lockstep_flags(&scenario);
        args.extend(["--guidance-exec", &line]);
        let done = spawn_cosim_run(&s, &run, &out, &args).wait(LIMIT);
        let death = when.exists().then(|| stamp(&when));
        outcome(&out, &done, death, &tag)
    });
    assert_covered(&outcomes, "brought guidance");
}

#[test]
fn the_built_in_guidance_killed_before_its_first_command_loses_the_flight_at_once() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("early-builtin");
    let scenario = short_scenario();
    let outcomes = sweep(80, |k| {
        let tag = format!("i{k}");
        let (run, out) = (s.run(&tag), s.path(&tag));
        let mut proc = spawn_cosim_run(&s, &run, &out, &lockstep_flags(&scenario));
        let death = builtin_pid(&run, LIMIT, Duration::ZERO).map(|pid| {
            std::thread::sleep(Duration::from_millis(k as u64));
            let t = epoch_ns(SystemTime::now());
            // SAFETY: kill has no memory-safety preconditions.
            unsafe {
                libc::kill(pid as libc::pid_t, libc::SIGKILL);
            }
            t
        });
        let done = proc.wait(LIMIT);
        outcome(&out, &done, death, &tag)
    });
    assert_covered(&outcomes, "built-in guidance");
}

#[test]
fn a_guidance_whose_first_write_fails_on_a_full_disk_loses_the_flight_at_once() {
    if !Path::new("/dev/full").exists() {
        eprintln!("no /dev/full on this machine: skipped");
        return;
    }
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("early-full");
    let wrapper = script(&s, "full-disk.sh", FULL_DISK);
    let guidance = tests::bins::bin("guidance");
    let scenario = short_scenario();
    for k in 0..3 {
        let tag = format!("f{k}");
        let (run, out) = (s.run(&tag), s.path(&tag));
        let (full, when) = (
            s.path(&format!("{tag}.full")),
            s.path(&format!("{tag}.ended")),
        );
        let line = format!("{} {} {} {}", p(&wrapper), p(&guidance), p(&full), p(&when));
        let mut args = lockstep_flags(&scenario);
        args.extend(["--guidance-exec", &line]);
        let done = spawn_cosim_run(&s, &run, &out, &args).wait(LIMIT);
        let log = read(&out.join("guidance.log"));
        assert!(
            log.contains("writing reference.json") && log.contains("No space left on device"),
            "{tag}: the guidance did not fail on its first write\n{log}\n{}",
            done.show()
        );
        let death = when.exists().then(|| stamp(&when));
        let o = outcome(&out, &done, death, &tag);
        assert_ne!(o, Outcome::FlewOn, "{tag}: {}", done.show());
        assert!(done.took < Duration::from_secs(10), "{}", done.show());
    }
}
