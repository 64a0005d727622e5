//! Removing what a run leaves: stale resources of dead nodes and the run's files.

use super::*;

/// Outcome of a dead-node scan.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Nodes of the run whose process is alive.
    pub alive: usize,
    /// Dead nodes whose stale resources were removed.
    pub cleaned: usize,
    /// Dead nodes whose stale resources could not be removed.
    pub failed: usize,
    /// Nodes whose state could not be determined (no permission, or half created/removed).
    pub undetermined: usize,
    /// Leftover files removed by [`cleanup_run`] after the node scan.
    pub removed_files: usize,
}

/// How many nodes of the run are alive (nothing is removed).
fn live_node_count(run: &RunId, config: &Config) -> Result<usize, CleanupError> {
    if !ice_path_to_std(&config.global.node_dir()).exists() {
        return Ok(0);
    }
    let mut alive = 0;
    Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(_) = state {
            alive += 1;
        }
        CallbackProgression::Continue
    })
    .map_err(|source| CleanupError::ListNodes {
        run: run.to_string(),
        source,
    })?;
    Ok(alive)
}

pub(super) fn clean_dead_nodes(
    run: &RunId,
    config: &Config,
) -> Result<CleanupReport, CleanupError> {
    let mut report = CleanupReport::default();
    let node_dir = ice_path_to_std(&config.global.node_dir());
    if !node_dir.exists() {
        // Nothing was ever created under this root: nothing to list.
        return Ok(report);
    }
    remove_unsized_corpses(run, UNSIZED_MIN_AGE);
    let mut first_failure = None;
    Node::<ipc::Service>::list(config, |state| {
        match state {
            NodeState::Alive(_) => report.alive += 1,
            NodeState::Dead(view) => {
                match view.blocking_remove_stale_resources(qos::CLEANUP_TIMEOUT) {
                    Ok(()) => report.cleaned += 1,
                    Err(e) => {
                        report.failed += 1;
                        first_failure.get_or_insert(e);
                    }
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => report.undetermined += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|source| CleanupError::ListNodes {
        run: run.to_string(),
        source,
    })?;
    match first_failure {
        None => Ok(report),
        Some(source) => Err(CleanupError::DeadNodeCleanup {
            run: run.to_string(),
            failed: report.failed,
            source,
        }),
    }
}

/// Cleans up after a run: removes the stale resources of the run's dead nodes and, when no
/// node of the run is left, every remaining file carrying the run's prefix (in particular
/// iceoryx2's persistent node-id counter, see the module docs).
///
/// Call it only when every process of the run has exited (launcher, tests). When nodes of
/// the run are still alive only dead nodes are cleaned and no file is removed; check
/// [`CleanupReport::alive`].
pub fn cleanup_run(run: &RunId) -> Result<CleanupReport, CleanupError> {
    let config = run_config(run);
    // While a process of the run lives, a dead peer's node stays as it is: the live ones
    // (the monitor) may still have to see it dead; the last process to exit removes it.
    let alive = live_node_count(run, &config)?;
    if alive > 0 {
        return Ok(CleanupReport {
            alive,
            ..CleanupReport::default()
        });
    }
    let mut report = clean_dead_nodes(run, &config)?;
    if report.alive > 0 || report.undetermined > 0 {
        return Ok(report);
    }
    let node_dir = ice_path_to_std(&config.global.node_dir());
    // Only this user's files: another user's files of the same id (refused by `make_node`,
    // but possible in a race) are not this run's.
    for path in run_resource_paths(run)
        .into_iter()
        .filter(|p| owned_by_me(p))
    {
        match std::fs::remove_file(&path) {
            Ok(()) => report.removed_files += 1,
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(source) => {
                return Err(CleanupError::RemoveFile {
                    run: run.to_string(),
                    path,
                    source,
                });
            }
        }
        // A node details directory `nodes/<node id>/` only ever holds files of its node's
        // prefix: remove it once it is empty (fails harmlessly when it is not).
        if let Some(parent) = path.parent()
            && parent.parent() == Some(node_dir.as_path())
        {
            let _ = std::fs::remove_dir(parent);
        }
    }
    Ok(report)
}

/// How old an empty shared-memory file of a run must be before
/// [`remove_unsized_corpses`] takes it for the remains of a process that died creating it.
/// A live creator sizes its file right after creating it (microseconds).
pub const UNSIZED_MIN_AGE: Duration = Duration::from_secs(1);

/// Removes the run's files in [`SHM_DIR`] that are empty (size 0) and older than `min_age`:
/// what a process killed between creating a shared-memory file and sizing it leaves. iceoryx2
/// 0.10 opening such a file to remove a dead node's port waits for it to be sized with no
/// time limit (`posix_shared_memory` retries `MappingSizeIsZero` forever), so a peer that
/// started after such a kill hung in its start-up cleanup (seen: a plant asleep for 14 min
/// after a brought guidance was killed before its first command). Returns how many it
/// removed.
pub fn remove_unsized_corpses(run: &RunId, min_age: Duration) -> usize {
    let mut files = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), &run.prefix(), 0, &mut files);
    let now = std::time::SystemTime::now();
    let mut removed = 0;
    for f in files {
        let Ok(meta) = std::fs::symlink_metadata(&f) else {
            continue;
        };
        let old = meta
            .modified()
            .ok()
            .and_then(|m| now.duration_since(m).ok())
            .is_some_and(|age| age >= min_age);
        if meta.is_file() && meta.len() == 0 && old && std::fs::remove_file(&f).is_ok() {
            removed += 1;
        }
    }
    removed
}

pub(super) fn ice_path_to_std(path: &Path) -> PathBuf {
    PathBuf::from(String::from_utf8_lossy(path.as_bytes()).into_owned())
}

pub(super) fn collect_prefixed(dir: &StdPath, prefix: &str, depth: usize, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let is_dir = entry.file_type().map(|t| t.is_dir()).unwrap_or(false);
        if entry.file_name().to_string_lossy().starts_with(prefix) {
            out.push(path);
        } else if is_dir && depth > 0 {
            collect_prefixed(&path, prefix, depth - 1, out);
        }
    }
}

/// All files that belong to run `run`: entries of [`SHM_DIR`] and of the iceoryx2 root
/// directory ([`iceoryx2_root`], searched 3 levels deep) whose name starts with
/// [`RunId::prefix`]. Sorted. Empty when the run left nothing behind.
pub fn run_resource_paths(run: &RunId) -> Vec<PathBuf> {
    let prefix = run.prefix();
    let config = run_config(run);
    let mut out = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), &prefix, 0, &mut out);
    collect_prefixed(
        &ice_path_to_std(config.global.root_path()),
        &prefix,
        3,
        &mut out,
    );
    out.sort();
    out.dedup();
    out
}
