//! End-to-end tests of the `cosim` launcher with the real binaries over real iceoryx2.
//!
//! The binaries come from [`tests::bins`], which builds them (once per test process) from
//! the current sources into this executable's target folder.
//!
//! Supervision cases use a copy of `cosim` in a scratch folder next to the real `plant` and
//! `guidance` (symbolic links) and a stand-in `monitor` shell script whose behaviour the test
//! sets through the `COSIM_TEST_MONITOR` environment variable (children inherit it).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use shared_types::scenario::Scenario;
use shared_types::service::{RunId, run_resource_paths, validate_run_id};
use tests::bins::bin;
use tests::scratch::{Done, Scratch, p, run_flags, run_piped};

/// A folder in `s` with a hard link (or copy) of `cosim`, links to the real `plant` and
/// `guidance`, and the stand-in `monitor` script.
fn stub_bins(s: &Scratch) -> PathBuf {
    let d = s.dir.join("bin");
    fs::create_dir_all(&d).unwrap();
    let cosim = bin("cosim");
    if fs::hard_link(&cosim, d.join("cosim")).is_err() {
        fs::copy(&cosim, d.join("cosim")).unwrap();
    }
    for name in ["plant", "guidance"] {
        std::os::unix::fs::symlink(bin(name), d.join(name)).unwrap();
    }
    let script = d.join("monitor");
    fs::write(&script, "#!/bin/sh\neval \"$COSIM_TEST_MONITOR\"\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    fs::set_permissions(&script, fs::Permissions::from_mode(0o755)).unwrap();
    d
}

/// Runs `exe` with `args` (and `env`), stopped after `limit` (the test fails then); `during`
/// is called once with its pid right after the start.
fn run_with(
    exe: &Path,
    args: &[&str],
    env: &[(&str, &str)],
    limit: Duration,
    during: impl FnOnce(u32),
) -> Done {
    let mut cmd = Command::new(exe);
    cmd.args(args).envs(env.iter().copied());
    run_piped(
        &mut cmd,
        &format!("{} {args:?}", exe.display()),
        limit,
        during,
    )
}

/// `cosim run --clock lockstep <extra>` from the [`stub_bins`] folder of `s`, the stand-in
/// monitor running the shell script `monitor`: (run id, run folder, what it did).
fn run_stubbed(
    s: &mut Scratch,
    tag: &str,
    monitor: &str,
    extra: &[&str],
) -> (RunId, PathBuf, Done) {
    let bins = stub_bins(s);
    let run = s.run(tag);
    let out = s.dir.join("out");
    let args = [
        vec!["run"],
        run_flags(&run, &out, "lockstep"),
        extra.to_vec(),
    ]
    .concat();
    let env = [("COSIM_TEST_MONITOR", monitor)];
    let ran = run_with(
        &bins.join("cosim"),
        &args,
        &env,
        Duration::from_secs(60),
        |_| {},
    );
    (run, out, ran)
}

fn cosim(args: &[&str]) -> Done {
    run_with(&bin("cosim"), args, &[], Duration::from_secs(120), |_| {})
}

fn assert_no_leftovers(run: &RunId) {
    let left = run_resource_paths(run);
    assert!(left.is_empty(), "run {run} left files behind: {left:?}");
}

/// (a) and (c): a lockstep flight of the built-in scenario writes the run folder, and no
/// iceoryx2 file of the run remains.
#[test]
fn lockstep_run_writes_the_run_folder_and_leaves_nothing_behind() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("l1");
    let run = s.run("l1");
    let out = s.dir.join("a");
    let args = [vec!["run"], run_flags(&run, &out, "lockstep")].concat();
    let ran = cosim(&args);
    assert!(ran.status.success(), "{}", ran.show());
    assert_eq!(
        ran.stdout.lines().last(),
        Some(format!("run {run}: {}", out.display()).as_str()),
        "{}",
        ran.show()
    );

    let files = [
        "trajectory.csv",
        "plant.json",
        "commands.csv",
        "reference.json",
        "scenario.toml",
        "plant.log",
        "guidance.log",
        "monitor.log",
        "summary.json",
    ];
    for f in files {
        let path = out.join(f);
        assert!(path.is_file(), "{} missing\n{}", path.display(), ran.show());
    }
    for f in [
        "trajectory.csv",
        "plant.json",
        "commands.csv",
        "reference.json",
    ] {
        assert!(fs::metadata(out.join(f)).unwrap().len() > 0, "{f} is empty");
    }
    let rows = fs::read_to_string(out.join("trajectory.csv"))
        .unwrap()
        .lines()
        .count();
    assert!(rows > 1000, "trajectory.csv has {rows} lines");

    // The resolved scenario is the built-in thrust-loss case.
    let sc = Scenario::load(&out.join("scenario.toml")).unwrap();
    assert_eq!(sc.name, "kT-0.90");
    assert_eq!(sc.perturbation.k_t, 0.90);

    let plant: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("plant.json")).unwrap()).unwrap();
    assert_eq!(plant["complete"], true, "{plant}");

    let summary: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["run_id"], run.as_str(), "{summary}");
    assert_eq!(summary["complete"], true, "{summary}");
    assert_eq!(summary["scenario"], "kT-0.90", "{summary}");
    assert_eq!(summary["clock"], "lockstep", "{summary}");
    assert_eq!(summary["mode"], "linear", "{summary}");
    // The guidance's final report (it saw the last state and stopped) reached the monitor.
    assert_eq!(summary["recording"]["final_cycle_seen"], true, "{summary}");

    // No iceoryx2 output in plant.log, guidance.log, monitor.log.
    assert_eq!(tests::logs::assert_no_iceoryx2_noise(&out), 3);

    // (c) Nothing of the run stays in /dev/shm or the iceoryx2 root.
    assert_no_leftovers(&run);
}

/// (b) Bad input: status 2, one line on stderr naming the flag or field, no run folder.
#[test]
fn bad_input_exits_2_with_one_line_and_creates_nothing() {
    let _slot = tests::cpu::lockstep_slot();
    let s = Scratch::new("bad");
    let dir = &s.dir;
    let malformed = dir.join("malformed.toml");
    fs::write(&malformed, "name = \"x\"\n[plant\nrate_hz = 100\n").unwrap();
    let unknown = dir.join("unknown.toml");
    fs::write(&unknown, "[plant]\nrate_hz = 100\nwarp_factor = 9\n").unwrap();
    let out_of_range = dir.join("range.toml");
    fs::write(&out_of_range, "[guidance]\nnodes = 99\n").unwrap();
    let file = dir.join("a-file");
    fs::write(&file, "not a folder").unwrap();
    let under_file = file.join("run");
    let missing = dir.join("missing.toml");

    // The flags, separated by spaces, and what the one line must name.
    let mut cases: Vec<(Vec<&str>, &str)> = [
        ("--bogus", "--bogus"),
        ("--nodes 1", "--nodes"),
        ("--nodes 65", "--nodes"),
        ("--rate-hz 0", "--rate-hz"),
        ("--rate-hz 10001", "--rate-hz"),
        ("--period-ticks 0", "--period-ticks"),
        ("--kT 0", "--kT"),
        ("--kT nan", "--kT"),
        ("--kc 3.5", "--kc"),
        ("--kc 0.5 --fault-alpha float", "--kc"),
        ("--fault-beta sideways", "--fault-beta"),
        ("--fault-start-s -1", "--fault-start-s"),
        ("--mode fuzzy", "--mode"),
        ("--clock sundial", "--clock"),
        ("--wake never", "--wake"),
        ("--timeout-s 0", "--timeout-s"),
        ("--period-ticks 10 --deadline-ticks 11", "--deadline-ticks"),
        ("--run-id Bad_ID", "--run-id"),
    ]
    .iter()
    .map(|&(flags, named)| (flags.split(' ').collect(), named))
    .collect();
    cases.extend([
        (vec!["--scenario", p(&missing)], "--scenario"),
        (vec!["--scenario", p(&malformed)], "--scenario"),
        (vec!["--scenario", p(&unknown)], "warp_factor"),
        (vec!["--scenario", p(&out_of_range)], "guidance.nodes"),
        (vec!["--out", p(&under_file)], "--out"),
    ]);
    assert!(cases.len() >= 10);
    for (i, (flags, named)) in cases.iter().enumerate() {
        let out = dir.join(format!("run-{i}"));
        let rid = format!("t{}-b{i}", std::process::id());
        let mut args = vec!["run"];
        args.extend(flags.iter().copied());
        if !flags.contains(&"--out") {
            args.extend(["--out", p(&out)]);
        }
        if !flags.contains(&"--run-id") {
            args.extend(["--run-id", &rid]);
        }
        let ran = cosim(&args);
        let what = format!("case {i} {flags:?}:\n{}", ran.show());
        assert_eq!(ran.status.code(), Some(2), "{what}");
        let lines: Vec<&str> = ran.stderr.lines().collect();
        assert_eq!(lines.len(), 1, "not one line: {what}");
        assert!(lines[0].starts_with("cosim: "), "{what}");
        assert!(lines[0].contains(named), "does not name {named}: {what}");
        assert!(ran.stdout.is_empty(), "{what}");
        assert!(!out.exists(), "run folder created: {what}");
        assert!(
            run_resource_paths(&validate_run_id(&rid).unwrap()).is_empty(),
            "{what}"
        );
    }
    assert!(file.is_file() && !under_file.exists());
    // The scratch folder holds only the files written above.
    let mut left: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    left.sort();
    assert_eq!(
        left,
        ["a-file", "malformed.toml", "range.toml", "unknown.toml"]
    );
}

#[test]
fn plain_cosim_prints_help() {
    let ran = cosim(&[]);
    ran.assert_code(2, "");
    let help = format!("{}{}", ran.stdout, ran.stderr);
    assert!(help.contains("Usage: cosim"), "{}", ran.show());
    assert!(
        help.contains("run") && help.contains("reference"),
        "{}",
        ran.show()
    );
    let ran = cosim(&["run", "--help"]);
    assert!(ran.status.success(), "{}", ran.show());
    for flag in [
        "--scenario",
        "--mode",
        "--kT",
        "--kc",
        "--fault-alpha",
        "--wake",
        "--quiet",
    ] {
        assert!(
            ran.stdout.contains(flag),
            "{flag} not in help:\n{}",
            ran.stdout
        );
    }
}

#[test]
fn reference_runs_guidance_reference() {
    let _slot = tests::cpu::lockstep_slot();
    let s = Scratch::new("ref");
    let out = s.dir.join("ref");
    let ran = cosim(&["reference", "--out", p(&out)]);
    assert!(ran.status.success(), "{}", ran.show());
    assert!(!ran.stdout.is_empty(), "{}", ran.show());
    assert!(out.join("reference.json").is_file());
    let ran = cosim(&["reference", "--scenario", p(&s.dir.join("missing.toml"))]);
    ran.assert_code(2, "");
}

/// A peer that gives up (exit 3) while the plant flies on to its cut-off: the flight is
/// complete and the launcher exits 4, naming the peer and the end of its log; the run is
/// cleaned up.
#[test]
fn a_peer_that_gives_up_while_the_plant_flies_on_gives_status_4() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("t3");
    let (run, out, ran) = run_stubbed(
        &mut s,
        "t3",
        // Gives up once the plant flies (its trajectory file appears): mid-flight.
        "out=$(printf '%s\\n' \"$@\" | sed -n '/^--out$/{n;p;q}'); \
         while [ ! -f \"$out/trajectory.csv\" ]; do sleep 0.01; done; \
         echo 'stub monitor: no message for 10 s' >&2; exit 3",
        &[],
    );
    // The plant flew to its cut-off: the flight is complete, a peer died (status 4).
    ran.assert_code(4, "");
    assert!(
        ran.stderr
            .contains("cosim: monitor: exit status 3 (a peer is gone: timeout)"),
        "{}",
        ran.show()
    );
    ran.assert_stderr_has("  | stub monitor: no message for 10 s", "");
    assert!(
        ran.stdout
            .contains(&format!("run {run}: {}", out.display())),
        "{}",
        ran.show()
    );
    assert_no_leftovers(&run);
}

/// A child that does not exit after the plant is done is stopped after the peer timeout
/// plus a grace period; the flight is complete, so the status is 4 (a peer died).
#[test]
fn a_stuck_child_is_stopped() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("stuck");
    let (run, out, ran) = run_stubbed(&mut s, "stuck", "exec sleep 60", &["--timeout-s", "1"]);
    ran.assert_code(4, "");
    ran.assert_stderr_has("cosim: monitor: did not exit", "");
    ran.assert_stderr_has("stopped by the launcher", "");
    assert!(ran.took < Duration::from_secs(20), "took {:?}", ran.took);
    // The flight itself completed.
    assert!(out.join("plant.json").is_file());
    assert_no_leftovers(&run);
}

/// SIGINT to the launcher stops a real-time flight: the children are terminated, the run is
/// cleaned up and the launcher exits 130.
#[test]
fn sigint_stops_the_run_with_130() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scratch::new("int");
    let run = s.run("int");
    let out = s.dir.join("out");
    let ran = run_with(
        &bin("cosim"),
        &[
            "run",
            "--clock",
            "realtime",
            "--quiet",
            "--run-id",
            run.as_str(),
            "--out",
            p(&out),
        ],
        &[],
        Duration::from_secs(60),
        |pid| {
            // Well into the flight (it lasts about a minute of real time).
            let deadline = Instant::now() + Duration::from_secs(10);
            while !out.join("reference.json").is_file() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(20));
            }
            std::thread::sleep(Duration::from_millis(1500));
            let ok = Command::new("kill")
                .args(["-INT", &pid.to_string()])
                .status()
                .unwrap();
            assert!(ok.success());
        },
    );
    ran.assert_code(130, "");
    ran.assert_stderr_has("interrupted by SIGINT", "");
    assert!(ran.took < Duration::from_secs(15), "took {:?}", ran.took);
    assert_no_leftovers(&run);
}
