//! Bad messages: NaN or infinity in a state or a command, a message of another run,
//! a stale or repeated sequence number, a command whose horizon is empty or reversed (or has
//! no nodes), and bad tick and cycle reports, injected through real iceoryx2 publishers of
//! the same run (a node of this test process) into a lockstep flight of the real binaries.
//! Each is ignored, counted in `rejected_messages` by whoever receives it (plant: commands;
//! guidance: states; monitor: all four streams), never applied (the trajectory and the
//! commands are identical to a flight without them) and never makes anything panic.
//!
//! Build the binaries first: `cargo build --release --workspace`.

use crate::faultkit;

use std::time::{Duration, Instant};

use faultkit::*;
use shared_types::messages::{CycleReport, GuidanceCommand, StateSample, TickReport};
use shared_types::service::{make_node, publish, publisher_for, subscriber_for};

const LIMIT: Duration = Duration::from_secs(60);

#[test]
fn bad_messages_are_ignored_counted_and_never_applied() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("badmsg");
    let sc = s.scenario("kt090", &scenario_kt("kT-0.90", 0.90, ""));

    // The flight without bad messages.
    let mut clean = Flight::new(&mut s, "clean", &sc, LOCKSTEP, "linear");
    clean.fly_ok(LIMIT);

    // The same flight with bad messages from a second publisher of each service.
    let mut f = Flight::new(&mut s, "bad", &sc, LOCKSTEP, "linear");
    let hash = f.run.hash();
    let node = make_node(&f.run, "injector").unwrap();
    let states = subscriber_for::<StateSample>(&node).unwrap();
    let commands = subscriber_for::<GuidanceCommand>(&node).unwrap();
    let pub_state = publisher_for::<StateSample>(&node).unwrap();
    let pub_cmd = publisher_for::<GuidanceCommand>(&node).unwrap();
    let pub_tick = publisher_for::<TickReport>(&node).unwrap();
    let pub_cycle = publisher_for::<CycleReport>(&node).unwrap();
    f.start_all();
    // Mid-flight: copies of real messages some 300 ticks old are the templates. Old enough
    // that every receiver has taken the original (a receiver takes the messages of two
    // publishers in no fixed order: a copy of a message it has not read yet would make the
    // original and everything between them look stale), and the monitor's queue (256)
    // would have overflowed before lagging that far.
    let mut seen_states: Vec<StateSample> = Vec::new();
    let mut seen_cmds: Vec<GuidanceCommand> = Vec::new();
    let start = Instant::now();
    while seen_states.last().is_none_or(|s| s.tick < 800) {
        while let Ok(Some(x)) = states.receive() {
            seen_states.push(*x.payload());
        }
        while let Ok(Some(x)) = commands.receive() {
            seen_cmds.push(*x.payload());
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "the flight did not start"
        );
        std::thread::sleep(Duration::from_micros(100));
    }
    let newest = seen_states.last().unwrap().tick;
    let state = *seen_states.iter().find(|s| s.tick + 300 >= newest).unwrap();
    let cmd = *seen_cmds
        .iter()
        .rev()
        .find(|c| c.answers_tick + 400 <= newest && c.answers_tick > 0)
        .expect("no command 400 ticks old");
    assert_eq!(state.is_valid(hash), Ok(()));
    assert_eq!(cmd.is_valid(hash), Ok(()));

    let bad_states: Vec<(&str, StateSample)> = vec![
        ("NaN in x", {
            let mut b = state;
            b.x[3] = f64::NAN;
            b.seq += 1_000;
            b
        }),
        ("infinite accel_sensed", {
            let mut b = state;
            b.accel_sensed[0] = f64::INFINITY;
            b.seq += 1_001;
            b
        }),
        ("another run", {
            let mut b = state;
            b.run_id ^= 1;
            b.seq += 1_002;
            b
        }),
        ("stale seq", StateSample { seq: 1, ..state }),
        ("repeated seq", state),
    ];
    let bad_cmds: Vec<(&str, GuidanceCommand)> = vec![
        ("NaN in node_u", {
            let mut b = cmd;
            b.node_u[0][0] = f64::NAN;
            b.answers_tick += 1_000;
            b
        }),
        ("infinite tf_s", {
            let mut b = cmd;
            b.tf_s = f64::INFINITY;
            b.answers_tick += 1_000;
            b
        }),
        ("another run", {
            let mut b = cmd;
            b.run_id ^= 1;
            b.answers_tick += 1_000;
            b
        }),
        ("empty horizon", {
            let mut b = cmd;
            b.t0_s = b.tf_s;
            b.answers_tick += 1_000;
            b
        }),
        ("reversed horizon", {
            let mut b = cmd;
            b.t0_s = b.tf_s + 10.0;
            b.answers_tick += 1_000;
            b
        }),
        ("no nodes", {
            let mut b = cmd;
            b.n_nodes = 0;
            b.answers_tick += 1_000;
            b
        }),
        (
            "stale seq",
            GuidanceCommand {
                answers_tick: 0,
                seq: 1,
                ..cmd
            },
        ),
        ("repeated seq", cmd),
    ];
    let bad_ticks: Vec<(&str, TickReport)> = vec![
        (
            "another run",
            TickReport {
                run_id: hash ^ 1,
                seq: 1 << 40,
                rejected_messages: 1_000_000,
                ..TickReport::zeroed()
            },
        ),
        (
            "stale seq",
            TickReport {
                run_id: hash,
                seq: 1,
                tick: 0,
                rejected_messages: 1_000_000,
                misses: 1_000_000,
                ..TickReport::zeroed()
            },
        ),
    ];
    let bad_cycles: Vec<(&str, CycleReport)> = vec![(
        "NaN kt_est",
        CycleReport {
            run_id: hash,
            seq: 1 << 40,
            answers_tick: 1 << 40,
            kt_est: f64::NAN,
            rejected_messages: 1_000_000,
            ..CycleReport::zeroed()
        },
    )];
    for (what, b) in &bad_states {
        assert!(
            *what == "stale seq" || *what == "repeated seq" || b.is_valid(hash).is_err(),
            "{what}"
        );
        publish(&pub_state, *b).unwrap();
    }
    for (_, b) in &bad_cmds {
        publish(&pub_cmd, *b).unwrap();
    }
    for (_, b) in &bad_ticks {
        publish(&pub_tick, *b).unwrap();
    }
    for (_, b) in &bad_cycles {
        publish(&pub_cycle, *b).unwrap();
    }
    let injected_at = newest;
    let (p, g, m) = f.wait_all(LIMIT);
    let (p, g, m) = (p.unwrap(), g.unwrap(), m.unwrap());
    drop((
        states, commands, pub_state, pub_cmd, pub_tick, pub_cycle, node,
    ));
    for d in [&p, &g, &m] {
        assert!(d.status.success(), "{}", d.show());
        assert!(!d.stderr.contains("panicked"), "{}", d.show());
    }

    // Never applied: the flight is the clean one.
    let (pj, _) = check_plant_files(&f.out);
    assert!(uint(&pj, "/ticks") > injected_at + 1000, "{pj:#}");
    assert_same_flight(&clean.out, &f.out, "without bad messages");

    // Counted by whoever received them.
    let n_states = bad_states.len() as u64;
    let n_cmds = bad_cmds.len() as u64;
    let n_reports = (bad_ticks.len() + bad_cycles.len()) as u64;
    let sum = read_json(&f.out.join("summary.json"));
    let c = &sum["counts"];
    println!(
        "injected at tick {injected_at} (templates: state of tick {}, command answering {}): \
         {n_states} bad states {:?}, {n_cmds} bad commands {:?}, {n_reports} bad reports",
        state.tick,
        cmd.answers_tick,
        bad_states.iter().map(|b| b.0).collect::<Vec<_>>(),
        bad_cmds.iter().map(|b| b.0).collect::<Vec<_>>()
    );
    println!(
        "rejected: plant.json {}, summary: plant {}, guidance {}, monitor {}, total {}; lost \
         messages {}; last rejection {}",
        uint(&pj, "/rejected_messages"),
        c["rejected_by_plant"],
        c["rejected_by_guidance"],
        c["rejected_by_monitor"],
        c["rejected_messages"],
        c["lost_messages"],
        sum["recording"]["last_rejection"]
    );
    assert_eq!(uint(&pj, "/rejected_messages"), n_cmds, "{pj:#}");
    assert_eq!(uint(&sum, "/counts/rejected_by_plant"), n_cmds, "{sum:#}");
    assert_eq!(
        uint(&sum, "/counts/rejected_by_guidance"),
        n_states,
        "{sum:#}"
    );
    let by_monitor = uint(&sum, "/counts/rejected_by_monitor");
    let all = n_states + n_cmds + n_reports;
    if uint(&sum, "/counts/lost_messages") == 0 {
        assert_eq!(by_monitor, all, "{sum:#}");
        assert_eq!(
            uint(&sum, "/counts/rejected_messages"),
            all + n_cmds + n_states
        );
    } else {
        // The monitor lagged (a loaded machine) more than the templates' age or its queue:
        // a copy read before its original is the newest it has seen, so the original and
        // everything between them look stale, rejected and counted lost (seen: 90
        // rejections for 16 injected, 74 states lost), and an overflow drops injected
        // messages with real ones. Its count says nothing exact then; the plant's and the
        // guidance's above do.
        println!(
            "warning: the monitor lost messages; its rejection count ({by_monitor}) is not checked"
        );
    }
    // The bad reports changed nothing the monitor reports.
    assert_eq!(
        uint(&sum, "/counts/plant_reported_misses"),
        uint(&pj, "/deadline_misses")
    );
    assert_eq!(sum["complete"], true, "{sum:#}");
}
