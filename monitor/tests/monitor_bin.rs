//! End-to-end tests of the `monitor` binary over real iceoryx2: a throwaway publisher plays
//! plant and guidance, the built binary records, the test reads the run folder.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::thread::sleep;
use std::time::{Duration, Instant};

use iceoryx2::prelude::*;
use shared_types::messages::{
    CycleReport, CycleStatus, DeadlineOutcome, FallbackReason, GuidanceCommand, GuidanceMode,
    StateSample, TickReport,
};
use shared_types::service::{
    Publisher, RunId, Topic, cleanup_run, make_node, open_pubsub, publish, publisher_for,
    validate_run_id,
};

const MONITOR: &str = env!("CARGO_BIN_EXE_monitor");

static COUNTER: AtomicUsize = AtomicUsize::new(0);

fn unique_run() -> RunId {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    validate_run_id(&format!("t{}-mon-{n}", std::process::id())).unwrap()
}

/// Removes the run's iceoryx2 leftovers and the output folder, also when a test fails.
/// Declare it first so it drops last (after every node and the child process).
struct RunGuard {
    run: RunId,
    out: PathBuf,
}

impl RunGuard {
    fn new() -> Self {
        let run = unique_run();
        let out = std::env::temp_dir().join(format!("monitor-it-{run}"));
        let _ = fs::remove_dir_all(&out);
        RunGuard { run, out }
    }
}

impl Drop for RunGuard {
    fn drop(&mut self) {
        let _ = cleanup_run(&self.run);
        let _ = fs::remove_dir_all(&self.out);
    }
}

/// Kills the monitor if the test ends before it does.
struct ChildGuard(Option<Child>);

impl ChildGuard {
    fn spawn(guard: &RunGuard, extra: &[&str]) -> Self {
        let mut cmd = Command::new(MONITOR);
        cmd.args(["--run-id", guard.run.as_str(), "--out"])
            .arg(&guard.out)
            .args(["--clock", "lockstep", "--quiet"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        ChildGuard(Some(cmd.spawn().expect("spawn monitor")))
    }

    fn pid(&self) -> i32 {
        self.0.as_ref().unwrap().id() as i32
    }

    fn exited(&mut self) -> bool {
        self.0.as_mut().unwrap().try_wait().unwrap().is_some()
    }

    /// Waits up to `limit` for the monitor to exit; panics (killing it) if it does not.
    fn wait(mut self, limit: Duration) -> Output {
        let deadline = Instant::now() + limit;
        while !self.exited() {
            assert!(
                Instant::now() < deadline,
                "monitor did not exit in {limit:?}"
            );
            sleep(Duration::from_millis(10));
        }
        self.0.take().unwrap().wait_with_output().unwrap()
    }
}

impl Drop for ChildGuard {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Waits until the monitor subscribed to the service of `T`.
fn wait_for_subscriber<T: Topic>(node: &Node<ipc::Service>, child: &mut ChildGuard) {
    let factory = open_pubsub::<T>(node, T::SERVICE).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while factory.dynamic_config().number_of_subscribers() == 0 {
        assert!(!child.exited(), "monitor exited before subscribing");
        assert!(
            Instant::now() < deadline,
            "monitor never subscribed to {}",
            T::SERVICE
        );
        sleep(Duration::from_millis(5));
    }
}

/// A fake plant and guidance: two nodes with the four publishers.
struct Peers {
    state: Publisher<StateSample>,
    tick: Publisher<TickReport>,
    command: Publisher<GuidanceCommand>,
    cycle: Publisher<CycleReport>,
    // Ports first: they must be dropped before their nodes.
    plant: Node<ipc::Service>,
    guidance: Node<ipc::Service>,
}

impl Peers {
    fn new(run: &RunId, child: &mut ChildGuard) -> Self {
        let plant = make_node(run, "plant").unwrap();
        let guidance = make_node(run, "guidance").unwrap();
        wait_for_subscriber::<StateSample>(&plant, child);
        wait_for_subscriber::<TickReport>(&plant, child);
        wait_for_subscriber::<GuidanceCommand>(&guidance, child);
        wait_for_subscriber::<CycleReport>(&guidance, child);
        Peers {
            state: publisher_for(&plant).unwrap(),
            tick: publisher_for(&plant).unwrap(),
            command: publisher_for(&guidance).unwrap(),
            cycle: publisher_for(&guidance).unwrap(),
            plant,
            guidance,
        }
    }
}

const T0: u64 = 1_000_000_000;
const DT_NS: u64 = 10_000_000;

fn state(run: &RunId, k: u64, last: bool) -> StateSample {
    StateSample {
        run_id: run.hash(),
        seq: k,
        tick: k,
        t_s: k as f64 * 0.01,
        x: [
            6.5e6 + k as f64,
            0.01,
            0.03,
            5500.0 + k as f64,
            0.15,
            0.0,
            17_000.0,
        ],
        stamp_tick_start_ns: T0 + k * DT_NS,
        stamp_published_ns: T0 + k * DT_NS + 50_000,
        engine_on: 1,
        last: u8::from(last),
        ..StateSample::zeroed()
    }
}

fn command(run: &RunId, seq: u64, answers: u64) -> GuidanceCommand {
    let published_state = T0 + answers * DT_NS + 50_000;
    let mut c = GuidanceCommand {
        run_id: run.hash(),
        seq,
        answers_tick: answers,
        stamp_state_published_ns: published_state,
        stamp_state_received_ns: published_state + 30_000,
        stamp_solve_start_ns: published_state + 31_000,
        stamp_solve_end_ns: published_state + 2_031_000,
        stamp_published_ns: published_state + 2_040_000,
        mode: GuidanceMode::Linear.as_u8(),
        status: CycleStatus::Corrected.as_u8(),
        ..GuidanceCommand::zeroed()
    };
    c.set_profile(0.0, 300.0, &[0.0, 150.0, 300.0], &[[0.01, 0.0]; 3])
        .unwrap();
    c
}

fn cycle(run: &RunId, seq: u64, answers: u64, status: CycleStatus, last: bool) -> CycleReport {
    CycleReport {
        run_id: run.hash(),
        seq,
        answers_tick: answers,
        target: [6.52e6, 0.03, 0.035, 6700.0, 0.06, 0.0, 11_000.0],
        kt_est: 1.0,
        tf_s: 300.0,
        predict_ns: 700_000,
        linearize_ns: 1_000_000,
        solve_ns: 300_000,
        compute_ns: 2_010_000,
        rejected_messages: 1,
        corrections: u32::from(status == CycleStatus::Corrected),
        status: status.as_u8(),
        fallback_reason: if status == CycleStatus::Fallback {
            FallbackReason::Singular.as_u8()
        } else {
            0
        },
        last: u8::from(last),
        ..CycleReport::zeroed()
    }
}

/// Tick report `k` of a plant flying command `applied` (seq, answered tick) from tick
/// `answered + 1` on; ticks `10 j + 1` are due.
fn tick(run: &RunId, k: u64, applied: Option<(u64, u64)>, last: bool) -> TickReport {
    let due = k % 10 == 1;
    let mut t = TickReport {
        run_id: run.hash(),
        seq: k,
        tick: k,
        wake_lateness_ns: if k % 2 == 0 { 20_000 } else { -1_000 },
        deadline: if due {
            DeadlineOutcome::Met.as_u8()
        } else {
            DeadlineOutcome::NotDue.as_u8()
        },
        deadline_slack_ns: if due { 7_000_000 } else { 0 },
        rejected_messages: 2,
        last: u8::from(last),
        ..TickReport::zeroed()
    };
    if let Some((seq, answers)) = applied {
        let c = command(run, seq, answers);
        t.applied_cmd_seq = seq;
        t.applied_answers_tick = answers;
        t.cmd_published_ns = c.stamp_published_ns;
        t.cmd_received_ns = c.stamp_published_ns + 15_000;
        t.state_published_ns = c.stamp_state_published_ns;
    }
    t
}

/// Plays `ticks` ticks (guidance every 10 ticks, command applied from the next tick on);
/// the last tick carries `last` flags when `finish`. Returns the number of commands.
fn fly(run: &RunId, peers: &Peers, ticks: u64, finish: bool) -> u64 {
    let mut applied = None;
    let mut commands = 0;
    for k in 0..ticks {
        let last = finish && k == ticks - 1;
        assert!(publish(&peers.state, state(run, k, last)).unwrap() >= 1);
        if k % 10 == 0 {
            let seq = commands;
            publish(&peers.command, command(run, seq, k)).unwrap();
            let status = if seq == 0 {
                CycleStatus::Initial
            } else if seq == 2 {
                CycleStatus::Fallback
            } else {
                CycleStatus::Corrected
            };
            publish(&peers.cycle, cycle(run, seq, k, status, last)).unwrap();
            commands += 1;
        }
        publish(&peers.tick, tick(run, k, applied, last)).unwrap();
        if k % 10 == 0 {
            applied = Some((commands - 1, k));
        }
        if k % 5 == 0 {
            sleep(Duration::from_millis(1));
        }
    }
    commands
}

fn read_summary(out: &Path) -> serde_json::Value {
    serde_json::from_slice(&fs::read(out.join("summary.json")).expect("summary.json")).unwrap()
}

fn describe(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A monitor of a fresh run started with the `extra` flags, and the peers it has subscribed
/// to.
fn monitored(extra: &[&str]) -> (RunGuard, RunId, ChildGuard, Peers) {
    let guard = RunGuard::new();
    let run = guard.run.clone();
    let mut child = ChildGuard::spawn(&guard, extra);
    let peers = Peers::new(&run, &mut child);
    (guard, run, child, peers)
}

/// `summary.json` of a monitor that exited 3 (`o`), after checking that it is marked
/// incomplete.
fn incomplete_summary(o: &Output, guard: &RunGuard) -> serde_json::Value {
    assert_eq!(o.status.code(), Some(3), "{}", describe(o));
    let v = read_summary(&guard.out);
    assert_eq!(v["complete"], false);
    v
}

#[test]
fn complete_run_writes_summary_histograms_and_report() {
    let (guard, run, child, peers) = monitored(&["--timeout-s", "20"]);

    // One message of another run: rejected by the monitor.
    let foreign = StateSample {
        run_id: run.hash() ^ 1,
        ..state(&run, 0, false)
    };
    publish(&peers.state, foreign).unwrap();
    let ticks = 32;
    let commands = fly(&run, &peers, ticks, true);
    let o = child.wait(Duration::from_secs(20));
    drop(peers);
    assert_eq!(o.status.code(), Some(0), "{}", describe(&o));

    let v = read_summary(&guard.out);
    assert_eq!(v["run_id"], run.as_str());
    assert_eq!(v["scenario"], "nominal");
    assert_eq!(v["mode"], "linear");
    assert_eq!(v["clock"], "lockstep");
    assert_eq!(v["complete"], true, "{v:#}");
    assert!(v["incomplete_reason"].is_null());
    let c = &v["counts"];
    assert_eq!(c["ticks"], ticks);
    assert_eq!(c["state_samples"], ticks);
    assert_eq!(c["guidance_cycles"], commands);
    assert_eq!(c["commands"], commands);
    assert_eq!(c["gate_skips"], 0);
    assert_eq!(c["fallbacks"], 1);
    assert_eq!(c["fallback_reasons"]["singular"], 1);
    assert_eq!(c["corrections"], commands - 2);
    assert_eq!(c["deadline_misses"], 0);
    assert_eq!(c["plant_reported_misses"], 0);
    // 1 rejected by the monitor + 2 reported by the plant + 1 by the guidance.
    assert_eq!(c["rejected_messages"], 4, "{c:#}");
    assert_eq!(c["rejected_by_monitor"], 1);
    assert_eq!(c["lost_messages"], 0);
    let l = &v["latency_ns"];
    assert_eq!(l["wake_lateness"]["count"], ticks);
    assert_eq!(l["state_to_guidance"]["count"], commands);
    assert_eq!(l["compute"]["count"], commands);
    assert_eq!(l["compute_solve"]["count"], commands);
    // Every command was taken by the plant on the tick after it was computed.
    assert_eq!(l["command_to_plant"]["count"], commands);
    assert_eq!(l["end_to_end"]["count"], commands);
    assert_eq!(l["deadline_slack"]["count"], 4);
    assert_eq!(l["deadline_overrun"]["count"], 0);
    let p = |name: &str, f: &str| l[name][f].as_u64().unwrap();
    assert!((p("command_to_plant", "p50") as i64 - 15_000).abs() < 20);
    assert!((p("end_to_end", "max") as i64 - 2_055_000).abs() < 2_100);
    assert!((l["end_to_end"]["mean"].as_f64().unwrap() - 2_055_000.0).abs() < 2_000.0);
    for name in monitor::HISTOGRAM_NAMES {
        let q: Vec<u64> = ["p50", "p90", "p99", "p999", "max"]
            .iter()
            .map(|f| p(name, f))
            .collect();
        assert!(q.windows(2).all(|w| w[0] <= w[1]), "{name}: {q:?}");
    }
    let t = &v["terminal"];
    assert!((t["cutoff_s"].as_f64().unwrap() - 0.31).abs() < 1e-12);
    assert_eq!(t["final_sample"], true);
    assert!((t["errors"]["dV_mps"].as_f64().unwrap() - (5531.0 - 6700.0)).abs() < 1e-9);
    assert!(t["errors"]["dh_m"].is_number());
    assert!(t["state"]["gamma_deg"].is_number());
    assert!(t["target"]["m_kg"].is_number());

    for name in monitor::HISTOGRAM_NAMES {
        let path = guard.out.join("hist").join(format!("{name}.hgrm"));
        let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "       Value     Percentile TotalCount 1/(1-Percentile)"
        );
        assert!(lines[lines.len() - 3].starts_with("#[Mean    = "));
        assert!(lines[lines.len() - 2].starts_with("#[Max     = "));
        assert!(lines[lines.len() - 1].starts_with("#[Buckets = "));
        let values: Vec<f64> = lines[2..lines.len() - 3]
            .iter()
            .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
            .collect();
        assert!(values.windows(2).all(|w| w[0] <= w[1]), "{name}");
        let count = l[name]["count"].as_u64().unwrap();
        assert_eq!(values.is_empty(), count == 0, "{name}");
        assert!(
            lines[lines.len() - 2].ends_with(&format!("Total count    = {count:12}]")),
            "{name}"
        );
    }
    let hlog = fs::read_to_string(guard.out.join("latency.hlog")).unwrap();
    assert!(hlog.starts_with("#[Histogram log format version 1.3]"));
    assert_eq!(hlog.lines().filter(|l| l.starts_with("Tag=")).count(), 10);
    assert!(hlog.contains("Tag=end_to_end,0.000,"));

    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("complete: yes"), "{stdout}");
    assert!(
        stdout.contains(&format!("run {}", run.as_str())),
        "{stdout}"
    );
    assert!(stdout.contains("end_to_end"), "{stdout}");
}

#[test]
fn silence_times_out_with_exit_3_and_incomplete_summary() {
    let (guard, run, child, peers) = monitored(&["--timeout-s", "1"]);
    fly(&run, &peers, 12, false);
    let started = Instant::now();
    // The peers stay alive but silent.
    let o = child.wait(Duration::from_secs(15));
    assert!(started.elapsed() >= Duration::from_millis(900));
    drop(peers);
    let v = incomplete_summary(&o, &guard);
    assert_eq!(v["incomplete_reason"], "no message from plant for 1 s");
    assert_eq!(v["counts"]["ticks"], 12);
    assert_eq!(v["terminal"]["final_sample"], false);
    assert!(guard.out.join("hist/compute.hgrm").exists());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("complete: NO (no message from plant for 1 s)"),
        "{stdout}"
    );
}

#[test]
fn plant_leaving_early_is_detected_before_the_timeout() {
    let (guard, run, child, peers) = monitored(&["--timeout-s", "60"]);
    fly(&run, &peers, 5, false);
    // Long enough for the monitor's 200 ms liveness check to see the plant alive.
    sleep(Duration::from_millis(700));
    let Peers {
        state,
        tick,
        command,
        cycle,
        plant,
        guidance,
    } = peers;
    drop((state, tick));
    drop(plant);
    let started = Instant::now();
    let o = child.wait(Duration::from_secs(20));
    assert!(started.elapsed() < Duration::from_secs(10));
    drop((command, cycle, guidance));
    let v = incomplete_summary(&o, &guard);
    let reason = v["incomplete_reason"].as_str().unwrap();
    assert!(reason.contains("plant"), "{reason}");
    assert_eq!(v["counts"]["ticks"], 5);
}

#[test]
fn sigterm_writes_incomplete_outputs() {
    let (guard, run, child, peers) = monitored(&["--timeout-s", "60"]);
    fly(&run, &peers, 8, false);
    sleep(Duration::from_millis(100));
    // SAFETY: plain kill(2) of our own child.
    assert_eq!(unsafe { libc::kill(child.pid(), libc::SIGTERM) }, 0);
    let o = child.wait(Duration::from_secs(10));
    drop(peers);
    assert_eq!(o.status.code(), Some(130), "{}", describe(&o));
    let v = read_summary(&guard.out);
    assert_eq!(v["complete"], false);
    assert!(
        v["incomplete_reason"]
            .as_str()
            .unwrap()
            .contains("termination signal")
    );
    assert_eq!(v["counts"]["ticks"], 8);
}

#[test]
fn bad_flags_exit_2_with_a_message_naming_the_flag() {
    struct DirGuard(PathBuf);
    impl Drop for DirGuard {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }
    let dir = std::env::temp_dir().join(format!("monitor-it-flags-{}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    let _dir_guard = DirGuard(dir.clone());
    let file = dir.join("a-file");
    fs::write(&file, b"x").unwrap();
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let under_file = file.join("sub");
    let under_file = under_file.to_str().unwrap();
    let missing = dir.join("missing.toml");
    let missing = missing.to_str().unwrap();
    let id = format!("t{}-mon-flags", std::process::id());
    let id = id.as_str();
    // Flags after `--run-id <id> --out <out>`, one case a line: `flags | what the message
    // names | whether it is our own one-line message`.
    const AFTER_RUN_AND_OUT: &str = "
--timeout-s 0 | (0, 3600] | true
--timeout-s 3601 | --timeout-s | true
--timeout-s -1 | --timeout-s: -1 is out of range: allowed (0, 3600] | true
--timeout-s nan | --timeout-s | true
--timeout-s soon | --timeout-s | false
--clock fast | --clock | false
--bogus | --bogus | false
";
    // (args, needle, our own one-line message?)
    let mut cases: Vec<(Vec<&str>, &str, bool)> = vec![
        (vec![], "--run-id", false),
        (vec!["--run-id", id], "--out", false),
        (vec!["--run-id", "Bad_Id", "--out", out], "--run-id", true),
        (vec!["--run-id", id, "--out", under_file], "--out", true),
        (
            vec!["--run-id", id, "--out", out, "--scenario", missing],
            "--scenario",
            true,
        ),
    ];
    for line in AFTER_RUN_AND_OUT.lines().filter(|l| !l.is_empty()) {
        let cells: Vec<&str> = line.split(" | ").collect();
        let mut args = vec!["--run-id", id, "--out", out];
        args.extend(cells[0].split(' '));
        cases.push((args, cells[1], cells[2] == "true"));
    }
    assert_eq!(cases.len(), 12);
    for (args, needle, one_line) in &cases {
        let o = Command::new(MONITOR).args(args).output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", describe(&o));
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        if *one_line {
            assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
        }
        assert!(o.stdout.is_empty(), "{args:?}");
    }
}

const FAKE_PLANT_ENV: &str = "MONITOR_IT_FAKE_PLANT_RUN";

/// Not a test on its own: when re-executed with `FAKE_PLANT_ENV` set, this plays a plant
/// process that publishes a few states, says so, and waits to be killed.
#[test]
fn fake_plant_process() {
    let Ok(id) = std::env::var(FAKE_PLANT_ENV) else {
        return;
    };
    let run = validate_run_id(&id).unwrap();
    let plant = make_node(&run, "plant").unwrap();
    let factory = open_pubsub::<StateSample>(&plant, StateSample::SERVICE).unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while factory.dynamic_config().number_of_subscribers() == 0 && Instant::now() < deadline {
        sleep(Duration::from_millis(5));
    }
    let publisher: Publisher<StateSample> = publisher_for(&plant).unwrap();
    for k in 0..3 {
        publish(&publisher, state(&run, k, false)).unwrap();
    }
    println!("fake-plant-ready");
    use std::io::Write as _;
    std::io::stdout().flush().unwrap();
    sleep(Duration::from_secs(60));
}

#[test]
fn killed_plant_process_is_detected_as_dead() {
    use std::io::BufRead as _;
    let guard = RunGuard::new();
    let mut child = ChildGuard::spawn(&guard, &["--timeout-s", "60"]);
    let mut plant = ChildGuard(Some(
        Command::new(std::env::current_exe().unwrap())
            .args(["fake_plant_process", "--exact", "--nocapture"])
            .env(FAKE_PLANT_ENV, guard.run.as_str())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    ));
    let stdout = plant.0.as_mut().unwrap().stdout.take().unwrap();
    let ready = std::io::BufReader::new(stdout)
        .lines()
        .map_while(Result::ok)
        .any(|l| l.contains("fake-plant-ready"));
    assert!(ready, "the fake plant did not start");
    assert!(!child.exited());
    sleep(Duration::from_millis(300));
    // SAFETY: plain kill(2) of our own child.
    assert_eq!(unsafe { libc::kill(plant.pid(), libc::SIGKILL) }, 0);
    let _ = plant.0.as_mut().unwrap().wait();
    let started = Instant::now();
    let o = child.wait(Duration::from_secs(20));
    assert!(started.elapsed() < Duration::from_secs(10));
    let v = incomplete_summary(&o, &guard);
    let reason = v["incomplete_reason"].as_str().unwrap();
    assert!(reason.contains("plant process died"), "{reason}");
    assert_eq!(v["counts"]["state_samples"], 3);
    drop(plant);
}
