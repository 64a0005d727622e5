use super::*;
use std::sync::atomic::{AtomicUsize, Ordering};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A run id unique to this process and call.
fn unique_run(tag: &str) -> RunId {
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    validate_run_id(&format!("t{}-{tag}-{n}", std::process::id())).unwrap()
}

fn state(run: &RunId, seq: u64) -> StateSample {
    StateSample {
        run_id: run.hash(),
        seq,
        tick: seq,
        t_s: seq as f64 * 0.01,
        x: [6.4e6, 0.0, 0.0, 100.0, 1.5, 0.0, 1.0e5],
        engine_on: 1,
        ..StateSample::zeroed()
    }
}

#[test]
fn run_id_validation() {
    for ok in ["a", "0", "run-1", "2024-06-01-abc", &"x".repeat(32)] {
        let run = validate_run_id(ok).unwrap();
        assert_eq!(run.as_str(), ok);
        assert_eq!(run.prefix(), format!("pmpc_{ok}_"));
    }
    for bad in ["", "-a", "Run", "a_b", "a b", "a/b", "ä", &"x".repeat(33)] {
        let err = validate_run_id(bad).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("run id"), "{msg}");
        assert!(msg.contains("[a-z0-9-]"), "{msg}");
    }
    assert!("ok-1".parse::<RunId>().is_ok());
}

#[test]
fn run_id_hash_is_fnv1a() {
    assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    let a = validate_run_id("foobar").unwrap();
    assert_eq!(a.hash(), 0x8594_4171_f739_67e8);
    assert_ne!(a.hash(), validate_run_id("foobaz").unwrap().hash());
}

#[test]
fn errors_are_send_sync() {
    fn check<T: Send + Sync + std::error::Error + 'static>() {}
    check::<ServiceError>();
    check::<StartError>();
    check::<PortError>();
    check::<TransferError>();
    check::<CleanupError>();
    check::<RunIdError>();
}

#[test]
fn a_refusal_is_found_in_any_wrapper_and_nothing_else_is_one() {
    let refusal = || StartRefusal::RunIdOfAnotherUser {
        run: "r".to_owned(),
        uid: 7,
    };
    let wrapped = [
        anyhow::Error::from(refusal()),
        anyhow::Error::from(StartError::from(refusal())),
        anyhow::Error::from(ServiceError::from(StartError::from(refusal()))),
        anyhow::Error::from(StartError::from(refusal())).context("plant: creating the node"),
    ];
    for e in &wrapped {
        assert!(
            matches!(
                refusal_in(e),
                Some(StartRefusal::RunIdOfAnotherUser { uid: 7, .. })
            ),
            "{e:#}"
        );
        assert!(format!("{e:#}").contains("uid 7 owns its files"), "{e:#}");
    }
    let unsafe_root = StartError::from(UnsafeRoot {
        path: "/tmp/x".into(),
        problem: "it is not a directory".to_owned(),
    });
    assert!(refusal_in(&anyhow::Error::from(unsafe_root)).is_none());
    assert!(refusal_in(&anyhow::anyhow!("something else")).is_none());
}

#[test]
fn config_carries_prefix() {
    let run = validate_run_id("cfg-1").unwrap();
    assert_eq!(run_config(&run).global.prefix.as_str(), "pmpc_cfg-1_");
}

#[test]
fn pubsub_roundtrip_isolation_and_no_leak() {
    let run_a = unique_run("a");
    let run_b = unique_run("b");
    {
        let plant = make_node(&run_a, "plant").unwrap();
        let guidance = make_node(&run_a, "guidance").unwrap();
        let other = make_node(&run_b, "plant").unwrap();

        let publisher = publisher_for::<StateSample>(&plant).unwrap();
        let subscriber = subscriber_for::<StateSample>(&guidance).unwrap();
        let foreign = subscriber_for::<StateSample>(&other).unwrap();
        let notifier = open_notifier(&plant, STATE_EVENT).unwrap();
        let listener = open_listener(&guidance, STATE_EVENT).unwrap();
        let foreign_listener = open_listener(&other, STATE_EVENT).unwrap();

        assert!(!run_resource_paths(&run_a).is_empty());

        let sent = state(&run_a, 7);
        assert_eq!(publish(&publisher, sent).unwrap(), 1);
        notifier.notify().unwrap();

        let wake = wait_event(&listener, Some(Duration::from_secs(2))).unwrap();
        assert_eq!(wake.data, 1);
        let sample = subscriber.receive().unwrap().expect("sample");
        assert_eq!(*sample.payload(), sent);
        assert_eq!(sample.payload().is_valid(run_a.hash()), Ok(()));
        drop(sample);
        assert!(subscriber.receive().unwrap().is_none());

        // The other run shares the service names but sees nothing.
        assert!(foreign.receive().unwrap().is_none());
        assert!(
            wait_event(&foreign_listener, Some(Duration::ZERO))
                .unwrap()
                .is_empty()
        );
        // And a message of the other run would be rejected by the validator.
        assert!(sent.is_valid(run_b.hash()).is_err());

        // Newest-wins draining.
        for seq in 10..15 {
            publish(&publisher, state(&run_a, seq)).unwrap();
        }
        let (latest, n) = receive_latest(&subscriber).unwrap().unwrap();
        assert_eq!((latest.seq, n), (14, 5));
        assert!(receive_latest(&subscriber).unwrap().is_none());
    }
    // Everything dropped: only iceoryx2's persistent node-id counter segment remains.
    let left = run_resource_paths(&run_a);
    assert!(
        left.iter()
            .all(|p| p.to_string_lossy().ends_with(".global_mgmt")),
        "leaked: {left:?}"
    );
    let report = cleanup_empties(&run_a);
    assert_eq!((report.alive, report.failed), (0, 0));
    cleanup_empties(&run_b);
}

#[test]
fn all_topics_and_qos_agree() {
    let run = unique_run("qos");
    {
        let (a, b) = two_nodes(&run, ["guidance", "monitor"]);
        let _p1 = publisher_for::<GuidanceCommand>(&a).unwrap();
        // A restarted guidance may overlap its predecessor...
        let _p2 = publisher_for::<GuidanceCommand>(&b).unwrap();
        // ...but a third publisher is refused.
        assert!(matches!(
            publisher_for::<GuidanceCommand>(&b),
            Err(PortError::CreatePublisher { .. })
        ));
        let _s = subscriber_for::<TickReport>(&b).unwrap();
        let _p = publisher_for::<TickReport>(&a).unwrap();
        let _c = subscriber_for::<CycleReport>(&b).unwrap();
        let _c2 = publisher_for::<CycleReport>(&a).unwrap();
        // A wrong payload type on an existing service is refused with context.
        let err = open_subscriber::<TickReport>(&b, COMMAND).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("command") && msg.contains(run.as_str()),
            "{msg}"
        );
    }
    cleanup_empties(&run);
}

#[test]
fn invalid_names_are_reported() {
    let run = unique_run("names");
    assert!(matches!(
        make_node(&run, &"n".repeat(200)),
        Err(StartError::InvalidNodeName { .. })
    ));
    {
        let node = make_node(&run, "probe").unwrap();
        assert!(matches!(
            open_publisher::<StateSample>(&node, ""),
            Err(PortError::InvalidServiceName { .. })
        ));
    }
    cleanup_run(&run).unwrap();
}

#[test]
fn liveness_alive_dead_absent() {
    let run = unique_run("live");
    let config = run_config(&run);
    assert_eq!(
        liveness_of(&config, ["plant", "guidance"]),
        Some([Liveness::Absent, Liveness::Absent])
    );
    {
        let _plant = make_node(&run, "plant").unwrap();
        let t = std::time::Instant::now();
        let l = liveness_of(&config, ["plant", "guidance"]);
        println!("liveness_of with one node: {:?}", t.elapsed());
        assert_eq!(l, Some([Liveness::Alive, Liveness::Absent]));
    }
    crash_in_child(&run);
    assert_eq!(
        liveness_of(&config, ["plant", "guidance"]),
        Some([Liveness::Absent, Liveness::Dead])
    );
    {
        // A restarted guidance next to its dead predecessor: alive wins.
        let config_no_cleanup = run_config(&run);
        let _g = NodeBuilder::new()
            .name(&NodeName::new("guidance").unwrap())
            .config(&config_no_cleanup)
            .create::<ipc::Service>()
            .unwrap();
        assert_eq!(liveness_of(&config, ["guidance"]), Some([Liveness::Alive]));
    }
    cleanup_empties(&run);
}

#[test]
fn sweep_removes_old_dead_runs_only() {
    let dead = unique_run("sweep-dead");
    let live = unique_run("sweep-live");
    crash_in_child(&dead);
    let crashed = run_resource_paths(&dead);
    assert!(!crashed.is_empty());
    let node = make_node(&live, "plant").unwrap();
    let _p = publisher_for::<StateSample>(&node).unwrap();
    // Young leftovers are kept (another process may just be creating that run's node).
    // Only this test's runs: a zero-age sweep of everything would race other tests
    // that inspect their fresh leftovers.
    let mine = |id: &str| id == dead.as_str() || id == live.as_str();
    let r = loop {
        let r = sweep_runs_where(mine, Duration::from_secs(3600), Duration::from_secs(10));
        if !r.skipped_busy {
            break r;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    assert!(!r.runs_removed.contains(&dead.to_string()), "{r:?}");
    assert_eq!(run_resource_paths(&dead), crashed);
    // Old enough: the dead run goes, the live one stays.
    let r = loop {
        let r = sweep_runs_where(mine, Duration::ZERO, Duration::from_secs(10));
        if !r.skipped_busy {
            break r;
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    println!("{r:?}");
    assert!(r.runs_removed.contains(&dead.to_string()), "{r:?}");
    assert!(!r.runs_removed.contains(&live.to_string()), "{r:?}");
    assert!(run_resource_paths(&dead).is_empty());
    assert!(!run_resource_paths(&live).is_empty());
    drop(_p);
    drop(node);
    cleanup_run(&live).unwrap();
}

#[test]
fn run_files_are_owner_only() {
    use std::os::unix::fs::PermissionsExt;
    let run = unique_run("perm");
    {
        let (a, b) = two_nodes(&run, ["plant", "guidance"]);
        // Every kind of port, kept open while the files are checked.
        let _ports = (
            publisher_for::<StateSample>(&a).unwrap(),
            subscriber_for::<StateSample>(&b).unwrap(),
            open_notifier(&a, STATE_EVENT).unwrap(),
            open_listener(&b, STATE_EVENT).unwrap(),
        );
        let files = run_resource_paths(&run);
        assert!(
            files
                .iter()
                .any(|f| f.to_string_lossy().ends_with(".global_mgmt"))
        );
        for f in &files {
            let mode = std::fs::symlink_metadata(f).unwrap().permissions().mode();
            assert_eq!(
                mode & 0o077,
                0,
                "{} has mode {:o}",
                f.display(),
                mode & 0o7777
            );
        }
    }
    cleanup_run(&run).unwrap();
    assert!(check_root_dir(&run_config(&run)).is_ok());
}

#[test]
fn a_second_live_node_of_a_name_is_refused_a_dead_one_is_not() {
    let run = unique_run("twice");
    {
        let first = make_node(&run, "plant").unwrap();
        let err = make_node(&run, "plant").unwrap_err();
        assert!(err.refusal().is_some(), "{err:?}");
        let msg = err.to_string();
        assert!(
            msg.starts_with("--run-id: run ")
                && msg.contains(run.as_str())
                && msg.contains("already has a live plant")
                && msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        // Other names of the run are not affected.
        let _g = make_node(&run, "guidance").unwrap();
        drop(first);
        // Gone: the name is free again.
        let _again = make_node(&run, "plant").unwrap();
    }
    // A killed guidance (dead node) does not block its restart.
    crash_in_child(&run);
    let config = run_config(&run);
    assert_eq!(liveness_of(&config, ["guidance"]), Some([Liveness::Dead]));
    {
        let _restarted = make_node(&run, "guidance").unwrap();
        assert_eq!(liveness_of(&config, ["guidance"]), Some([Liveness::Alive]));
    }
    cleanup_empties(&run);
}

#[test]
fn two_nodes_of_a_name_created_at_once_never_both_survive() {
    let run = unique_run("race");
    let mut survived = [0usize; 3];
    for _ in 0..20 {
        let barrier = std::sync::Barrier::new(2);
        let (a, b) = std::thread::scope(|s| {
            let go = || {
                barrier.wait();
                make_node(&run, "guidance")
            };
            let a = s.spawn(go);
            let b = s.spawn(go);
            (a.join().unwrap(), b.join().unwrap())
        });
        for r in [&a, &b] {
            if let Err(e) = r {
                assert!(
                    matches!(e, StartError::Refused(StartRefusal::NodeNameTaken { .. })),
                    "unexpected error: {e:?}"
                );
            }
        }
        survived[usize::from(a.is_ok()) + usize::from(b.is_ok())] += 1;
    }
    println!("survivors 0/1/2: {survived:?}");
    assert_eq!(survived[2], 0, "both nodes survived: {survived:?}");
    cleanup_run(&run).unwrap();
}

#[test]
fn the_root_is_per_user_and_used_everywhere() {
    if std::env::var_os(ROOT_ENV).is_some() {
        println!("skipped: {ROOT_ENV} is set");
        return;
    }
    let root = iceoryx2_root();
    assert_eq!(
        root,
        PathBuf::from(format!("/tmp/iceoryx2-{}/", euid())),
        "default root"
    );
    let run = unique_run("root");
    assert_eq!(
        ice_path_to_std(run_config(&run).global.root_path()),
        root,
        "run_config's root"
    );
    {
        let _n = make_node(&run, "probe").unwrap();
        let files = run_resource_paths(&run);
        assert!(
            files.iter().any(|f| f.starts_with(&root)),
            "no file under {}: {files:?}",
            root.display()
        );
        assert!(
            files
                .iter()
                .all(|f| f.starts_with(&root) || f.starts_with(SHM_DIR)),
            "{files:?}"
        );
    }
    cleanup_run(&run).unwrap();
    // The longest run id fits the default root of every uid below 10^9.
    let long = validate_run_id(&"x".repeat(RUN_ID_MAX_LEN)).unwrap();
    assert_eq!(
        "/tmp/iceoryx2-999999999/".len() + long.prefix().len() + SOCKET_NAME_TAIL,
        SOCKET_PATH_MAX
    );
}

const ROOT_CHILD_ENV: &str = "PMPC_SERVICE_TEST_ROOT_RUN";

/// Helper run in a child process by `root_override`: creates a node under the root given
/// in [`ROOT_ENV`] and prints its files, or prints the error.
#[test]
fn root_child() {
    let Some(run) = child_run(ROOT_CHILD_ENV) else {
        return;
    };
    match make_node(&run, "probe") {
        Ok(node) => {
            for f in run_resource_paths(&run) {
                println!("FILE {}", f.display());
            }
            drop(node);
            cleanup_run(&run).unwrap();
        }
        Err(e) => println!("ERROR {e} REFUSAL {}", e.refusal().is_some()),
    }
}

#[test]
fn root_override() {
    let run = unique_run("override");
    let dir = std::env::temp_dir().join(format!("pmpc-root-{}", std::process::id()));
    let child = |root: &str| {
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "service::tests::root_child", "--nocapture"])
            .env(ROOT_CHILD_ENV, run.as_str())
            .env(ROOT_ENV, root)
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let text = child(dir.to_str().unwrap());
    let _ = std::fs::remove_dir_all(&dir);
    let files: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("FILE "))
        .collect();
    assert!(
        files.iter().any(|f| f.starts_with(dir.to_str().unwrap())),
        "{text}"
    );
    assert!(!files.iter().any(|f| f.contains("/iceoryx2-")), "{text}");
    // A relative root, and one too long for the event sockets, are refused.
    let text = child("relative/root");
    assert!(
            text.contains("ERROR PMPC_ICEORYX2_ROOT: iceoryx2 root \"relative/root/\": not an absolute path REFUSAL true"),
            "{text}"
        );
    let text = child(&format!("/tmp/{}", "r".repeat(80)));
    assert!(
        text.contains("unix socket allows") && text.contains("REFUSAL true"),
        "{text}"
    );
    assert!(run_resource_paths(&run).is_empty());
}

#[test]
fn default_log_level_is_error() {
    if std::env::var_os(LOG_LEVEL_ENV).is_some() {
        println!("skipped: {LOG_LEVEL_ENV} is set");
        return;
    }
    assert_eq!(project_log_level(), LogLevel::Error);
}

const CRASH_ENV: &str = "PMPC_SERVICE_TEST_CRASH_RUN";

/// Runs [`crash_child`] for `run` in a child process: leaves a dead guidance node with open
/// ports.
fn crash_in_child(run: &RunId) {
    let status = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "service::tests::crash_child", "--nocapture"])
        .env(CRASH_ENV, run.as_str())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
}

/// The run given to a helper child process in `env`, if this process is that child.
fn child_run(env: &str) -> Option<RunId> {
    let run = std::env::var(env).ok()?;
    Some(validate_run_id(&run).unwrap())
}

/// Two nodes of `run`, named `names`.
fn two_nodes(run: &RunId, names: [&str; 2]) -> (Node<ipc::Service>, Node<ipc::Service>) {
    (
        make_node(run, names[0]).unwrap(),
        make_node(run, names[1]).unwrap(),
    )
}

/// Cleans `run` up and checks that nothing is left.
fn cleanup_empties(run: &RunId) -> CleanupReport {
    let report = cleanup_run(run).unwrap();
    assert!(
        run_resource_paths(run).is_empty(),
        "{:?}",
        run_resource_paths(run)
    );
    report
}

/// Helper run in a child process by `dead_node_cleanup`: opens ports, then exits without
/// running any destructor, like a crash.
#[test]
fn crash_child() {
    let Some(run) = child_run(CRASH_ENV) else {
        return;
    };
    let node = make_node(&run, "guidance").unwrap();
    let publisher = publisher_for::<GuidanceCommand>(&node).unwrap();
    let subscriber = subscriber_for::<StateSample>(&node).unwrap();
    let notifier = open_notifier(&node, COMMAND_EVENT).unwrap();
    let listener = open_listener(&node, STATE_EVENT).unwrap();
    std::mem::forget((node, publisher, subscriber, notifier, listener));
    std::process::exit(0);
}

#[test]
fn dead_node_cleanup() {
    let run = unique_run("crash");
    crash_in_child(&run);
    assert!(!run_resource_paths(&run).is_empty());
    {
        // The crashed guidance's publisher slot is recovered by make_node's cleanup: two
        // new publishers fit.
        let node = make_node(&run, "guidance").unwrap();
        let _p1 = publisher_for::<GuidanceCommand>(&node).unwrap();
        let _p2 = publisher_for::<GuidanceCommand>(&node).unwrap();
        let _s = subscriber_for::<StateSample>(&node).unwrap();
        let _n = open_notifier(&node, COMMAND_EVENT).unwrap();
    }
    let report = cleanup_empties(&run);
    assert_eq!((report.alive, report.failed), (0, 0));
}

#[test]
fn an_empty_shared_memory_file_of_a_dead_creator_is_removed_when_old_only() {
    let run = unique_run("unsized");
    let path = |tag: &str| StdPath::new(SHM_DIR).join(format!("{}{tag}.connection", run.prefix()));
    let old_empty = path("old-empty");
    let young_empty = path("young-empty");
    let old_sized = path("old-sized");
    let old = std::time::SystemTime::now() - Duration::from_secs(10);
    for (p, bytes, mtime) in [
        (&old_empty, 0, Some(old)),
        (&young_empty, 0, None),
        (&old_sized, 8, Some(old)),
    ] {
        let f = std::fs::File::create(p).unwrap();
        f.set_len(bytes).unwrap();
        if let Some(t) = mtime {
            f.set_modified(t).unwrap();
        }
    }
    let removed = remove_unsized_corpses(&run, UNSIZED_MIN_AGE);
    let (a, b, c) = (old_empty.exists(), young_empty.exists(), old_sized.exists());
    for p in [&old_empty, &young_empty, &old_sized] {
        let _ = std::fs::remove_file(p);
    }
    assert_eq!(removed, 1);
    assert!(!a, "the old empty file is a corpse");
    assert!(b, "a young empty file may be a live creator's");
    assert!(c, "a sized file is no corpse");
}
