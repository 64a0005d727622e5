//! Flights of the real binaries over real iceoryx2: accuracy, determinism, real time versus
//! lockstep, isolation of concurrent runs, latency summaries, cleanup, missing or dying peers
//! and the nominal flight.
//!
//! Build the binaries first: `cargo build --release --workspace`; then
//! `cargo test --release -p tests --test integration cosim_flights:: -- --nocapture` shows the measured
//! numbers (wall times, latency percentiles, deadline misses).
//!
//! Wall time: the one test with real-time flights takes about a minute (the suite's one full
//! ~53 s real-time flight, the one compared with lockstep, and beside it a 10 s flight of the
//! short scenario whose guidance is killed); every other test takes a few seconds. The
//! real-time test holds the suite's CPU gate ([`tests::cpu`]) exclusively and the lockstep
//! tests share it, so that lockstep bursts (which use both cores flat out for a fraction of
//! a second) do not cause deadline misses in the real-time flights. The test that checks the
//! monitor's counts holds it exclusively too: a lockstep flight does not wait for its
//! monitor, which loses messages when it cannot keep up.

use crate::common;

use std::sync::mpsc;
use std::time::{Duration, Instant};

use common::*;
use shared_types::service::{cleanup_run, run_resource_paths};
use tests::cpu::{exclusive_slot, lockstep_slot, realtime_slot};

const LOCKSTEP_LIMIT: Duration = Duration::from_secs(60);
const REALTIME_LIMIT: Duration = Duration::from_secs(100);

/// The `--clock lockstep` flight of the built-in scenario (kT = 0.90, linear).
const LOCKSTEP: [&str; 2] = ["--clock", "lockstep"];

/// Number of `ticks.csv` rows whose deadline outcome is 2 (missed).
fn missed_rows(ticks: &Csv) -> usize {
    ticks.ints("deadline").iter().filter(|&&d| d == 2).count()
}

/// The terminal errors, completeness and counts of a lockstep flight of the built-in
/// scenario, its latency summary, and nothing of the run left after its success.
///
/// What the files say (and what is asserted): `trajectory.csv` has one row per published
/// state sample: the initial state (tick 0, before any tick is flown) and the state after
/// every flown tick, the last one being the cut-off sample (a partial tick, `last == 1`).
/// `ticks.csv` has one row per flown tick (ticks 0 .. N-1), and `counts.ticks` (tick reports)
/// = `plant.json` `ticks` = N. Hence `counts.ticks` = trajectory data rows - 1, the tick
/// column of the trajectory runs 0 ..= N, and `counts.state_samples` = trajectory data rows.
#[test]
fn lockstep_flight_meets_the_primary_conditions() {
    // Alone: the monitor's counts are complete only if it kept up with the flight.
    let _slot = exclusive_slot();
    let mut s = Scratch::new("term");
    // In lockstep nobody waits for the monitor: on a loaded machine its 256-deep queues can
    // overflow (`counts.lost_messages` > 0) and its counts come out short. Such a flight is
    // flown again (at most 3 attempts), since the count relation below needs every message.
    let mut attempt = 0;
    let (out, summary) = loop {
        attempt += 1;
        let run = s.run(&format!("term-{attempt}"));
        let out = s.path(&format!("out-{attempt}"));
        let done = cosim_run(&s, &run, &out, &LOCKSTEP, LOCKSTEP_LIMIT);
        println!(
            "lockstep kT-0.90 flight: cosim wall {:.3} s",
            done.took.as_secs_f64()
        );
        let summary = read_json(&out.join("summary.json"));
        let lost = uint(&summary, "/counts/lost_messages");
        if lost == 0 || attempt == 3 {
            assert_eq!(
                lost, 0,
                "the monitor lost messages in 3 flights: {summary:#}"
            );
            break (out, summary);
        }
        println!("NOTE: attempt {attempt}: the monitor lost {lost} messages; flying again");
    };

    assert_eq!(summary["complete"], true, "{summary:#}");
    assert_eq!(summary["clock"], "lockstep", "{summary:#}");
    assert_eq!(summary["mode"], "linear", "{summary:#}");
    assert_eq!(summary["scenario"], "kT-0.90", "{summary:#}");
    let e = |f: &str| num(&summary, &format!("/terminal/errors/{f}"));
    let (dh, dv, dg, dlat, dchi) = (
        e("dh_m"),
        e("dV_mps"),
        e("dgamma_deg"),
        e("dlat_deg"),
        e("dchi_deg"),
    );
    println!(
        "lockstep terminal errors: dh {dh:.3e} m, dV {dv:.3e} m/s, dgamma {dg:.3e} deg, \
         dlat {dlat:.3e} deg, dchi {dchi:.3e} deg"
    );
    assert!(dh.abs() < 1.0, "dh_m = {dh}");
    assert!(dv.abs() < 0.01, "dV_mps = {dv}");
    assert!(dg.abs() < 1e-4, "dgamma_deg = {dg}");
    assert!(dlat.abs() < 1e-5, "dlat_deg = {dlat}");
    assert!(dchi.abs() < 1e-4, "dchi_deg = {dchi}");
    assert_eq!(uint(&summary, "/counts/deadline_misses"), 0, "{summary:#}");

    let traj = Csv::load(&out.join("trajectory.csv"));
    let ticks_csv = Csv::load(&out.join("ticks.csv"));
    let plant = read_json(&out.join("plant.json"));
    let ticks = uint(&summary, "/counts/ticks");
    let rows = traj.rows.len() as u64;
    println!(
        "lockstep: counts.ticks {ticks}, trajectory.csv data rows {rows}, ticks.csv data rows {}",
        ticks_csv.rows.len()
    );
    assert!(ticks > 1000, "{ticks} ticks");
    assert_eq!(ticks, rows - 1, "counts.ticks vs trajectory.csv data rows");
    assert_eq!(uint(&plant, "/ticks"), ticks, "plant.json ticks");
    assert_eq!(ticks_csv.rows.len() as u64, ticks, "ticks.csv data rows");
    assert_eq!(
        uint(&summary, "/counts/state_samples"),
        rows,
        "state samples"
    );
    assert_eq!(
        traj.ints("tick"),
        (0..=ticks as i64).collect::<Vec<_>>(),
        "trajectory ticks are not 0..=N"
    );
    assert_eq!(
        ticks_csv.ints("tick"),
        (0..ticks as i64).collect::<Vec<_>>(),
        "ticks.csv ticks are not 0..N"
    );
    let last = traj.ints("last");
    assert_eq!(last[last.len() - 1], 1, "last row not marked last");
    assert!(last[..last.len() - 1].iter().all(|&l| l == 0));
    assert_eq!(uint(&summary, "/terminal/tick"), ticks);
    assert_eq!(missed_rows(&ticks_csv), 0);

    println!("{}", check_latency(&summary, "lockstep"));

    // The plots `cosim run` draws from the run folder's files, each a whole SVG
    // with its title; no slack histogram in lockstep (every slack is 0 there).
    for (file, title) in [
        (
            "trajectory.svg",
            "Trajectory: kT-0.90, linear guidance (lockstep)",
        ),
        (
            "convergence.svg",
            "Nominal reference: convergence from a zero control guess",
        ),
        (
            "latency.svg",
            "Guidance latency: kT-0.90, linear (lockstep)",
        ),
    ] {
        let path = out.join("plots").join(file);
        let svg =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{}: not a whole SVG",
            path.display()
        );
        assert!(
            svg.contains(title),
            "{}: no title {title:?}",
            path.display()
        );
    }
    assert!(!out.join("plots").join("slack.svg").exists());
}

/// Two lockstep runs (different run ids and folders) give a byte-identical
/// trajectory and identical deterministic `commands.csv` columns.
#[test]
fn lockstep_runs_are_deterministic() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("det");
    let (ra, rb) = (s.run("det-a"), s.run("det-b"));
    let (oa, ob) = (s.path("a"), s.path("b"));
    cosim_run(&s, &ra, &oa, &LOCKSTEP, LOCKSTEP_LIMIT);
    cosim_run(&s, &rb, &ob, &LOCKSTEP, LOCKSTEP_LIMIT);

    let (ta, tb) = (
        read(&oa.join("trajectory.csv")),
        read(&ob.join("trajectory.csv")),
    );
    assert!(ta.lines().count() > 1000);
    assert!(ta == tb, "trajectory.csv of {ra} and {rb} differ");

    let (ha, ca) = deterministic_commands(&oa.join("commands.csv"));
    let (hb, cb) = deterministic_commands(&ob.join("commands.csv"));
    assert_eq!(ha, hb);
    assert!(ha.iter().any(|h| h == "seq") && ha.iter().any(|h| h == "tf_s"));
    assert!(ca.len() > 100, "{} commands", ca.len());
    assert_eq!(ca.len(), cb.len(), "number of guidance cycles");
    for (i, (x, y)) in ca.iter().zip(&cb).enumerate() {
        assert_eq!(x, y, "commands.csv row {i} differs (columns {ha:?})");
    }
    // The timing columns were really there and are measured values.
    let csv = Csv::load(&oa.join("commands.csv"));
    assert!(csv.ints("predict_ns").iter().any(|&v| v > 0));
}

/// Real time flies as lockstep does, and a real-time plant survives its guidance: two
/// real-time flights flown concurrently (they mostly sleep).
///
/// * Flight K (the short scenario, processes started by hand: monitor, guidance, plant): its
///   guidance is killed with SIGKILL about 2 s into the flight; the plant flies on to its
///   cut-off, exits 0, writes every tick and counts every later due tick as a deadline miss.
/// * Flight R (`cosim run --clock realtime` of the built-in scenario, the suite's one full
///   real-time flight, started once K's guidance is dead): with zero deadline misses its
///   trajectory is byte-identical to a lockstep flight's; with misses the plant's and the
///   monitor's records of them agree and the trajectory equals the lockstep one up to the
///   first missed tick; its latency summary holds every histogram.
#[test]
fn realtime_flights_match_lockstep_and_survive_a_killed_guidance() {
    let started = Instant::now();

    // The lockstep flight R is compared with, flown before the real-time slot is taken (a
    // lockstep flight beside real-time ones would take their cores).
    let mut s = Scratch::new("rt");
    let (rl, rr) = (s.run("rt-ls"), s.run("rt"));
    let (ol, or) = (s.path("lockstep"), s.path("realtime"));
    {
        let _slot = lockstep_slot();
        cosim_run(&s, &rl, &ol, &LOCKSTEP, LOCKSTEP_LIMIT);
    }
    let _slot = realtime_slot();

    let (killed_tx, killed_rx) = mpsc::channel::<()>();
    std::thread::scope(|scope| {
        scope.spawn(move || killed_guidance_flight(killed_tx));

        // Start R once K's guidance is dead (K's start-up and the kill stay out of R's way).
        let _ = killed_rx.recv_timeout(Duration::from_secs(60));
        let done = cosim_run_with_status(&s, &rr, &or, &["--clock", "realtime"], REALTIME_LIMIT);
        println!(
            "real-time kT-0.90 flight: cosim wall {:.3} s",
            done.took.as_secs_f64()
        );
        // The monitor's live status reaches a redirected stderr and the monitor's
        // log as plain lines, never as `\r` redraws.
        let monitor_log = read(&or.join("monitor.log"));
        for (what, text) in [("stderr", &done.stderr), ("monitor.log", &monitor_log)] {
            assert!(!text.contains('\r'), "a \\r in {what}: {text:?}");
            let status = text.lines().filter(|l| l.contains(" cycles ")).count();
            assert!(status >= 1, "no status line in {what}:\n{text}");
        }

        let summary = read_json(&or.join("summary.json"));
        let plant = read_json(&or.join("plant.json"));
        let ticks = Csv::load(&or.join("ticks.csv"));
        assert_eq!(summary["complete"], true, "{summary:#}");
        assert_eq!(summary["clock"], "realtime", "{summary:#}");
        // In real time `cosim run` draws the deadline-slack histogram too.
        let slack = read(&or.join("plots").join("slack.svg"));
        assert!(
            slack.contains("Deadline slack of due ticks: kT-0.90, linear (realtime)"),
            "plots/slack.svg"
        );
        assert_eq!(plant["complete"], true, "{plant:#}");
        let plant_misses = uint(&plant, "/deadline_misses");
        let monitor_misses = uint(&summary, "/counts/deadline_misses");
        let csv_misses = missed_rows(&ticks) as u64;
        println!(
            "real-time: deadline misses plant.json {plant_misses}, summary.json \
             {monitor_misses}, ticks.csv {csv_misses}"
        );
        // Both branches: the plant's and the monitor's records agree.
        assert_eq!(monitor_misses, plant_misses, "summary vs plant.json misses");
        assert_eq!(csv_misses, plant_misses, "ticks.csv vs plant.json misses");
        // Slack is the tick's instant less the due command's publish stamp: negative exactly
        // on the missed ticks, also when the plant itself woke late.
        let deadline = ticks.ints("deadline");
        let slack = ticks.ints("deadline_slack_ns");
        for (i, (&d, &sl)) in deadline.iter().zip(&slack).enumerate() {
            if d != 0 {
                assert_eq!(
                    sl < 0,
                    d == 2,
                    "ticks.csv row {i}: deadline {d}, slack {sl} ns"
                );
            }
        }
        assert_eq!(
            uint(&summary, "/counts/plant_reported_misses"),
            plant_misses
        );

        let traj_rt = read(&or.join("trajectory.csv"));
        let traj_ls = read(&ol.join("trajectory.csv"));
        if plant_misses == 0 {
            println!("real-time: branch taken = 0 misses: comparing files byte for byte");
            assert!(
                traj_rt == traj_ls,
                "real-time flight without deadline misses differs from lockstep"
            );
            let (ha, ca) = deterministic_commands(&or.join("commands.csv"));
            let (hb, cb) = deterministic_commands(&ol.join("commands.csv"));
            assert_eq!(ha, hb);
            assert!(ca == cb, "commands.csv (deterministic columns) differ");
        } else {
            let first =
                ticks.ints("tick")[ticks.ints("deadline").iter().position(|&d| d == 2).unwrap()];
            println!(
                "real-time: branch taken = {plant_misses} misses (first at tick {first}): \
                 records agree; comparing the trajectories up to the first miss"
            );
            // Rows up to and including the state at the missed tick are unaffected by it.
            let n = first as usize + 2; // header + rows of ticks 0..=first
            let a: Vec<&str> = traj_rt.lines().take(n).collect();
            let b: Vec<&str> = traj_ls.lines().take(n).collect();
            assert_eq!(a.len(), n);
            assert!(
                a == b,
                "trajectory differs from lockstep before the first miss"
            );
        }

        // The latency summary of the real-time flight.
        println!("{}", check_latency(&summary, "real-time"));
        for name in [
            "end_to_end",
            "state_to_guidance",
            "compute",
            "wake_lateness",
        ] {
            let c = uint(&summary, &format!("/latency_ns/{name}/count"));
            assert!(c > 0, "real-time latency_ns.{name}.count = 0");
        }
    });
    println!(
        "real-time test wall {:.1} s",
        started.elapsed().as_secs_f64()
    );
}

/// Flight K of the test above, of the short scenario (1019 ticks); tells `killed` once its
/// guidance is dead.
fn killed_guidance_flight(killed: mpsc::Sender<()>) {
    let mut s = Scratch::new("kill");
    let run = s.run("kill");
    let out = s.path("out");
    let sc = short_scenario();
    let common = [
        run_flags(&run, &out, "realtime"),
        vec!["--scenario", p(&sc)],
    ]
    .concat();
    let with = |extra: &[&'static str]| {
        let mut a = common.to_vec();
        a.extend_from_slice(extra);
        a
    };
    let mut monitor = Proc::spawn("monitor", "monitor", &with(&["--quiet"]), &s.dir);
    let mut guidance = Proc::spawn("guidance", "guidance", &with(&["--mode", "linear"]), &s.dir);
    let mut plant = Proc::spawn("plant", "plant", &common, &s.dir);

    // About 2 s into the flight (trajectory rows are flushed every 16 rows).
    let traj = out.join("trajectory.csv");
    let flying = wait_until(Duration::from_secs(40), || {
        std::fs::read_to_string(&traj).is_ok_and(|t| t.lines().count() > 200)
    });
    if !flying {
        let shown: Vec<String> = [&mut plant, &mut guidance, &mut monitor]
            .into_iter()
            .map(|p| p.stop().show())
            .collect();
        panic!("flight K did not reach 2 s\n{}", shown.join("\n"));
    }
    assert!(guidance.running(), "guidance exited early");
    guidance.kill9();
    let kill_at = Instant::now();
    let _ = killed.send(());

    let pd = plant.wait_or(REALTIME_LIMIT, || {
        let t = std::fs::read_to_string(&traj).unwrap_or_default();
        format!(
            "trajectory.csv: {} lines, last {:?}\n{}\n{}",
            t.lines().count(),
            t.lines().last(),
            monitor.stop().show(),
            guidance.stop().show()
        )
    });
    println!(
        "killed guidance: plant flew on for {:.1} s after the kill",
        kill_at.elapsed().as_secs_f64()
    );
    assert!(pd.status.success(), "{}", pd.show());
    assert!(!pd.stderr.contains("panicked"), "{}", pd.show());
    let md = monitor.wait(REALTIME_LIMIT);
    assert!(md.status.success(), "{}", md.show());

    let plant_json = read_json(&out.join("plant.json"));
    let traj = Csv::load(&out.join("trajectory.csv"));
    let ticks = Csv::load(&out.join("ticks.csv"));
    let n = uint(&plant_json, "/ticks");
    let misses = uint(&plant_json, "/deadline_misses");
    assert_eq!(plant_json["complete"], true, "{plant_json:#}");
    assert!(n > 1000, "{n} ticks");
    // Every tick: trajectory ticks 0..=N, ticks.csv 0..N, the last row is the cut-off.
    assert_eq!(traj.ints("tick"), (0..=n as i64).collect::<Vec<_>>());
    assert_eq!(ticks.ints("tick"), (0..n as i64).collect::<Vec<_>>());
    let last = traj.ints("last");
    assert_eq!(
        *last.last().unwrap(),
        1,
        "last trajectory row has last != 1"
    );
    assert!(last[..last.len() - 1].iter().all(|&l| l == 0));

    // It counted the misses: every due tick after the last command it got is a miss.
    let answered = *traj.ints("cmd_answers_tick").last().unwrap();
    let deadline = ticks.ints("deadline");
    let after: Vec<i64> = ticks
        .ints("tick")
        .iter()
        .zip(&deadline)
        .filter(|(t, d)| **t > answered + 1 && **d != 0)
        .map(|(_, d)| *d)
        .collect();
    println!(
        "killed guidance: last command answered tick {answered}; {} due ticks after it; \
         plant.json deadline_misses {misses}",
        after.len()
    );
    assert!(
        answered < n as i64 / 2,
        "the guidance answered tick {answered} of {n}: was it killed?"
    );
    assert!(misses > 0, "{plant_json:#}");
    // About 80 of the short flight's ~100 guidance ticks come after the kill.
    assert!(after.len() > 50, "{} due ticks after the kill", after.len());
    assert!(
        after.iter().all(|&d| d == 2),
        "a due tick after the kill was not missed"
    );
    assert_eq!(
        missed_rows(&ticks) as u64,
        misses,
        "ticks.csv vs plant.json misses"
    );
    let summary = read_json(&out.join("summary.json"));
    assert_eq!(
        uint(&summary, "/counts/deadline_misses"),
        misses,
        "{summary:#}"
    );

    // No iceoryx2 output in the three processes' logs, the guidance's death included.
    tests::logs::assert_no_iceoryx2_noise(&s.dir);

    // The killed guidance's stale resources and the rest go with cleanup_run.
    let report = cleanup_run(&run).unwrap();
    assert_eq!(report.alive, 0, "{report:?}");
    let left = run_resource_paths(&run);
    assert!(left.is_empty(), "run {run} left files behind: {left:?}");
}

/// Two lockstep runs started at the same time with different run ids both
/// complete, reject no message and fly the same trajectory as a solo run.
#[test]
fn concurrent_lockstep_runs_are_isolated() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("iso");
    let (r0, r1, r2) = (s.run("iso-solo"), s.run("iso-a"), s.run("iso-b"));
    let (o0, o1, o2) = (s.path("solo"), s.path("a"), s.path("b"));
    cosim_run(&s, &r0, &o0, &LOCKSTEP, LOCKSTEP_LIMIT);
    let solo = read(&o0.join("trajectory.csv"));

    let mut a = spawn_cosim_run(&s, &r1, &o1, &LOCKSTEP);
    let mut b = spawn_cosim_run(&s, &r2, &o2, &LOCKSTEP);
    let (da, db) = (a.wait(LOCKSTEP_LIMIT), b.wait(LOCKSTEP_LIMIT));
    println!(
        "concurrent lockstep runs: {:.3} s and {:.3} s",
        da.took.as_secs_f64(),
        db.took.as_secs_f64()
    );
    for (done, run, out) in [(&da, &r1, &o1), (&db, &r2, &o2)] {
        check_cosim_success(done, run, out);
        let summary = read_json(&out.join("summary.json"));
        assert_eq!(summary["complete"], true, "{run}: {summary:#}");
        assert_eq!(summary["run_id"], run.as_str());
        assert_eq!(
            uint(&summary, "/counts/rejected_messages"),
            0,
            "{run}: {summary:#}"
        );
        // Not asserted: on 2 cores two lockstep flights can outrun their monitors (see
        // lockstep_flight_meets_the_primary_conditions); that is no cross-talk.
        println!(
            "{run}: monitor lost_messages {}",
            uint(&summary, "/counts/lost_messages")
        );
        let traj = read(&out.join("trajectory.csv"));
        assert!(
            traj == solo,
            "{run}: trajectory differs from the solo run's"
        );
    }
}

/// A failed run leaves nothing after cleanup: a lockstep plant without guidance gives up after --start-timeout-s,
/// names the guidance, does not panic, and after cleanup_run nothing of the run remains.
#[test]
fn a_failed_run_leaves_nothing_after_cleanup() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("fail");
    let run = s.run("fail");
    let out = s.path("out");
    let args = [
        run_flags(&run, &out, "lockstep"),
        vec!["--start-timeout-s", "1"],
    ]
    .concat();
    let done = Proc::spawn("plant", "plant", &args, &s.dir).wait(Duration::from_secs(30));
    println!("lone lockstep plant (start timeout 1 s): {}", done.show());
    done.assert_gave_up_on("guidance");
    assert!(!done.stderr.contains("panicked"), "{}", done.show());
    tests::logs::assert_no_iceoryx2_noise(&s.dir);
    println!("left before cleanup_run: {:?}", run_resource_paths(&run));
    let report = cleanup_run(&run).unwrap();
    assert_eq!((report.alive, report.failed), (0, 0), "{report:?}");
    assert_no_leftovers(&run);
}

/// In lockstep, a plant alone and a guidance alone give up after their timeout
/// with a message naming the missing peer, without panicking.
#[test]
fn lockstep_processes_alone_name_the_missing_peer() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("lone");
    let (rp, rg) = (s.run("lone-p"), s.run("lone-g"));
    let (op, og) = (s.path("plant"), s.path("guidance"));
    let sc = kt090_scenario();
    let mut plant = Proc::spawn(
        "plant",
        "plant",
        &[
            "--run-id",
            rp.as_str(),
            "--out",
            p(&op),
            "--scenario",
            p(&sc),
            "--clock",
            "lockstep",
            "--start-timeout-s",
            "2",
        ],
        &s.dir,
    );
    let mut guidance = Proc::spawn(
        "guidance",
        "guidance",
        &[
            "--run-id",
            rg.as_str(),
            "--out",
            p(&og),
            "--scenario",
            p(&sc),
            "--clock",
            "lockstep",
            "--mode",
            "linear",
            "--timeout-s",
            "2",
        ],
        &s.dir,
    );
    let (pd, gd) = (
        plant.wait(Duration::from_secs(30)),
        guidance.wait(Duration::from_secs(30)),
    );
    println!(
        "lone plant: {:?} after {:.3} s: {}\nlone guidance: {:?} after {:.3} s: {}",
        pd.status,
        pd.took.as_secs_f64(),
        pd.stderr.trim(),
        gd.status,
        gd.took.as_secs_f64(),
        gd.stderr.trim()
    );
    for (d, peer) in [(&pd, "guidance"), (&gd, "plant")] {
        d.assert_gave_up_on(peer);
        assert!(!d.stderr.contains("panicked"), "{}", d.show());
        // It waited for its timeout, and not much longer.
        assert!(d.took >= Duration::from_millis(1900), "{}", d.show());
        assert!(d.took < Duration::from_secs(4), "{}", d.show());
    }
    for run in [&rp, &rg] {
        cleanup_run(run).unwrap();
        assert_no_leftovers(run);
    }
}

/// A lockstep nominal flight (`--kT 1.0`, the default 100 Hz plant and 10 Hz guidance): the
/// flag reaches the scenario echoed in the run folder, and the flight meets its five primary
/// conditions without a deadline miss.
///
/// How fast the whole launcher flies it is measured in BENCHMARKS.md ("Batch: lockstep
/// flights and the paper table"), not asserted here; the measured wall time is printed.
#[test]
fn lockstep_nominal_flight_meets_the_primary_conditions() {
    let _slot = lockstep_slot();
    let mut s = Scratch::new("nom");
    let run = s.run("nom");
    let out = s.path("out");
    let done = cosim_run(
        &s,
        &run,
        &out,
        &["--clock", "lockstep", "--no-plots", "--kT", "1.0"],
        LOCKSTEP_LIMIT,
    );
    let summary = read_json(&out.join("summary.json"));
    let scenario = read(&out.join("scenario.toml"));
    assert!(scenario.contains("rate_hz = 100"), "{scenario}");
    assert!(scenario.contains("period_ticks = 10"), "{scenario}");
    assert!(scenario.contains("kT = 1.0"), "{scenario}");
    assert_eq!(summary["complete"], true, "{summary:#}");
    println!(
        "lockstep nominal (kT 1.0) flight: cosim wall {:.3} s, monitor recording {:.3} s, \
         {} ticks, {} guidance cycles, dh {:.2e} m",
        done.took.as_secs_f64(),
        num(&summary, "/recording/duration_s"),
        uint(&summary, "/counts/ticks"),
        uint(&summary, "/counts/guidance_cycles"),
        num(&summary, "/terminal/errors/dh_m")
    );
    assert_eq!(uint(&summary, "/counts/deadline_misses"), 0, "{summary:#}");
    let conds = summary["terminal"]["conditions"]
        .as_array()
        .unwrap_or_else(|| panic!("no terminal.conditions in {summary:#}"));
    let primary: Vec<&serde_json::Value> = conds
        .iter()
        .filter(|c| c["priority"] == "primary")
        .collect();
    assert_eq!(primary.len(), 5, "{conds:#?}");
    for c in primary {
        assert_eq!(c["met"], true, "{c:#}");
    }
}
