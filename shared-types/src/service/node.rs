//! Creating a process's node, refusing a second one of its name, and leaving a run.

use super::*;

/// Creates the node `name` of run `run`.
///
/// First refuses a bad or unsafe iceoryx2 root ([`check_root_setting`], [`check_root_dir`])
/// and a run id another user's run has ([`StartRefusal::RunIdOfAnotherUser`]), sweeps the
/// dead runs of other ids ([`sweep_dead_runs`], at most [`SWEEP_BUDGET`]), removes the stale
/// resources of dead nodes of this run (a crashed predecessor's publisher would otherwise
/// occupy one of the [`qos::MAX_PUBLISHERS`] slots; a killed process's node never blocks its
/// restart), silently on success; then refuses a second live node of the same name
/// ([`StartRefusal::NodeNameTaken`]), creates the node with [`run_config`] and makes the
/// run's node-id counter owner-only (see the module docs).
///
/// Two processes creating the same name at the same instant: both may pass the first check
/// before either node exists, so each looks again once its own node exists and gives way if
/// another live node of the name is listed. The one whose second look comes first either
/// sees the other (both give way: nothing runs twice, both exit with the error) or does not,
/// and then the other's node was not created yet, so the other's second look, which comes
/// after its creation, sees the first one's node and gives way. So at most one survives; if
/// both give way, start one again. Not covered: a node whose details iceoryx2 cannot read
/// (another user's, or corrupted), which the list does not name.
pub fn make_node(run: &RunId, name: &str) -> Result<Node<ipc::Service>, StartError> {
    make_node_with(run, name, |_| {})
}

/// [`make_node`] whose node has the run's config ([`run_config`]) changed by `tune` first:
/// how long its opens wait for a resource another process is creating
/// (`global.creation_timeout`), whether they clean up the dead nodes they find
/// (`global.service.cleanup_dead_nodes_on_open`). The checks and the cleanup before the
/// node is created are [`make_node`]'s.
pub fn make_node_with(
    run: &RunId,
    name: &str,
    tune: impl FnOnce(&mut Config),
) -> Result<Node<ipc::Service>, StartError> {
    let mut config = run_config(run);
    tune(&mut config);
    let node_name = NodeName::new(name).map_err(|source| StartError::InvalidNodeName {
        run: run.to_string(),
        name: name.to_owned(),
        source,
    })?;
    check_root_setting(run)?;
    check_root_dir(&config)?;
    check_run_owner(run)?;
    // Leftovers of other runs whose processes all died: nobody else would remove them.
    sweep_dead_runs(Some(run), SWEEP_MIN_AGE, SWEEP_BUDGET);
    clean_dead_nodes(run, &config)?;
    refuse_live_namesake(run, &config, name, None)?;
    let node = NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .create::<ipc::Service>()
        .map_err(|source| StartError::CreateNode {
            run: run.to_string(),
            name: name.to_owned(),
            source,
        })?;
    // On refusal the node is dropped here, which removes it again.
    refuse_live_namesake(run, &config, name, Some(&node))?;
    restrict_node_counter(run);
    Ok(node)
}

/// Refuses when the run has a live node named `name` other than `mine` (see [`make_node`]
/// for the race the second call, with `mine`, settles).
fn refuse_live_namesake(
    run: &RunId,
    config: &Config,
    name: &str,
    mine: Option<&Node<ipc::Service>>,
) -> Result<(), StartRefusal> {
    if !ice_path_to_std(&config.global.node_dir()).exists() {
        return Ok(());
    }
    let mut blocking = Vec::new();
    let listed = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(v) = &state
            && v.details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == name)
            && mine.is_none_or(|n| n.id() != v.id())
        {
            blocking.push(v.id().pid::<ipc::Service>().ok().map(|p| p.value() as u32));
        }
        CallbackProgression::Continue
    });
    // An unreadable node list is not a reason to refuse: creating the node reports the
    // real problem.
    if listed.is_err() || blocking.is_empty() {
        return Ok(());
    }
    Err(StartRefusal::NodeNameTaken {
        run: run.to_string(),
        name: name.to_owned(),
        pids: blocking.into_iter().flatten().collect(),
    })
}

/// Refuses a run id for which another user has files in [`SHM_DIR`]: shared memory names
/// carry the run prefix but not the iceoryx2 root, so two users' runs of one id would open
/// each other's segments (and fail on their owner-only modes).
fn check_run_owner(run: &RunId) -> Result<(), StartRefusal> {
    use std::os::unix::fs::MetadataExt;
    let mut files = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), &run.prefix(), 0, &mut files);
    let me = euid();
    for f in files {
        if let Ok(m) = std::fs::symlink_metadata(&f)
            && m.uid() != me
        {
            return Err(StartRefusal::RunIdOfAnotherUser {
                run: run.to_string(),
                uid: m.uid(),
            });
        }
    }
    Ok(())
}

/// Makes the run's node-id counter segment (`*.global_mgmt`, which iceoryx2 creates
/// world-writable) owner-only. Files of other users are left alone.
fn restrict_node_counter(run: &RunId) {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let mut files = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), &run.prefix(), 0, &mut files);
    let me = euid();
    for f in files {
        if !f.to_string_lossy().ends_with(".global_mgmt") {
            continue;
        }
        if let Ok(m) = std::fs::metadata(&f)
            && m.uid() == me
            && m.mode() & 0o077 != 0
        {
            let _ = std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600));
        }
    }
}

/// How a process ends when its start was refused ([`StartRefusal`], found by [`refusal_in`]:
/// a second live process of its name in the run, or a run id or iceoryx2 root that cannot be
/// used): bad input, one line `<program>: <error>`, exit status 2. `None` for any other error.
pub fn refused_start(program: &str, error: &anyhow::Error) -> Option<std::process::ExitCode> {
    let refusal = refusal_in(error)?;
    eprintln!("{program}: {refusal}");
    Some(std::process::ExitCode::from(2))
}

/// What a process does last, once its node is gone, however its flight ended: the last
/// process of the run to exit removes the run's files ([`cleanup_run`]), then what killed
/// runs of other ids left behind ([`sweep_at_exit`]). Best effort: a file that cannot be
/// removed now is the next sweep's.
pub fn leave_run(run: &RunId) {
    let _ = cleanup_run(run);
    let _ = sweep_at_exit(run);
}
