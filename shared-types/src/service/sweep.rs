//! Sweeping the files of runs whose processes all died.

use super::*;

/// How long a dead run's newest file must be untouched before [`sweep_dead_runs`] (as
/// called by [`make_node`]) removes the run.
pub const SWEEP_MIN_AGE: Duration = Duration::from_secs(2);

/// How long the sweep of [`make_node`] may take: a dead run takes about 2-3 ms to remove,
/// so a backlog (many killed runs) is cleared over a few process starts instead of delaying
/// one of them.
pub const SWEEP_BUDGET: Duration = Duration::from_millis(25);

/// How long [`sweep_at_exit`] may take (it waits for another sweeper first).
pub const SWEEP_EXIT_BUDGET: Duration = Duration::from_millis(500);

/// The sweep a process does when it ends, after its own node is gone and [`cleanup_run`]
/// ran for its run: what the time-boxed sweep of [`make_node`] left (a backlog after many
/// killed runs) is removed now, when a delay no longer matters. Waits for another process's
/// sweep to finish rather than skipping; at most [`SWEEP_EXIT_BUDGET`] in all.
pub fn sweep_at_exit(run: &RunId) -> SweepReport {
    let start = std::time::Instant::now();
    loop {
        let left = SWEEP_EXIT_BUDGET.saturating_sub(start.elapsed());
        let r = sweep_dead_runs(Some(run), SWEEP_MIN_AGE, left);
        if !r.skipped_busy || left.is_zero() {
            return r;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// What [`sweep_dead_runs`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SweepReport {
    /// Another process was sweeping: nothing was looked at.
    pub skipped_busy: bool,
    /// Runs found (by prefix), the excluded one not counted.
    pub runs_seen: usize,
    /// Runs whose files were removed (no live node, old enough).
    pub runs_removed: Vec<String>,
    /// Files removed.
    pub removed_files: usize,
    /// Runs kept because a node of theirs is alive or undetermined.
    pub runs_alive: usize,
    /// Runs kept because their newest file is younger than the minimum age.
    pub runs_young: usize,
    /// Runs whose cleanup failed (e.g. files of another user).
    pub runs_failed: usize,
    /// Dead runs left for a later sweep because the time budget was used up.
    pub runs_postponed: usize,
}

/// The run ids of every file of this user carrying a `pmpc_<run id>_` prefix in [`SHM_DIR`]
/// and the iceoryx2 root (3 levels deep), with the newest modification time of each run's
/// files.
fn runs_on_disk() -> std::collections::BTreeMap<String, std::time::SystemTime> {
    let root = iceoryx2_root();
    let mut files = Vec::new();
    collect_prefixed(StdPath::new(SHM_DIR), PREFIX_BASE, 0, &mut files);
    collect_prefixed(&root, PREFIX_BASE, 3, &mut files);
    let mut runs = std::collections::BTreeMap::new();
    // Other users' runs are theirs to sweep: their nodes are not in this user's root, so
    // they would all look dead (and root could remove them).
    for f in files.into_iter().filter(|f| owned_by_me(f)) {
        let Some(name) = f.file_name().map(|n| n.to_string_lossy().into_owned()) else {
            continue;
        };
        let Some(id) = name
            .strip_prefix(PREFIX_BASE)
            .and_then(|rest| rest.split_once('_'))
            .map(|(id, _)| id.to_owned())
        else {
            continue;
        };
        if validate_run_id(&id).is_err() {
            continue;
        }
        let mtime = std::fs::symlink_metadata(&f)
            .and_then(|m| m.modified())
            .unwrap_or(std::time::SystemTime::UNIX_EPOCH);
        let newest = runs.entry(id).or_insert(std::time::SystemTime::UNIX_EPOCH);
        if mtime > *newest {
            *newest = mtime;
        }
    }
    runs
}

/// Holds a non-blocking exclusive `flock` on a directory while alive.
struct DirLock(libc::c_int);

impl DirLock {
    fn try_lock(dir: &StdPath) -> Option<DirLock> {
        use std::os::unix::ffi::OsStrExt;
        let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
        // SAFETY: `c` is a valid NUL-terminated path; the fd is closed in Drop.
        let fd = unsafe {
            libc::open(
                c.as_ptr(),
                libc::O_RDONLY | libc::O_DIRECTORY | libc::O_CLOEXEC,
            )
        };
        if fd < 0 {
            return None;
        }
        // SAFETY: `fd` is an open descriptor owned here.
        if unsafe { libc::flock(fd, libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            // SAFETY: as above.
            unsafe { libc::close(fd) };
            return None;
        }
        Some(DirLock(fd))
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // SAFETY: the descriptor is owned by self; closing it releases the lock.
        unsafe { libc::close(self.0) };
    }
}

/// Removes the files of every dead run: runs (other than `except`) that have files in
/// [`SHM_DIR`] or the iceoryx2 root, no live (or undetermined) node, and whose newest file is
/// at least `min_age` old. Never fails: what cannot be removed (files of another user, a node
/// another process is cleaning up) is counted and left for the next sweep. When another
/// process is sweeping at the same time, returns at once with `skipped_busy`.
///
/// The oldest runs go first; once `budget` has passed, the remaining ones are left for the
/// next sweep (`runs_postponed`). iceoryx2's warnings about the half-removed services of a
/// dead run are silenced meanwhile (the sweep expects them).
pub fn sweep_dead_runs(except: Option<&RunId>, min_age: Duration, budget: Duration) -> SweepReport {
    sweep_runs_where(
        |id| except.is_none_or(|r| r.as_str() != id),
        min_age,
        budget,
    )
}

/// Lowers iceoryx2's log level to errors while alive (also when `IOX2_LOG_LEVEL` asks for
/// more); restores the project's level ([`project_log_level`]) on drop.
struct QuietLog;

impl QuietLog {
    fn error_only() -> QuietLog {
        quiet_iceoryx2_log();
        set_log_level(project_log_level().max(LogLevel::Error));
        QuietLog
    }
}

impl Drop for QuietLog {
    fn drop(&mut self) {
        set_log_level(project_log_level());
    }
}

/// [`sweep_dead_runs`] over the runs whose id passes `consider`.
pub(super) fn sweep_runs_where(
    consider: impl Fn(&str) -> bool,
    min_age: Duration,
    budget: Duration,
) -> SweepReport {
    let started = std::time::Instant::now();
    let mut report = SweepReport::default();
    let root = iceoryx2_root();
    let _lock = if root.is_dir() {
        match DirLock::try_lock(&root) {
            Some(l) => Some(l),
            None => {
                report.skipped_busy = true;
                return report;
            }
        }
    } else {
        None
    };
    let now = std::time::SystemTime::now();
    let mut runs: Vec<(std::time::SystemTime, String)> =
        runs_on_disk().into_iter().map(|(id, t)| (t, id)).collect();
    runs.sort();
    let _quiet = QuietLog::error_only();
    for (newest, id) in runs {
        if !consider(&id) {
            continue;
        }
        report.runs_seen += 1;
        if now.duration_since(newest).unwrap_or_default() < min_age {
            report.runs_young += 1;
            continue;
        }
        if started.elapsed() >= budget {
            report.runs_postponed += 1;
            continue;
        }
        let Ok(run) = validate_run_id(&id) else {
            continue;
        };
        match cleanup_run(&run) {
            Ok(r) if r.alive > 0 || r.undetermined > 0 => report.runs_alive += 1,
            Ok(r) => {
                report.removed_files += r.removed_files;
                report.runs_removed.push(id);
            }
            Err(_) => report.runs_failed += 1,
        }
    }
    report
}
