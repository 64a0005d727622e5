//! Process faults: the real `plant`, `guidance` and `monitor`, started by hand over real
//! iceoryx2 and killed with SIGKILL; solver faults forced through scenario values; the
//! permissions of a run's shared-memory files.
//!
//! Build the binaries first: `cargo build --release --workspace`; then
//! `cargo test --release -p tests --test integration faults:: -- --nocapture` prints the measured numbers
//! (detection latencies, rejoin time, /dev/shm counts).
//!
//! Wall time: two real-time flights of the short scenario (the 10 s flight, restarted; one
//! whose plant is killed after ~3 s) and a real-time permission probe (~1 s) hold the suite's
//! CPU gate ([`tests::cpu`]) exclusively; the lockstep tests (20 kill flights of the short
//! scenario, 50 kill cycles, 8 concurrent and 8 sequential flights, solver faults) take it
//! shared and a few seconds each.

use crate::faultkit;

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use faultkit::*;
use shared_types::clock::now_ns;
use shared_types::messages::{GuidanceCommand, StateSample};
use shared_types::service::{
    RunId, SHM_DIR, SWEEP_MIN_AGE, Subscriber, check_root_dir, make_node, run_config,
    run_resource_paths, subscriber_for,
};
use tests::cpu::{lockstep_slot, realtime_slot};

const LOCKSTEP_LIMIT: Duration = Duration::from_secs(60);
const REALTIME_LIMIT: Duration = Duration::from_secs(150);

/// One guidance period (10 ticks at 100 Hz) plus 100 ms: the monitor's detection bound.
const DETECT_BOUND_NS: u64 = 200_000_000;

/// A scratch folder `scratch` and the kT = 0.90 scenario written in it.
fn kt090(scratch: &str) -> (Scratch, PathBuf) {
    let s = Scratch::new(scratch);
    let sc = s.scenario("kt090", &scenario_kt("kT-0.90", 0.90, ""));
    (s, sc)
}

/// A linear flight of `scenario` in `clock` mode, started with a probe subscribed to the
/// plant's states ([`probe_states`]) before the start.
fn probed_flight(
    s: &mut Scratch,
    tag: &str,
    scenario: &Path,
    clock: &'static str,
) -> (Flight, impl Sized + use<>, Subscriber<StateSample>) {
    let mut f = Flight::new(s, tag, scenario, clock, "linear");
    let (probe, states) = probe_states(&f.run);
    f.start_all();
    (f, probe, states)
}

/// A linear lockstep flight of `scenario`, flown, each process having exited 0.
fn flown_ok(s: &mut Scratch, tag: &str, scenario: &Path) -> Flight {
    let mut f = Flight::new(s, tag, scenario, LOCKSTEP, "linear");
    f.fly_ok(LOCKSTEP_LIMIT);
    f
}

/// Waits for the flight's three processes (each within `limit`) and checks that each exited 0
/// without a panic (`tag` leads the message).
fn all_succeeded(f: &mut Flight, limit: Duration, tag: &str) {
    let (plant, guidance, monitor) = f.wait_all(limit);
    for d in [plant.unwrap(), guidance.unwrap(), monitor.unwrap()] {
        assert!(d.status.success(), "{tag}: {}", d.show());
        assert_no_panic(&d);
    }
}

fn assert_no_panic(done: &Done) {
    assert!(!done.stderr.contains("panicked"), "{}", done.show());
}

// ---------------------------------------------------------------------------------------------
// 1. Guidance killed
// ---------------------------------------------------------------------------------------------

/// Guidance killed (SIGKILL) at 20 random ticks of 20 lockstep flights of the short scenario
/// (1019 ticks): the plant finds no live guidance node, flies on with the last profile to
/// its cut-off, counts a miss at every due tick from then on and records every tick; the
/// monitor reports the guidance dead within one guidance period plus 100 ms of the kill.
#[test]
fn guidance_killed_at_20_random_ticks_every_flight_finishes() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("kill20");
    let sc = tests::scenarios::short_burn();
    const SEED: u64 = 0x5eed_0005;
    let mut rng = Rng::new(SEED);
    let kill_ticks: Vec<u64> = (0..20).map(|_| rng.range(20, 900)).collect();
    println!("kill ticks (seed {SEED:#x}): {kill_ticks:?}");
    println!("  #  kill>=  gone_at  misses  ticks  monitor_dead_at  detect_ms");
    let mut finished = 0;
    let mut worst_detect_ns = 0;
    for (i, &kill_at) in kill_ticks.iter().enumerate() {
        // The probe sees a tick some time after the plant flew it: on a loaded machine a
        // lockstep flight can reach its cut-off before the kill lands. Such a flight proves
        // nothing about a dead guidance and is flown again.
        let mut attempt = 0;
        let (f, plant, monitor, kill_ns) = loop {
            attempt += 1;
            let tag = format!("k{i}-{attempt}");
            let (mut f, probe, states) = probed_flight(&mut s, &tag, &sc, LOCKSTEP);
            wait_for_tick(&states, kill_at, Duration::from_secs(30), &mut f);
            let kill_ns = now_ns();
            f.guidance.as_mut().unwrap().kill9();
            let (plant, guidance, monitor) = f.wait_all(LOCKSTEP_LIMIT);
            drop(states);
            drop(probe);
            // Late: the guidance had exited by itself, or the plant flew to its cut-off
            // without finding it gone (killed after the plant's last tick, while it wrote
            // its files).
            let late = guidance.as_ref().is_some_and(|g| g.status.success())
                || crate::common::plant_never_lost_its_guidance(&f.out);
            if !late || attempt == 3 {
                assert!(
                    !late,
                    "flight {i}: in 3 attempts the kill landed after the flight's end"
                );
                break (f, plant.unwrap(), monitor.unwrap(), kill_ns);
            }
            println!("NOTE: flight {i}: the kill landed after the flight's end; flying again");
        };
        assert!(plant.status.success(), "{}", plant.show());
        assert_no_panic(&plant);
        plant.assert_stderr_has("guidance", "");
        // A guidance dying is when an unsilenced iceoryx2 dumps its service config into the
        // plant's log.
        f.assert_quiet_logs();
        let (pj, traj) = check_plant_files(&f.out);
        let gone_at = uint(&pj, "/guidance_gone_at_tick");
        let misses = uint(&pj, "/deadline_misses");
        let n = uint(&pj, "/ticks");
        assert!(gone_at >= kill_at && gone_at < n, "{pj:#}");
        assert!(misses > 0, "{pj:#}");
        // Every miss is a due tick flown without a guidance.
        assert_eq!(misses, uint(&pj, "/guidance_gone_ticks"), "{pj:#}");
        // From the outage on, the last profile flies: the applied command no longer changes.
        let seqs = traj.ints("cmd_seq");
        let ticks = traj.ints("tick");
        let k0 = ticks.iter().position(|&t| t as u64 == gone_at).unwrap();
        assert!(
            seqs[k0..].iter().all(|&q| q == seqs[k0]),
            "flight {i}: the command changed after the guidance died"
        );
        // The monitor saw the flight to its end and the guidance die.
        assert!(monitor.status.success(), "{}", monitor.show());
        let sum = read_json(&f.out.join("summary.json"));
        assert_eq!(sum["complete"], true, "{sum:#}");
        assert_eq!(
            uint(&sum, "/counts/plant_reported_misses"),
            misses,
            "{sum:#}"
        );
        let dead_at = uint(&sum, "/peers/guidance_dead_at_tick");
        let detected = uint(&sum, "/peers/guidance_dead_detected_ns");
        let latency = detected.saturating_sub(kill_ns);
        worst_detect_ns = worst_detect_ns.max(latency);
        println!(
            " {i:2}  {kill_at:5}  {gone_at:7}  {misses:6}  {n:5}  {dead_at:15}  {:9.1}",
            latency as f64 * 1e-6
        );
        assert!(
            latency < DETECT_BOUND_NS,
            "flight {i}: the monitor noticed the dead guidance {:.1} ms after the kill",
            latency as f64 * 1e-6
        );
        finished += 1;
    }
    println!(
        "{finished} of 20 flights finished with every tick recorded; worst monitor detection {:.1} ms",
        worst_detect_ns as f64 * 1e-6
    );
    assert_eq!(finished, 20);
}

/// Guidance killed in real time at a random tick, restarted by hand with the same run id:
/// the plant flies the last profile meanwhile (misses counted), the monitor reports the
/// guidance dead within one guidance period plus 100 ms, the new guidance's first command
/// answers a state at most one guidance period after it was ready, the plant applies the new
/// process's commands (their sequence numbers start again at 1), and the flight meets its
/// primary terminal conditions. The flight is the short scenario's (10 s, 1019 ticks),
/// killed 1.5 to 4 s into it.
#[test]
fn guidance_killed_and_restarted_in_real_time_rejoins_and_guides_to_the_target() {
    let _slot = realtime_slot();
    let mut s = Scratch::new("restart");
    let sc = tests::scenarios::short_burn();
    let mut rng = Rng::new(0x5eed_0105);
    let kill_at = rng.range(150, 400);
    let outage = Duration::from_millis(300);
    println!("real-time kill at tick >= {kill_at} (seed 0x5eed0105), outage {outage:?} + start-up");
    let mut f = Flight::new(&mut s, "rs", &sc, REALTIME, "linear");
    let probe = make_node(&f.run, "probe").unwrap();
    let states = subscriber_for::<StateSample>(&probe).unwrap();
    let commands = subscriber_for::<GuidanceCommand>(&probe).unwrap();
    f.start_all();
    let killed_tick = wait_for_tick(&states, kill_at, Duration::from_secs(60), &mut f);
    let kill_ns = now_ns();
    let mut old = f.guidance.take().unwrap();
    old.kill9();
    let last_old = {
        let mut last = None;
        while let Ok(Some(c)) = commands.receive() {
            last = Some(*c.payload());
        }
        last.expect("no command before the kill")
    };
    std::thread::sleep(outage);
    let spawn_ns = now_ns();
    let newg = f.start_guidance(Duration::from_secs(20));
    let ready_ns = now_ns();
    let ready_tick = newest_tick(&states, killed_tick);
    f.guidance = Some(newg);
    // The new guidance's first command.
    let first_new = loop {
        if let Ok(Some(c)) = commands.receive() {
            let c = *c.payload();
            if c.answers_tick > last_old.answers_tick {
                break c;
            }
        }
        assert!(
            now_ns() - ready_ns < 5_000_000_000,
            "no command from the restarted guidance"
        );
        std::thread::sleep(Duration::from_micros(200));
    };
    all_succeeded(&mut f, REALTIME_LIMIT, "flight");
    drop((states, commands, probe));
    f.assert_quiet_logs();
    let (pj, traj) = check_plant_files(&f.out);
    let misses = uint(&pj, "/deadline_misses");
    let sum = read_json(&f.out.join("summary.json"));
    let detected = uint(&sum, "/peers/guidance_dead_detected_ns");
    let detect = detected.saturating_sub(kill_ns);
    let rejoined_tick = uint(&sum, "/peers/guidance_rejoined_at_tick");
    let period = 10;
    println!(
        "killed at tick {killed_tick} (last old command: seq {} answering {}); \
         monitor: dead at tick {} after {:.1} ms ({}), node alive again at tick {rejoined_tick}",
        last_old.seq,
        last_old.answers_tick,
        uint(&sum, "/peers/guidance_dead_at_tick"),
        detect as f64 * 1e-6,
        sum["peers"]["guidance_dead_how"]
    );
    println!(
        "restart: spawn -> ready {:.1} ms (tick {ready_tick}); first new command seq {} answers \
         tick {} ({} ticks after ready), published {:.1} ms after ready, {:.1} ms after spawn",
        (ready_ns - spawn_ns) as f64 * 1e-6,
        first_new.seq,
        first_new.answers_tick,
        first_new.answers_tick as i64 - ready_tick as i64,
        first_new.stamp_published_ns.saturating_sub(ready_ns) as f64 * 1e-6,
        first_new.stamp_published_ns.saturating_sub(spawn_ns) as f64 * 1e-6
    );
    assert!(
        detect < DETECT_BOUND_NS,
        "the monitor noticed the dead guidance {:.1} ms after the kill",
        detect as f64 * 1e-6
    );
    assert!(rejoined_tick > killed_tick, "{sum:#}");
    // The heartbeat saw the outage too: no cycle report for one period plus 100 ms.
    println!(
        "heartbeat: {} silence(s), first at tick {}",
        sum["peers"]["guidance_silences"], sum["peers"]["guidance_silent_at_tick"]
    );
    assert!(uint(&sum, "/peers/guidance_silences") >= 1, "{sum:#}");
    // Rejoined within one guidance cycle of being ready: the first guidance tick after it
    // subscribed (+2 ticks of slack for the probe's own latency).
    assert!(
        first_new.answers_tick <= ready_tick + period + 2,
        "the restarted guidance first answered tick {} (ready at tick {ready_tick})",
        first_new.answers_tick
    );
    // A new process: its sequence numbers start again.
    assert!(
        first_new.seq < last_old.seq,
        "seq {} vs {}",
        first_new.seq,
        last_old.seq
    );
    // The plant applied the new process's commands: the flown command's seq drops and
    // answers later ticks.
    let seqs = traj.ints("cmd_seq");
    let answers = traj.ints("cmd_answers_tick");
    let ticks = traj.ints("tick");
    let switch = (1..seqs.len())
        .find(|&i| seqs[i] < seqs[i - 1] && answers[i] > answers[i - 1])
        .expect("the plant never flew a command of the restarted guidance");
    // Row k is the state at the end of tick k - 1, flown with the row's command.
    println!(
        "plant flew the first new command (seq {}, answering {}) in tick {}; {} deadline \
         misses during the outage; {} ticks",
        seqs[switch],
        answers[switch],
        ticks[switch] - 1,
        misses,
        uint(&pj, "/ticks")
    );
    assert!(misses > 0, "{pj:#}");
    assert!(answers[switch] as u64 >= first_new.answers_tick);
    // commands.csv: the old process's rows, then the new one's (appended).
    let cmds = Csv::load(&f.out.join("commands.csv"));
    let cseq = cmds.ints("seq");
    assert!(
        (1..cseq.len()).any(|i| cseq[i] == 1 && cseq[i - 1] > 1),
        "commands.csv does not hold both processes' cycles"
    );
    // Guided to the target.
    assert_eq!(sum["complete"], true, "{sum:#}");
    let dh = num(&sum, "/terminal/errors/dh_m");
    let dv = num(&sum, "/terminal/errors/dV_mps");
    println!(
        "terminal errors after the restart: dh {dh:.3e} m, dV {dv:.3e} m/s, dgamma {:.3e} deg",
        num(&sum, "/terminal/errors/dgamma_deg")
    );
    assert!(dh.abs() < 1.0, "dh = {dh} m");
    assert!(dv.abs() < 0.01, "dV = {dv} m/s");
}

/// Lockstep: a guidance killed and restarted by hand with the same run id, (a) at once: the
/// plant, waiting for the due command, finds a live guidance node again (the new one) and
/// re-sends the state it waits on until the new guidance answers it: no tick is flown
/// without guidance; (b) after the plant has flown on without guidance: it finds the new
/// node alive at a later due tick and waits for its commands again. Either way the new
/// process's commands (sequence numbers from 1 again) are flown to cut-off.
#[test]
fn lockstep_plant_waits_again_for_a_restarted_guidance() {
    let _slot = lockstep_slot();
    let (mut s, sc) = kt090("lsrestart");
    for (tag, fly_on) in [("at-once", 0), ("after", 60)] {
        let (mut f, probe, states) = probed_flight(&mut s, &format!("lr-{tag}"), &sc, LOCKSTEP);
        let killed_tick = wait_for_tick(&states, 100, Duration::from_secs(30), &mut f);
        let mut old = f.guidance.take().unwrap();
        old.kill9();
        if fly_on > 0 {
            // Let the plant fly on without guidance for a while.
            wait_for_tick(
                &states,
                killed_tick + fly_on,
                Duration::from_secs(30),
                &mut f,
            );
        }
        let newg = f.start_guidance(Duration::from_secs(20));
        let ready_tick = newest_tick(&states, killed_tick);
        f.guidance = Some(newg);
        all_succeeded(&mut f, LOCKSTEP_LIMIT, tag);
        drop((states, probe));
        f.assert_quiet_logs();
        let (pj, traj) = check_plant_files(&f.out);
        let n = uint(&pj, "/ticks");
        let seqs = traj.ints("cmd_seq");
        let switch = (1..seqs.len()).find(|&i| seqs[i] < seqs[i - 1]);
        println!(
            "lockstep restart {tag}: guidance killed at tick >= {killed_tick}, the new one ready \
             at tick {ready_tick} of {n}; plant: gone at tick {}, {} due ticks flown without \
             guidance ({} misses), saw it back {} time(s), first new command flown in tick {:?}",
            pj["guidance_gone_at_tick"],
            pj["guidance_gone_ticks"],
            pj["deadline_misses"],
            pj["guidance_rejoined"],
            switch.map(|i| traj.ints("tick")[i] - 1)
        );
        assert!(
            ready_tick + 100 < n,
            "{tag}: the flight nearly ended before the restart"
        );
        let i = switch.expect("the plant never flew a command of the restarted guidance");
        assert!(seqs[i] <= 2, "{tag}: seq {}", seqs[i]);
        // From then on only the new process's commands.
        assert!(seqs[i..].windows(2).all(|w| w[1] >= w[0]), "{tag}");
        assert_eq!(
            uint(&pj, "/deadline_misses"),
            uint(&pj, "/guidance_gone_ticks")
        );
        if fly_on > 0 {
            assert!(uint(&pj, "/guidance_gone_ticks") > 0, "{tag}: {pj:#}");
            assert!(uint(&pj, "/guidance_rejoined") >= 1, "{tag}: {pj:#}");
            let sum = read_json(&f.out.join("summary.json"));
            assert!(
                uint(&sum, "/peers/guidance_dead_at_tick") >= killed_tick,
                "{sum:#}"
            );
        }
    }
}

/// Guidance killed while the plant is opening its services (0 to 40 ms after the plant's
/// spawn, lockstep): the plant meets the dead node in the services it opens, which iceoryx2
/// logs as a warning whose origin is the `Debug` form of the service builder (5.6 KB on one
/// line, when iceoryx2's logging is not silenced). Whatever the plant then does, no process log holds
/// iceoryx2 output. `IOX2_LOG_LEVEL=warn` brings the output back (and fails this test).
#[test]
fn guidance_killed_while_the_plant_starts_leaves_no_iceoryx2_output_in_the_logs() {
    let _slot = lockstep_slot();
    let (mut s, sc) = kt090("earlykill");
    let mut codes = Vec::new();
    for (i, delay_ms) in [0u64, 2, 5, 10, 20, 40].into_iter().enumerate() {
        let mut f = Flight::new(&mut s, &format!("ek{i}"), &sc, LOCKSTEP, "linear");
        // A guidance killed before its first command leaves the plant and the monitor
        // waiting: short timeouts.
        f.extra = vec!["--timeout-s".into(), "1".into()];
        f.start_monitor();
        f.wait_monitor_ready(Duration::from_secs(20));
        let g = f.start_guidance(Duration::from_secs(30));
        f.guidance = Some(g);
        let mut a = f.common();
        a.extend(["--start-timeout-s".into(), "1".into()]);
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        f.plant = Some(Proc::spawn("plant", "plant", &a, &f.logs));
        std::thread::sleep(Duration::from_millis(delay_ms));
        f.guidance.as_mut().unwrap().kill9();
        let (plant, _, monitor) = f.wait_all(LOCKSTEP_LIMIT);
        let (plant, monitor) = (plant.unwrap(), monitor.unwrap());
        for d in [&plant, &monitor] {
            assert!(
                d.status.code().is_some(),
                "killed by a signal: {}",
                d.show()
            );
            assert_no_panic(d);
        }
        codes.push((delay_ms, plant.status.code(), monitor.status.code()));
        f.assert_quiet_logs();
    }
    println!("(kill delay ms, plant exit, monitor exit): {codes:?}");
}

/// A second guidance or monitor started by hand with the run id of a live flight, and a
/// second plant of a run that has a live plant node, are refused at their start: exit
/// status 2 and one line naming the run, the process and the live one's pid. The flight
/// then flies undisturbed: no message of the refused processes reached it (no rejected
/// messages), and no log holds iceoryx2 output. (A restarted guidance after a kill is
/// accepted: `lockstep_plant_waits_again_for_a_restarted_guidance`.)
#[test]
fn a_second_plant_guidance_or_monitor_of_a_live_run_is_refused() {
    let _slot = lockstep_slot();
    let (mut s, sc) = kt090("second");
    let mut f = Flight::new(&mut s, "sec", &sc, LOCKSTEP, "linear");
    f.start_monitor();
    f.wait_monitor_ready(Duration::from_secs(20));
    let g = f.start_guidance(Duration::from_secs(30));
    let first_pid = |name: &str, f: &Flight| match name {
        "guidance" => g.pid(),
        _ => f.monitor.as_ref().unwrap().pid(),
    };
    let expect_refused = |d: &Done, name: &str, run: &RunId, pid: u32| {
        d.assert_refused_with(&format!(
            "{name}: --run-id: run {run} already has a live {name} (pid {pid}); stop it or pick another run id"
        ));
    };
    for name in ["guidance", "monitor"] {
        let mut a = f.common();
        if name == "monitor" {
            a.push("--quiet".into());
        }
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let d = Proc::spawn(name, &format!("second-{name}"), &a, &f.logs).wait(LOCKSTEP_LIMIT);
        expect_refused(&d, name, &f.run, first_pid(name, &f));
    }
    f.guidance = Some(g);
    f.start_plant();
    let (plant, guidance, monitor) = f.wait_all(LOCKSTEP_LIMIT);
    for d in [plant.unwrap(), guidance.unwrap(), monitor.unwrap()] {
        assert!(d.status.success(), "{}", d.show());
    }
    let (pj, _) = check_plant_files(&f.out);
    assert_eq!(uint(&pj, "/rejected_messages"), 0, "{pj:#}");
    let sum = read_json(&f.out.join("summary.json"));
    assert_eq!(sum["complete"], true, "{sum:#}");
    assert_eq!(uint(&sum, "/counts/rejected_messages"), 0, "{sum:#}");
    f.assert_quiet_logs();
    // A second plant: this test process holds the run's live "plant" node.
    let run = s.run("sec-plant");
    let out = s.path("sec-plant");
    let holder = make_node(&run, "plant").unwrap();
    let a = [run_flags(&run, &out, LOCKSTEP), vec!["--scenario", p(&sc)]].concat();
    let logs = s.path("sec-plant-logs");
    std::fs::create_dir_all(&logs).unwrap();
    let d = Proc::spawn("plant", "second-plant", &a, &logs).wait(LOCKSTEP_LIMIT);
    drop(holder);
    expect_refused(&d, "plant", &run, std::process::id());
    assert!(!out.join("trajectory.csv").exists());
}

// ---------------------------------------------------------------------------------------------
// 2. Plant killed
// ---------------------------------------------------------------------------------------------

/// Plant killed in real time mid-flight: the guidance and the monitor notice within 1 s, write
/// what they have (commands.csv; summary.json marked incomplete with a reason naming the
/// plant, histograms so far) and exit non-zero with a message naming the plant.
#[test]
fn plant_killed_guidance_and_monitor_notice_within_a_second() {
    let _slot = realtime_slot();
    let mut s = Scratch::new("plantkill");
    let sc = tests::scenarios::short_burn();
    let (mut f, probe, states) = probed_flight(&mut s, "pk", &sc, REALTIME);
    let killed_tick = wait_for_tick(&states, 300, Duration::from_secs(30), &mut f);
    drop((states, probe));
    let kill_ns = now_ns();
    f.plant.as_mut().unwrap().kill9();
    // When each peer exits.
    let mut exited: [Option<u64>; 2] = [None, None];
    let start = Instant::now();
    while exited.iter().any(Option::is_none) && start.elapsed() < Duration::from_secs(20) {
        for (i, p) in [f.guidance.as_mut(), f.monitor.as_mut()]
            .into_iter()
            .enumerate()
        {
            if exited[i].is_none() && !p.unwrap().running() {
                exited[i] = Some(now_ns() - kill_ns);
            }
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    let (_, guidance, monitor) = f.wait_all(Duration::from_secs(5));
    let (guidance, monitor) = (guidance.unwrap(), monitor.unwrap());
    let ms = |ns: Option<u64>| ns.map_or(f64::NAN, |v| v as f64 * 1e-6);
    let sum = read_json(&f.out.join("summary.json"));
    let detect = uint(&sum, "/peers/plant_dead_detected_ns").saturating_sub(kill_ns);
    println!(
        "plant killed at tick >= {killed_tick}: guidance exited after {:.1} ms ({:?}), monitor \
         noticed after {:.1} ms and exited after {:.1} ms ({:?})",
        ms(exited[0]),
        guidance.status.code(),
        detect as f64 * 1e-6,
        ms(exited[1]),
        monitor.status.code()
    );
    println!("guidance: {}", guidance.stderr.trim());
    println!("monitor: {}", monitor.stderr.trim());
    for (d, t) in [(&guidance, exited[0]), (&monitor, exited[1])] {
        d.assert_gave_up_on("plant");
        assert_no_panic(d);
        assert!(
            t.is_some_and(|t| t < 1_000_000_000),
            "{} took {:?} ns",
            d.name,
            t
        );
    }
    assert!(detect < 1_000_000_000, "{sum:#}");
    f.assert_quiet_logs();
    // What they have, written.
    assert_eq!(sum["complete"], false, "{sum:#}");
    let reason = sum["incomplete_reason"].as_str().unwrap_or_default();
    assert!(reason.contains("plant"), "{reason}");
    assert!(uint(&sum, "/counts/ticks") >= killed_tick, "{sum:#}");
    assert!(f.out.join("latency.hlog").is_file());
    let hist = f.out.join("hist/compute.hgrm");
    assert!(
        std::fs::read_to_string(&hist)
            .unwrap()
            .contains("#[Buckets = "),
        "{}",
        hist.display()
    );
    let cmds = Csv::load(&f.out.join("commands.csv"));
    assert!(
        cmds.rows.len() >= 25,
        "commands.csv has {} rows",
        cmds.rows.len()
    );
}

// ---------------------------------------------------------------------------------------------
// 3. Monitor killed
// ---------------------------------------------------------------------------------------------

/// Monitor killed mid-flight (lockstep, the short scenario): plant and guidance fly on
/// unaffected: the trajectory and the commands are identical to those of a flight without
/// the kill, and the plant's own files are complete.
#[test]
fn monitor_killed_plant_and_guidance_fly_on_unaffected() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("monkill");
    let sc = tests::scenarios::short_burn();
    let clean = flown_ok(&mut s, "clean", &sc);

    let (mut f, probe, states) = probed_flight(&mut s, "killed", &sc, LOCKSTEP);
    let at = wait_for_tick(&states, 500, Duration::from_secs(30), &mut f);
    f.monitor.as_mut().unwrap().kill9();
    drop((states, probe));
    let (p, g, _) = f.wait_all(LOCKSTEP_LIMIT);
    let (p, g) = (p.unwrap(), g.unwrap());
    for d in [&p, &g] {
        assert!(d.status.success(), "{}", d.show());
        assert_no_panic(d);
    }
    clean.assert_quiet_logs();
    f.assert_quiet_logs();
    let (pj, _) = check_plant_files(&f.out);
    let (pj0, _) = check_plant_files(&clean.out);
    assert!(!f.out.join("summary.json").exists());
    assert_same_flight(&clean.out, &f.out, "without the kill");
    let b = read(&f.out.join("trajectory.csv"));
    for k in ["/ticks", "/deadline_misses", "/rejected_messages"] {
        assert_eq!(uint(&pj, k), uint(&pj0, k), "{k}");
    }
    assert_eq!(pj["final_state"], pj0["final_state"]);
    assert_eq!(pj["cutoff_s"], pj0["cutoff_s"]);
    println!(
        "monitor killed at tick >= {at}: trajectory.csv ({} bytes) and commands.csv identical \
         to the flight without the kill; {} ticks",
        b.len(),
        uint(&pj, "/ticks")
    );
}

// ---------------------------------------------------------------------------------------------
// 4. Everything killed
// ---------------------------------------------------------------------------------------------

/// The entries of /dev/shm whose name is not a run's (`pmpc_<run id>_...`).
fn unnamed_shm_entries() -> usize {
    std::fs::read_dir(SHM_DIR)
        .map(|d| {
            d.flatten()
                .filter(|e| {
                    !e.file_name()
                        .to_string_lossy()
                        .starts_with(shared_types::service::PREFIX_BASE)
                })
                .count()
        })
        .unwrap_or(0)
}

/// All three processes killed (SIGKILL) mid-flight, 50 times: each next run with a new run
/// id starts and flies without any manual step, and once the last killed run is older than
/// the sweep's age guard, the next run's start removes the killed runs' files: /dev/shm and
/// the iceoryx2 folders hold no file of the 50 runs, and /dev/shm no more entries named for no
/// run than before.
#[test]
fn everything_killed_50_times_leaves_nothing_behind() {
    let _slot = lockstep_slot();
    let (mut s, sc) = kt090("killall");
    // A first run so that the shared folders exist before the count.
    let _warm = flown_ok(&mut s, "warm", &sc);
    let root = ice_root();
    let shm_before = count_entries(Path::new(SHM_DIR), 0);
    let unnamed_before = unnamed_shm_entries();
    let ice_before = count_entries(&root, 3);
    let empty_before = empty_node_dirs();
    let mut runs: Vec<RunId> = Vec::new();
    let mut max_left_runs = 0;
    let t0 = Instant::now();
    for i in 0..50 {
        // What the earlier killed runs left when this one starts.
        let left_runs = runs
            .iter()
            .filter(|r| !run_resource_paths(r).is_empty())
            .count();
        max_left_runs = max_left_runs.max(left_runs);
        let mut f = Flight::new(&mut s, &format!("c{i}"), &sc, LOCKSTEP, "linear");
        f.start_all();
        // Mid-flight: the plant has flown a hundred-odd ticks (a whole lockstep flight writes
        // about 1 MB).
        let traj = f.out.join("trajectory.csv");
        let start = Instant::now();
        while std::fs::metadata(&traj)
            .map(|m| m.len() < 20_000)
            .unwrap_or(true)
        {
            assert!(
                start.elapsed() < Duration::from_secs(20),
                "cycle {i}: the run did not start: plant {}",
                f.plant.as_ref().unwrap().stderr_now()
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        for p in [&mut f.plant, &mut f.guidance, &mut f.monitor] {
            p.as_mut().unwrap().kill9();
        }
        assert!(
            !f.out.join("plant.json").exists(),
            "cycle {i}: the flight ended before the kill"
        );
        runs.push(f.run.clone());
    }
    let cycles = t0.elapsed();
    let left_after_cycles: usize = runs.iter().map(|r| run_resource_paths(r).len()).sum();
    // The next run, started once the last killed run is older than the age guard.
    std::thread::sleep(SWEEP_MIN_AGE + Duration::from_millis(500));
    let _next = flown_ok(&mut s, "next", &sc);
    // The sweep of 50 killed runs, silent: every log of the 51 runs.
    tests::logs::assert_no_iceoryx2_noise(&s.dir);
    let left: Vec<PathBuf> = runs.iter().flat_map(run_resource_paths).collect();
    let shm_after = count_entries(Path::new(SHM_DIR), 0);
    let ice_after = count_entries(&root, 3);
    let empty_after = empty_node_dirs();
    println!(
        "50 kill cycles in {:.1} s; at most {max_left_runs} killed runs' files present at a \
         cycle start (the sweep keeps runs younger than {SWEEP_MIN_AGE:?}); {left_after_cycles} \
         files of the 50 runs right after the last kill, {} after the next run",
        cycles.as_secs_f64(),
        left.len()
    );
    println!(
        "/dev/shm entries: {shm_before} before, {shm_after} after; {} entries: {ice_before} \
         before, {ice_after} after; empty node folders {empty_before} -> {empty_after} \
         (other runs on this machine may add or remove entries meanwhile)",
        root.display()
    );
    assert!(
        left.is_empty(),
        "{} files of the killed runs remain, e.g. {:?}",
        left.len(),
        &left[..left.len().min(5)]
    );
    assert!(
        empty_after <= empty_before,
        "empty node folders left behind"
    );
    // Every entry added meanwhile belongs to another (live) run: none to a run of this test
    // (other tests of this process may fly beside it).
    let prefixes: Vec<String> = s.runs().iter().map(RunId::prefix).collect();
    let ours = |name: &str| prefixes.iter().any(|p| name.starts_with(p.as_str()));
    let added: Vec<String> = std::fs::read_dir(SHM_DIR)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| ours(n))
        .collect();
    assert!(added.is_empty(), "{added:?}");
    // Nothing without a run's name left either: the entries named for no run (other tests'
    // and other processes' runs, all named for theirs, come and go meanwhile) are no more
    // than before.
    assert!(
        unnamed_shm_entries() <= unnamed_before,
        "/dev/shm: {} entries named for no run after, {unnamed_before} before",
        unnamed_shm_entries()
    );
}

// ---------------------------------------------------------------------------------------------
// 5. Eight runs at once
// ---------------------------------------------------------------------------------------------

/// Eight lockstep runs of eight scenarios (kT 0.85 .. 1.15) flown at the same time give
/// byte-identical trajectories and identical commands to the same eight flown one after
/// another.
#[test]
fn eight_concurrent_runs_equal_eight_sequential_runs() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("eight");
    let kts: Vec<f64> = (0..8).map(|i| 0.85 + 0.30 * f64::from(i) / 7.0).collect();
    let scs: Vec<PathBuf> = kts
        .iter()
        .enumerate()
        .map(|(i, kt)| {
            s.scenario(
                &format!("kt{i}"),
                &scenario_kt(&format!("kT-{kt:.3}"), *kt, ""),
            )
        })
        .collect();
    let t = Instant::now();
    let mut seq_out = Vec::new();
    for (i, sc) in scs.iter().enumerate() {
        let mut f = Flight::new(&mut s, &format!("seq{i}"), sc, LOCKSTEP, "linear");
        f.fly_ok(LOCKSTEP_LIMIT);
        seq_out.push(f.out.clone());
    }
    let sequential = t.elapsed();
    let t = Instant::now();
    let mut flights: Vec<Flight> = scs
        .iter()
        .enumerate()
        .map(|(i, sc)| Flight::new(&mut s, &format!("par{i}"), sc, LOCKSTEP, "linear"))
        .collect();
    for f in flights.iter_mut() {
        f.start_monitor();
    }
    for f in flights.iter_mut() {
        f.wait_monitor_ready(Duration::from_secs(30));
    }
    let gs: Vec<Proc> = flights
        .iter_mut()
        .map(|f| f.start_guidance(Duration::from_secs(60)))
        .collect();
    for (f, g) in flights.iter_mut().zip(gs) {
        f.guidance = Some(g);
        f.start_plant();
    }
    for f in flights.iter_mut() {
        f.assert_all_ok(Duration::from_secs(120));
    }
    let concurrent = t.elapsed();
    for (i, (f, so)) in flights.iter().zip(&seq_out).enumerate() {
        let a = std::fs::read(so.join("trajectory.csv")).unwrap();
        let b = std::fs::read(f.out.join("trajectory.csv")).unwrap();
        assert!(a == b, "kT {}: trajectory.csv differs", kts[i]);
        let ca = Csv::load(&so.join("commands.csv"));
        let cb = Csv::load(&f.out.join("commands.csv"));
        let (ra, rb) = (ca.without(&TIMING_COLUMNS), cb.without(&TIMING_COLUMNS));
        let first = (0..ra.len().max(rb.len())).find(|&r| ra.get(r) != rb.get(r));
        assert!(
            first.is_none(),
            "kT {}: commands.csv differs from row {first:?}: {:?} vs {:?} (header {:?})",
            kts[i],
            first.and_then(|r| ra.get(r)),
            first.and_then(|r| rb.get(r)),
            ca.header
        );
        let sum = read_json(&f.out.join("summary.json"));
        assert_eq!(sum["complete"], true, "{sum:#}");
        assert_eq!(uint(&sum, "/counts/rejected_messages"), 0, "{sum:#}");
    }
    println!(
        "8 lockstep runs (kT {:.3} .. {:.3}): {:.2} s one after another, {:.2} s at the same \
         time; trajectories byte-identical, commands identical",
        kts[0],
        kts[7],
        sequential.as_secs_f64(),
        concurrent.as_secs_f64()
    );
}

// ---------------------------------------------------------------------------------------------
// Solver faults
// ---------------------------------------------------------------------------------------------

/// One lockstep flight with scenario `extra`; returns (summary, commands.csv).
fn fault_flight(
    s: &mut Scratch,
    tag: &str,
    mode: &'static str,
    extra: &str,
) -> (serde_json::Value, Csv) {
    let sc = s.scenario(tag, &scenario_kt(tag, 0.90, extra));
    let mut f = Flight::new(s, tag, &sc, LOCKSTEP, mode);
    f.start_all();
    let (p, g, m) = f.wait_all(LOCKSTEP_LIMIT);
    for d in [p.unwrap(), g.unwrap(), m.unwrap()] {
        assert!(d.status.success(), "{tag}: {}", d.show());
        assert_no_panic(&d);
    }
    f.assert_quiet_logs();
    check_plant_files(&f.out);
    let sum = read_json(&f.out.join("summary.json"));
    assert_eq!(sum["complete"], true, "{tag}: {sum:#}");
    (sum, Csv::load(&f.out.join("commands.csv")))
}

/// Each solver fault, forced through scenario values in a real flight: the guidance keeps
/// the previous profile (no correction, predicted miss unchanged), counts a fallback, names
/// the reason in its cycle report (commands.csv `fallback_reason`, summary
/// `counts.fallback_reasons`) and goes on to the end of the flight.
#[test]
fn solver_faults_fall_back_with_their_reason_and_the_flight_goes_on() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("solver");
    // (tag, mode, scenario keys, reason code, reason name)
    // No QP time-limit case: these flights are lockstep, where the QP has an iteration limit
    // only (the time-limit fallback is real time's; guidance unit test
    // `a_lockstep_qp_has_an_iteration_limit_only`, and tests/tests/lockstep_load.rs for a flight).
    let cases: [(&str, &'static str, &str, i64, &str); 3] = [
        // Six primary conditions on two nodes: 5 unknowns for 6 conditions, a singular
        // condensed system.
        (
            "singular",
            "linear",
            "[guidance]\nnodes = 2\nprimary = [\"h\", \"lon\", \"lat\", \"V\", \"gamma\", \"chi\"]\nsecondary = []\n",
            1,
            "singular",
        ),
        (
            "qp-max-iter",
            "qp",
            "[guidance]\nmode = \"qp\"\n[qp]\nmax_iter = 1\n",
            2,
            "solver_status",
        ),
        // Actuator bounds of +-10 deg: the reference profile saturates, the linear step moves
        // clamped nodes and the nonlinear check finds the miss no smaller.
        (
            "miss-grew",
            "linear",
            "[actuator]\nalpha_min_deg = -10.0\nalpha_max_deg = 10.0\nbeta_min_deg = -10.0\nbeta_max_deg = 10.0\n",
            4,
            "miss_grew",
        ),
    ];
    for (tag, mode, extra, code, name) in cases {
        let (sum, cmds) = fault_flight(&mut s, tag, mode, extra);
        let reasons = cmds.ints("fallback_reason");
        let status = cmds.ints("status");
        let corrections = cmds.ints("corrections");
        let (before, after) = (cmds.floats("miss_h_m"), cmds.floats("after_h_m"));
        let hits: Vec<usize> = (0..reasons.len()).filter(|&i| reasons[i] == code).collect();
        let fallbacks = uint(&sum, "/counts/fallbacks");
        let named = uint(&sum, &format!("/counts/fallback_reasons/{name}"));
        println!(
            "{tag}: {} of {} cycles fell back with reason {code} ({name}); summary fallbacks \
             {fallbacks}, {name} {named}; ticks {}",
            hits.len(),
            reasons.len(),
            uint(&sum, "/counts/ticks")
        );
        assert!(
            !hits.is_empty(),
            "{tag}: no cycle fell back with reason {code}"
        );
        assert!(
            fallbacks > 0 && named as usize == hits.len(),
            "{tag}: {sum:#}"
        );
        for &i in &hits {
            assert_eq!(status[i], 2, "{tag}: row {i} status");
            assert_eq!(corrections[i], 0, "{tag}: row {i} corrections");
            assert_eq!(
                before[i], after[i],
                "{tag}: row {i} changed the predicted miss"
            );
        }
        // It went on: cycles after the first fallback.
        assert!(
            hits[0] + 1 < reasons.len(),
            "{tag}: stopped at the first fallback"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// Shared memory access
// ---------------------------------------------------------------------------------------------

/// During a flight, no file of the run in /dev/shm or the iceoryx2 folders is accessible to
/// the group or others (in particular none is writable by them), and the iceoryx2 root is
/// owned by this user or root and not writable by others.
#[test]
fn run_files_are_not_accessible_to_other_users() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let _slot = realtime_slot();
    let mut s = Scratch::new("perm");
    let sc = tests::scenarios::short_burn();
    let (mut f, probe, states) = probed_flight(&mut s, "perm", &sc, REALTIME);
    wait_for_tick(&states, 50, Duration::from_secs(30), &mut f);
    let files = run_resource_paths(&f.run);
    let me = std::fs::metadata(&s.dir).unwrap().uid();
    let mut lines = Vec::new();
    let mut bad = Vec::new();
    for p in &files {
        let m = std::fs::symlink_metadata(p).unwrap();
        let mode = m.permissions().mode() & 0o7777;
        lines.push(format!("{mode:04o} {}", p.display()));
        if mode & 0o077 != 0 || m.uid() != me {
            bad.push(format!("{mode:04o} uid {} {}", m.uid(), p.display()));
        }
    }
    for p in [&mut f.plant, &mut f.guidance, &mut f.monitor] {
        p.as_mut().unwrap().kill9();
    }
    drop((states, probe));
    let kinds: BTreeSet<String> = files
        .iter()
        .map(|p| {
            let n = p.file_name().unwrap().to_string_lossy().into_owned();
            n.rsplit('.').next().unwrap_or_default().to_owned()
        })
        .collect();
    println!(
        "{} files of the running flight, kinds {kinds:?}:",
        files.len()
    );
    for l in &lines {
        println!("  {l}");
    }
    assert!(files.len() > 20, "{files:?}");
    for kind in [
        "data",
        "dynamic",
        "connection",
        "service",
        "node_monitor",
        "global_mgmt",
        "event",
    ] {
        assert!(kinds.contains(kind), "no {kind} file among {kinds:?}");
    }
    assert!(
        bad.is_empty(),
        "accessible to the group or others: {bad:#?}"
    );
    let root = ice_root();
    let rm = std::fs::metadata(&root).unwrap();
    println!(
        "{}: mode {:04o}, uid {}",
        root.display(),
        rm.mode() & 0o7777,
        rm.uid()
    );
    check_root_dir(&run_config(&f.run)).unwrap();
}
