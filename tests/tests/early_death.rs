//! A guidance that dies before its first command: killed at many moments from its start to
//! its first command (the built-in guidance, and the built-in guidance brought with
//! `--guidance-exec`), and one whose first write fails on a full disk (`/dev/full`). Each
//! time the plant ends within 1 s of the death with its files written, and `cosim run`
//! exits 1 (`docs/failure.md`, "Guidance dies").

use crate::common;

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

/// The processes' logs in the run folder `out` (for a run that hung), and its files.
fn run_logs(out: &Path) -> String {
    let mut text = String::new();
    for log in ["plant.log", "monitor.log", "guidance.log"] {
        let body = std::fs::read_to_string(out.join(log)).unwrap_or_else(|e| format!("({e})"));
        text += &format!("--- {log}\n{body}\n");
    }
    let files: Vec<String> = std::fs::read_dir(out)
        .map(|d| {
            d.filter_map(|e| Some(e.ok()?.file_name().to_string_lossy().into_owned()))
                .collect()
        })
        .unwrap_or_default();
    text + &format!("--- files: {files:?}")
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
    // The guidance found dead or gone, before or after it had made its node and services
    // (killed while it created them, the plant's opens fail): either way the plant had no
    // profile to fly, and says so.
    assert!(
        reason.contains("died before its first command"),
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

/// The latest moment (ms after the start) a sweep looks at for the first command: a start-up
/// slower than this is a fault of the machine, and the sweep says so.
const LATEST_MS: u64 = 4096;
/// The most flights 1 ms apart below the first command, looking for deaths with the plant up.
const DENSE_MAX: usize = 15;

/// Kills a guidance at moments (ms after its start, `fly(ms)`) chosen to cover its start-up
/// whatever the machine's load, in a bounded number of flights (the time to the first
/// command grows with the load, the number of flights only with its logarithm):
///
/// 1. at 0, 1, 2, 4, 8, ... ms until a flight goes on without noticing (the kill came after
///    the first command);
/// 2. bisection between the last moment before that and that one, to within 1 ms of the
///    first command;
/// 3. 1 ms apart, down from there, until 3 deaths with the plant up (the plant starts a few
///    ms before the first command), at most [`DENSE_MAX`] flights;
/// 4. evenly spread from the start to the first command until the sweep holds [`MOMENTS`]
///    deaths before the first command.
///
/// Checks each flight (`fly`) and returns every moment with its outcome, in flight order.
fn sweep(mut fly: impl FnMut(u64) -> Outcome) -> Vec<(u64, Outcome)> {
    let mut seen: Vec<(u64, Outcome)> = Vec::new();
    let mut at = |ms: u64, seen: &mut Vec<(u64, Outcome)>| {
        if seen.iter().all(|&(m, _)| m != ms) {
            let o = fly(ms);
            seen.push((ms, o));
        }
    };
    let last = |seen: &[(u64, Outcome)]| seen.last().map(|&(_, o)| o);
    let (mut before, mut after) = (None, 0);
    at(after, &mut seen);
    while last(&seen) != Some(Outcome::FlewOn) {
        before = Some(after);
        after = (after * 2).max(1);
        assert!(
            after <= LATEST_MS,
            "no first command within {LATEST_MS} ms of the start: {seen:?}"
        );
        at(after, &mut seen);
    }
    if let Some(mut lo) = before {
        while after - lo > 1 {
            let mid = (lo + after) / 2;
            at(mid, &mut seen);
            if last(&seen) == Some(Outcome::FlewOn) {
                after = mid;
            } else {
                lo = mid;
            }
        }
    }
    let mut ms = after;
    let mut dense = 0;
    while early_deaths(&seen).1 < 3 && ms > 0 && dense < DENSE_MAX {
        ms -= 1;
        at(ms, &mut seen);
        dense += 1;
    }
    // A finer grid when moments of the first one were flown already.
    let spread = MOMENTS as u64 + 1;
    for div in [spread, 3 * spread] {
        for j in 1..div {
            if early_deaths(&seen).0 >= MOMENTS {
                return seen;
            }
            at(after * j / div, &mut seen);
        }
    }
    seen
}

/// Deaths before the first command, and those of them with the plant up.
fn early_deaths(seen: &[(u64, Outcome)]) -> (usize, usize) {
    let early = seen.iter().filter(|(_, o)| *o != Outcome::FlewOn).count();
    let with_plant = seen
        .iter()
        .filter(|(_, o)| *o == Outcome::PlantEnded)
        .count();
    (early, with_plant)
}

/// Whether a sweep holds enough deaths before the first command ([`assert_covered`]).
fn covered(seen: &[(u64, Outcome)]) -> bool {
    let (early, with_plant) = early_deaths(seen);
    early >= MOMENTS && with_plant >= 3
}

/// Asserts that a sweep holds at least [`MOMENTS`] deaths before the first command, some of
/// them after the plant was started, and a kill after the first command (the sweep reached
/// the end of the start-up).
fn assert_covered(seen: &[(u64, Outcome)], what: &str) {
    let (early, with_plant) = early_deaths(seen);
    let flew_on = seen.len() - early;
    assert!(
        covered(seen) && flew_on >= 1,
        "{what}: {early} deaths before the first command ({with_plant} with the plant up), \
         {flew_on} after it; want {MOMENTS}, 3 and 1 ({seen:?})"
    );
    eprintln!("{what}: {} flights: {seen:?}", seen.len());
}

#[test]
fn a_brought_guidance_killed_before_its_first_command_loses_the_flight_at_once() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("early-brought");
    let wrapper = script(&s, "kill-after.sh", KILL_AFTER);
    let guidance = tests::bins::bin("guidance");
    let scenario = short_scenario();
    // From the program's start: about 30 ms to its node (the reference comes first), the
    // plant 20 ms later, its first command within milliseconds; `sweep` finds that moment
    // and kills 1 ms apart before it.
    let seen = sweep(|ms| {
        let tag = format!("b{ms}");
        let (run, out) = (s.run(&tag), s.path(&tag));
        let when = s.path(&format!("{tag}.killed"));
        let line = format!(
            "{} {} {:.3} {}",
            p(&wrapper),
            p(&guidance),
            ms as f64 * 0.001,
            p(&when)
        );
        let mut args = lockstep_flags(&scenario);
        args.extend(["--guidance-exec", &line]);
        let done = spawn_cosim_run(&s, &run, &out, &args).wait_or(LIMIT, || run_logs(&out));
        let death = when.exists().then(|| stamp(&when));
        outcome(&out, &done, death, &tag)
    });
    assert_covered(&seen, "brought guidance");
}

#[test]
fn the_built_in_guidance_killed_before_its_first_command_loses_the_flight_at_once() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("early-builtin");
    let scenario = short_scenario();
    let seen = sweep(|ms| {
        let tag = format!("i{ms}");
        let (run, out) = (s.run(&tag), s.path(&tag));
        let mut proc = spawn_cosim_run(&s, &run, &out, &lockstep_flags(&scenario));
        let death = builtin_pid(&run, LIMIT, Duration::ZERO).map(|pid| {
            std::thread::sleep(Duration::from_millis(ms));
            let t = epoch_ns(SystemTime::now());
            // SAFETY: kill has no memory-safety preconditions.
            unsafe {
                libc::kill(pid as libc::pid_t, libc::SIGKILL);
            }
            t
        });
        let done = proc.wait_or(LIMIT, || run_logs(&out));
        outcome(&out, &done, death, &tag)
    });
    assert_covered(&seen, "built-in guidance");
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
