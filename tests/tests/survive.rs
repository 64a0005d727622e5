//! Flights that survive what users do to them, all through `cosim run`: a guidance or
//! monitor killed at any moment, restarted or not; SIGINT/SIGTERM to any process or to the
//! launcher; lockstep determinism for every valid (G, D, rate); a reused `--out`; a reference
//! that cannot be computed.
//!
//! The real-time cases fly the short scenario (`scenarios/short-burn.toml`, the last 10 s of
//! the thrust-loss flight): their subject is the supervision, not the ascent, and one full
//! real-time flight (`cosim_flights.rs`) checks that real time flies as lockstep does. The
//! flights of one case fly side by side (mostly idle); the cases hold the suite's CPU gate
//! ([`tests::cpu`]) exclusively, one after another, so that a real-time promise (a restarted
//! guidance answers within one cycle of its first state) is about the flight, not about
//! other flights or lockstep bursts sharing the two cores. The lockstep cases, short bursts
//! that use both cores, hold it shared.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::*;
use serde_json::Value;
use shared_types::service::{RunId, run_resource_paths};
use tests::cpu::{lockstep_slot, realtime_slot};

/// Exit status of `cosim run` for a flight that reached its end while a peer died.
const PEER_DIED: i32 = 4;
/// Exit status of a process (or of `cosim run`) stopped by SIGINT/SIGTERM.
const STOPPED: i32 = 130;
/// A real-time flight of the short scenario lasts about 10 s (1020 trajectory rows).
const REALTIME_LIMIT: Duration = Duration::from_secs(60);
const LOCKSTEP_LIMIT: Duration = Duration::from_secs(60);

/// The flags of a flight in `clock`: a real-time flight flies the short scenario, a lockstep
/// one (over in about a second) the built-in one, whose 5316 rows leave a kill that lands
/// late in the flight hundreds of rows (tens of ms) to land in.
fn clock_flags(clock: &str) -> Vec<String> {
    let mut v = vec!["--clock".to_string(), clock.to_string()];
    if clock == "realtime" {
        v.extend(["--scenario".to_string(), p(&short_scenario()).to_string()]);
    }
    v
}

/// The pid of the process `name` (plant, guidance, monitor) of run `run`, once it runs.
fn pid_of(name: &str, run: &RunId, limit: Duration) -> Option<u32> {
    let pattern = format!("{name} --run-id {run} ");
    let start = Instant::now();
    while start.elapsed() < limit {
        let out = Command::new("pgrep")
            .args(["-f", "--", &pattern])
            .output()
            .expect("pgrep");
        let text = String::from_utf8_lossy(&out.stdout);
        let pids: Vec<u32> = text.lines().filter_map(|l| l.trim().parse().ok()).collect();
        if let Some(&p) = pids.iter().min() {
            return Some(p);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    None
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: kill has no memory-safety preconditions.
    unsafe {
        libc::kill(pid as libc::pid_t, sig);
    }
}

/// Rows of `trajectory.csv` written so far (the plant flushes every 16 rows).
fn trajectory_rows(out: &Path) -> usize {
    std::fs::read(out.join("trajectory.csv"))
        .map(|b| b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1))
        .unwrap_or(0)
}

/// Waits until the flight in `out` has at least `rows` trajectory rows.
fn wait_rows(out: &Path, rows: usize, limit: Duration) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if trajectory_rows(out) >= rows {
            return true;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    false
}

/// The plant's records agree with themselves: one trajectory row per tick 0..=ticks, in
/// order, and `ticks.csv` one row per tick flown. Returns plant.json.
fn check_plant_files(out: &Path, complete: bool, what: &str) -> Value {
    // No iceoryx2 debug dump or warning in any process log.
    assert!(
        tests::logs::assert_no_iceoryx2_noise(out) >= 3,
        "{what}: fewer than 3 process logs in {}",
        out.display()
    );
    let plant = read_json(&out.join("plant.json"));
    assert_eq!(
        plant["complete"],
        Value::Bool(complete),
        "{what}: {plant:#}"
    );
    let ticks = uint(&plant, "/ticks");
    let traj = Csv::load(&out.join("trajectory.csv"));
    let t = traj.ints("tick");
    let expect: Vec<i64> = (0..=ticks as i64).collect();
    assert!(
        t == expect,
        "{what}: trajectory.csv ticks are not 0..={ticks} one each ({} rows, first {:?}, last {:?})",
        t.len(),
        t.first(),
        t.last()
    );
    let tc = Csv::load(&out.join("ticks.csv"));
    assert_eq!(tc.rows.len() as u64, ticks, "{what}: ticks.csv rows");
    if complete {
        assert_eq!(
            traj.rows.last().map(|r| r[traj.col("last")].as_str()),
            Some("1"),
            "{what}: the last row is not the cut-off"
        );
    }
    plant
}

/// Every primary condition of the summary is met.
fn assert_primary_met(summary: &Value, what: &str) {
    let conds = summary["terminal"]["conditions"]
        .as_array()
        .unwrap_or_else(|| panic!("{what}: no terminal.conditions in {summary:#}"));
    let primary: Vec<&Value> = conds
        .iter()
        .filter(|c| c["priority"] == "primary")
        .collect();
    assert_eq!(primary.len(), 5, "{what}: {conds:#?}");
    for c in primary {
        assert_eq!(c["met"], Value::Bool(true), "{what}: {c:#}");
    }
}

/// One `cosim run` of the built-in scenario in `s`, its guidance (or `victim`) killed once the
/// trajectory has `rows` rows (None: not killed).
struct Flight {
    run: RunId,
    out: PathBuf,
    proc: Proc,
}

fn start_flight(s: &mut Scratch, tag: &str, extra: &[&str]) -> Flight {
    let run = s.run(tag);
    let out = s.path(tag);
    let mut args = vec!["--no-plots"];
    args.extend_from_slice(extra);
    let proc = spawn_cosim_run(s, &run, &out, &args);
    Flight { run, out, proc }
}

/// Kills `victim` of `f` with SIGKILL once its trajectory has `rows` rows; returns the rows
/// seen at the kill.
fn kill_at_rows(f: &Flight, victim: &str, rows: usize, limit: Duration) -> usize {
    let pid = pid_of(victim, &f.run, limit).unwrap_or_else(|| panic!("no {victim} of {}", f.run));
    assert!(
        wait_rows(&f.out, rows, limit),
        "{}: the trajectory never reached {rows} rows",
        f.run
    );
    signal(pid, libc::SIGKILL);
    trajectory_rows(&f.out)
}

/// A guidance SIGKILLed at 5 moments of a lockstep and of a real-time flight: the plant flies
/// to cut-off, one trajectory row per tick, plant.json and summary.json written, exit status
/// 4 ("flight complete, a process died").
fn guidance_killed(clock: &str, kill_rows: &[usize], limit: Duration) {
    let mut s = Scratch::new(&format!("gk-{clock}"));
    let flags = clock_flags(clock);
    let flags: Vec<&str> = flags.iter().map(String::as_str).collect();
    // Real-time flights (10 s each, mostly idle) fly side by side, each killed when it gets
    // there; a lockstep flight is over in about a second, so each is started and killed
    // before the next starts.
    let mut flights: Vec<(usize, Flight, usize, Option<Done>)> = Vec::new();
    if clock == "realtime" {
        let started: Vec<(usize, Flight)> = kill_rows
            .iter()
            .map(|&rows| {
                let f = start_flight(&mut s, &format!("gk{clock}-{rows}"), &flags);
                (rows, f)
            })
            .collect();
        for (rows, f) in started {
            let at = kill_at_rows(&f, "guidance", rows, limit);
            flights.push((rows, f, at, None));
        }
    } else {
        for &rows in kill_rows {
            // A loaded machine can let a lockstep flight (about a second) reach its cut-off
            // before the kill lands; such a flight is flown again (at most 3 attempts).
            for attempt in 1..=3 {
                let tag = format!("gk{clock}-{rows}-{attempt}");
                let mut f = start_flight(&mut s, &tag, &flags);
                let at = kill_at_rows(&f, "guidance", rows, limit);
                let done = f.proc.wait(limit);
                let late = plant_never_lost_its_guidance(&f.out) && at > rows;
                if late && attempt < 3 {
                    println!("NOTE: {tag}: the flight ended before the kill; flying again");
                    continue;
                }
                flights.push((rows, f, at, Some(done)));
                break;
            }
        }
    }
    for (rows, f, at, done) in &mut flights {
        let done = done.take().unwrap_or_else(|| f.proc.wait(limit));
        let what = format!("{clock} guidance killed at row {rows} (seen {at})");
        done.assert_code(PEER_DIED, &what);
        done.assert_stderr_has("guidance: killed by SIGKILL", &what);
        let plant = check_plant_files(&f.out, true, &what);
        if clock == "lockstep" {
            // The kill landed during the flight: the plant found the guidance gone.
            let gone = plant["guidance_gone_at_tick"].as_u64();
            assert!(
                gone.is_some_and(|g| g < uint(&plant, "/ticks")),
                "{what}: {plant:#}"
            );
        } else {
            assert!(uint(&plant, "/deadline_misses") > 0, "{what}: {plant:#}");
        }
        let summary = read_json(&f.out.join("summary.json"));
        assert_eq!(summary["complete"], Value::Bool(true), "{what}");
        let cosim = read_json(&f.out.join("cosim.json"));
        assert_eq!(uint(&cosim, "/exit_status"), PEER_DIED as u64, "{what}");
        assert!(run_resource_paths(&f.run).is_empty(), "{what}: leftovers");
    }
}

#[test]
fn guidance_killed_at_five_moments_in_lockstep_the_plant_flies_to_cut_off() {
    let _slot = lockstep_slot();
    // The built-in flight has 5316 trajectory rows.
    guidance_killed("lockstep", &[1, 400, 1500, 3000, 4500], LOCKSTEP_LIMIT);
}

#[test]
fn guidance_killed_at_five_moments_in_real_time_the_plant_flies_to_cut_off() {
    let _slot = realtime_slot();
    // The short flight has 1020 trajectory rows.
    guidance_killed("realtime", &[1, 100, 300, 600, 900], REALTIME_LIMIT);
}

/// `--restart guidance` (and monitor): the new guidance answers within one guidance cycle of
/// its first state and meets the primary conditions; the restarts are counted in cosim.json
/// (summary.json, the monitor's own record, holds none). The kill lands `kill_row` rows into
/// the flight.
fn restarted(clock: &str, kill_row: usize, limit: Duration) {
    let mut s = Scratch::new(&format!("rs-{clock}"));
    let flags = clock_flags(clock);
    let with = |extra: &[&'static str]| -> Vec<String> {
        let mut v = flags.clone();
        v.extend(extra.iter().map(|x| x.to_string()));
        v
    };
    let (gf, mf) = (
        with(&["--restart", "guidance"]),
        with(&["--restart", "monitor", "--restart", "guidance"]),
    );
    let (gf, mf): (Vec<&str>, Vec<&str>) = (
        gf.iter().map(String::as_str).collect(),
        mf.iter().map(String::as_str).collect(),
    );
    // Lockstep flights are over in about a second: each is killed before the next starts.
    let mut g = start_flight(&mut s, &format!("rg{clock}"), &gf);
    kill_at_rows(&g, "guidance", kill_row, limit);
    let mut m = start_flight(&mut s, &format!("rm{clock}"), &mf);
    kill_at_rows(&m, "monitor", kill_row, limit);
    for (f, victim) in [(&mut g, "guidance"), (&mut m, "monitor")] {
        let what = format!("{clock} {victim} killed and restarted");
        let done = f.proc.wait(limit);
        done.assert_code(PEER_DIED, &what);
        done.assert_stderr_has("restarting it (1 of at most 3)", &what);
        check_plant_files(&f.out, true, &what);
        let summary = read_json(&f.out.join("summary.json"));
        // The restart counts are the launcher's (cosim.json, below): summary.json is the
        // monitor's own record, untouched by cosim.
        assert!(summary.get("restarts").is_none(), "{what}: {summary:#}");
        // A lockstep plant does not wait for a monitor: one restarted near the end (the
        // flight lasts about a second) may see no cycle report of the guidance, which has
        // finished by then, and so no target to judge against; it records what it saw (at
        // most the last states) and says so.
        let joined_late =
            summary["complete"] != Value::Bool(true) || summary["counts"]["guidance_cycles"] == 0;
        if victim == "monitor" && clock == "lockstep" && joined_late {
            assert!(
                summary["terminal"]["conditions"].is_null(),
                "{what}: conditions judged without the guidance's reports: {summary:#}"
            );
            eprintln!("{what}: the restarted monitor joined after the guidance's last cycle");
        } else {
            assert_primary_met(&summary, &what);
        }
        let cosim = read_json(&f.out.join("cosim.json"));
        assert_eq!(uint(&cosim, &format!("/restarts/{victim}")), 1, "{what}");
        if victim == "guidance" {
            let gj = read_json(&f.out.join("guidance.json"));
            let first = uint(&gj, "/first_state_tick");
            let answered = uint(&gj, "/first_answered_tick");
            assert!(
                first > 0,
                "{what}: the new guidance joined at tick 0: {gj:#}"
            );
            // Guidance period G = 10 ticks: it answers the first guidance tick it sees.
            assert!(
                answered >= first && answered - first <= 10,
                "{what}: first state {first}, first answer {answered}"
            );
        }
    }
}

#[test]
fn restarted_guidance_and_monitor_rejoin_in_lockstep() {
    let _slot = lockstep_slot();
    restarted("lockstep", 1200, LOCKSTEP_LIMIT);
}

#[test]
fn restarted_guidance_and_monitor_rejoin_in_real_time() {
    let _slot = realtime_slot();
    // 3 s into the 10 s flight: 7 s left to rejoin and correct.
    restarted("realtime", 300, REALTIME_LIMIT);
}

/// A monitor killed; in lockstep the plant's files are byte-identical to an unkilled run's.
#[test]
fn monitor_killed_in_lockstep_leaves_the_plant_files_identical() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("mk");
    let mut a = start_flight(&mut s, "mka", &["--clock", "lockstep"]);
    let done = a.proc.wait(LOCKSTEP_LIMIT);
    assert!(done.status.success(), "{}", done.show());
    for rows in [1, 2500, 5000] {
        let mut b = start_flight(&mut s, &format!("mkb{rows}"), &["--clock", "lockstep"]);
        kill_at_rows(&b, "monitor", rows, LOCKSTEP_LIMIT);
        let done = b.proc.wait(LOCKSTEP_LIMIT);
        let what = format!("monitor killed at row {rows}");
        done.assert_code(PEER_DIED, &what);
        check_plant_files(&b.out, true, &what);
        for f in ["trajectory.csv", "ticks.csv", "plant.json"] {
            assert!(
                read(&a.out.join(f)) == read(&b.out.join(f)),
                "{what}: {f} differs from the unkilled run's"
            );
        }
        assert!(
            deterministic_commands(&a.out.join("commands.csv"))
                == deterministic_commands(&b.out.join("commands.csv")),
            "{what}: commands.csv (but its compute times) differs from the unkilled run's"
        );
        let gj = read_json(&b.out.join("guidance.json"));
        assert_eq!(gj["complete"], Value::Bool(true), "{what}: {gj:#}");
    }
}

/// SIGINT or SIGTERM to each process and to the launcher in a real-time flight: each process
/// writes its files, marked incomplete, within 1 s; trajectory rows equal the ticks
/// plant.json says were flown; the statuses are the documented ones.
#[test]
fn sigint_and_sigterm_to_any_process_write_every_file_marked_incomplete() {
    let _slot = realtime_slot();
    struct Case {
        victim: &'static str,
        sig: i32,
        cosim_status: i32,
    }
    let cases = [
        Case {
            victim: "cosim",
            sig: libc::SIGINT,
            cosim_status: STOPPED,
        },
        Case {
            victim: "cosim",
            sig: libc::SIGTERM,
            cosim_status: STOPPED,
        },
        Case {
            victim: "plant",
            sig: libc::SIGTERM,
            cosim_status: 1,
        },
        Case {
            victim: "plant",
            sig: libc::SIGINT,
            cosim_status: 1,
        },
        Case {
            victim: "guidance",
            sig: libc::SIGTERM,
            cosim_status: PEER_DIED,
        },
        Case {
            victim: "monitor",
            sig: libc::SIGINT,
            cosim_status: PEER_DIED,
        },
    ];
    let mut s = Scratch::new("sig");
    let realtime = clock_flags("realtime");
    let realtime: Vec<&str> = realtime.iter().map(String::as_str).collect();
    let mut flights: Vec<(Case, Flight)> = cases
        .into_iter()
        .enumerate()
        .map(|(i, c)| (c, start_flight(&mut s, &format!("sig{i}"), &realtime)))
        .collect();
    for (c, f) in &mut flights {
        let what = format!("{} to {}", shared_types::stop::signal_name(c.sig), c.victim);
        let pids: Vec<(&str, u32)> = ["plant", "guidance", "monitor"]
            .into_iter()
            .map(|n| {
                (
                    n,
                    pid_of(n, &f.run, Duration::from_secs(10)).expect("a process"),
                )
            })
            .collect();
        assert!(
            wait_rows(&f.out, 200, Duration::from_secs(20)),
            "{what}: no flight"
        );
        let target = if c.victim == "cosim" {
            f.proc.pid()
        } else {
            pids.iter()
                .find(|(n, _)| *n == c.victim)
                .map(|&(_, p)| p)
                .expect("victim")
        };
        let sent = Instant::now();
        signal(target, c.sig);
        // The signalled process (all three when the launcher is signalled) exits within 1 s.
        let gone = |pid: u32| !Path::new(&format!("/proc/{pid}")).exists() || is_zombie(pid);
        let victims: Vec<u32> = if c.victim == "cosim" {
            pids.iter().map(|&(_, p)| p).collect()
        } else {
            vec![target]
        };
        assert!(
            wait_until(Duration::from_secs(1), || victims.iter().all(|&p| gone(p))),
            "{what}: not exited within 1 s"
        );
        eprintln!(
            "{what}: processes gone {:?} after the signal",
            sent.elapsed()
        );
    }
    // A stopped peer leaves the plant flying to its cut-off: the files are checked once all
    // flights are over.
    for (c, f) in &mut flights {
        let what = format!("{} to {}", shared_types::stop::signal_name(c.sig), c.victim);
        let done = f.proc.wait(REALTIME_LIMIT);
        done.assert_code(c.cosim_status, &what);
        let plant_stopped = c.victim == "cosim" || c.victim == "plant";
        if plant_stopped {
            let plant = check_plant_files(&f.out, false, &what);
            let reason = plant["stop_reason"].as_str().unwrap_or_default();
            assert!(reason.contains("stopped by SIG"), "{what}: {plant:#}");
        } else {
            check_plant_files(&f.out, true, &what);
        }
        // `file` of the run folder is marked complete exactly when `complete`.
        let marked = |file: &str, complete: bool| {
            let record = read_json(&f.out.join(file));
            assert_eq!(
                record["complete"],
                Value::Bool(complete),
                "{what}: {record:#}"
            );
        };
        if c.victim != "plant" || c.victim == "cosim" {
            marked("guidance.json", c.victim == "monitor");
        }
        marked("summary.json", c.victim == "guidance");
    }
}

fn is_zombie(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            s.rsplit(')')
                .next()
                .is_some_and(|r| r.trim_start().starts_with('Z'))
        })
        .unwrap_or(true)
}

/// Lockstep is bit-identical run after run with zero deadline misses for every valid
/// setting: G in {1, 2, 5, 10}, D in {1, G}, rate in {100, 1000} Hz, two runs each, of the
/// last three seconds of the short scenario (at 1000 Hz and G = 1 a guidance cycle every
/// tick: 3 200 cycles, not 53 000).
#[test]
fn lockstep_is_deterministic_with_no_miss_for_every_period_delay_and_rate() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("det");
    let short = s.scenario("last-seconds", tests::scenarios::LAST_SECONDS_TOML);
    for rate in [100u32, 1000] {
        for g in [1u32, 2, 5, 10] {
            let mut ds = vec![1u32, g];
            ds.dedup();
            for d in ds {
                let mut outs = Vec::new();
                for i in 0..2 {
                    let tag = format!("d{rate}-{g}-{d}-{i}");
                    let (rs, gs, dstr) = (rate.to_string(), g.to_string(), d.to_string());
                    let mut f = start_flight(
                        &mut s,
                        &tag,
                        &[
                            "--clock",
                            "lockstep",
                            "--scenario",
                            p(&short),
                            "--rate-hz",
                            &rs,
                            "--period-ticks",
                            &gs,
                            "--deadline-ticks",
                            &dstr,
                        ],
                    );
                    let done = f.proc.wait(Duration::from_secs(300));
                    let what = format!("rate {rate} Hz, G {g}, D {d}, run {i}");
                    assert!(done.status.success(), "{what}: {}", done.show());
                    let plant = check_plant_files(&f.out, true, &what);
                    assert_eq!(uint(&plant, "/deadline_misses"), 0, "{what}: {plant:#}");
                    outs.push(f.out.clone());
                }
                for file in ["trajectory.csv", "plant.json"] {
                    assert!(
                        read(&outs[0].join(file)) == read(&outs[1].join(file)),
                        "rate {rate} Hz, G {g}, D {d}: {file} differs between two runs"
                    );
                }
                for o in &outs {
                    let _ = std::fs::remove_dir_all(o);
                }
            }
        }
    }
}

/// A non-empty --out is refused (exit 2, naming what is there) unless --overwrite, which
/// empties it first.
#[test]
fn a_non_empty_out_is_refused_unless_overwrite() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("ow");
    let run = s.run("ow");
    let out = s.path("ow");
    std::fs::create_dir_all(out.join("plots")).unwrap();
    std::fs::write(out.join("trajectory.csv"), "old\n").unwrap();
    std::fs::write(out.join("plots/old.svg"), "").unwrap();
    let args = ["--clock", "lockstep", "--no-plots"];
    let done = spawn_cosim_run(&s, &run, &out, &args).wait(LOCKSTEP_LIMIT);
    done.assert_code(2, "");
    let line = done.stderr.trim();
    assert_eq!(line.lines().count(), 1, "{line}");
    assert!(
        line.contains("--out") && line.contains("plots, trajectory.csv"),
        "{line}"
    );
    assert_eq!(
        read(&out.join("trajectory.csv")),
        "old\n",
        "a refusal changed the folder"
    );
    let mut with = args.to_vec();
    with.push("--overwrite");
    let done = spawn_cosim_run(&s, &run, &out, &with).wait(LOCKSTEP_LIMIT);
    assert!(done.status.success(), "{}", done.show());
    assert!(
        !out.join("plots/old.svg").exists(),
        "--overwrite kept an old file"
    );
    check_plant_files(&out, true, "--overwrite");
}

/// A reference that cannot be computed fails within 2 s with exit 2, a message
/// naming the scenario keys, no folder written, and no process left.
#[test]
fn an_unreachable_reference_is_bad_input_within_two_seconds() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("ref");
    for (tag, body, key) in [
        ("isp", "[vehicle]\nisp_s = 0.001\n", "vehicle.isp_s"),
        (
            "h2e6",
            "[target.reference_state]\nh_m = 2e6\n",
            "target.reference_state",
        ),
    ] {
        let scenario = s.scenario(tag, body);
        let run = s.run(tag);
        let out = s.path(tag);
        let start = Instant::now();
        let done = spawn_cosim_run(
            &s,
            &run,
            &out,
            &["--scenario", p(&scenario), "--clock", "lockstep"],
        )
        .wait(Duration::from_secs(30));
        let took = start.elapsed();
        done.assert_code(2, tag);
        assert!(took < Duration::from_secs(2), "{tag}: took {took:?}");
        let line = done.stderr.trim();
        assert_eq!(line.lines().count(), 1, "{tag}: {line}");
        assert!(
            line.contains("no reference") && line.contains(key),
            "{tag}: {line}"
        );
        assert!(!out.exists(), "{tag}: the run folder was created");
        assert!(
            pid_of("plant", &run, Duration::ZERO).is_none(),
            "{tag}: a plant is left"
        );
        assert!(
            pid_of("monitor", &run, Duration::ZERO).is_none(),
            "{tag}: a monitor is left"
        );
        assert!(run_resource_paths(&run).is_empty(), "{tag}: leftovers");
    }
}

/// A lockstep guidance that dies before its first answer does not make the plant
/// wait its whole start-up timeout: the plant ends the flight (lost: no profile) at once.
#[test]
fn a_guidance_dead_before_its_first_answer_ends_the_plant_at_once() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("g0");
    let run = s.run("g0");
    let out = s.path("g0");
    std::fs::create_dir_all(&out).unwrap();
    let common = run_flags(&run, &out, "lockstep");
    let mut g = Proc::spawn("guidance", "g0-guidance", &common, &s.dir);
    assert!(wait_until(Duration::from_secs(20), || out
        .join("reference.json")
        .exists()));
    // Frozen, so that it cannot answer; killed once the plant is waiting.
    signal(g_pid(&mut g), libc::SIGSTOP);
    let mut plant = Proc::spawn("plant", "g0-plant", &common, &s.dir);
    std::thread::sleep(Duration::from_millis(300));
    g.kill9();
    let start = Instant::now();
    let done = plant.wait(Duration::from_secs(20));
    assert!(
        start.elapsed() < Duration::from_secs(1),
        "{:?}",
        start.elapsed()
    );
    done.assert_code(3, "");
    done.assert_stderr_has("died before its first command", "");
    let plant_json = read_json(&out.join("plant.json"));
    assert_eq!(plant_json["complete"], Value::Bool(false));
    assert!(tests::logs::assert_no_iceoryx2_noise(&s.dir) >= 2);
}

fn g_pid(g: &mut Proc) -> u32 {
    assert!(g.running(), "guidance exited early");
    g.pid()
}
