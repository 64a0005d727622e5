//! Who owns a run id's shared memory: the names of a run's segments in [`SHM_DIR`] carry the
//! run id but not the user, so a run id whose files there belong to another user would mix
//! two users' runs. `cosim run` refuses such an id before it starts or writes anything.

use std::ffi::CStr;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

use shared_types::service::{RunId, SHM_DIR};

/// A run id whose files in [`SHM_DIR`] belong to another user.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "--run-id: run {run} belongs to another user: {owner} owns its files in {SHM_DIR} (e.g. {}); pick another run id, or ask that user to end the run",
    file.display()
)]
pub struct ForeignRunId {
    /// The run id.
    pub run: String,
    /// The owner, as `name (uid N)` or `uid N`.
    pub owner: String,
    /// One of the owner's files.
    pub file: PathBuf,
}

/// Refuses `run` if another user owns any of its files in [`SHM_DIR`].
pub fn check(run: &RunId) -> Result<(), ForeignRunId> {
    check_in(Path::new(SHM_DIR), run)
}

/// [`check`] on the folder `dir`.
fn check_in(dir: &Path, run: &RunId) -> Result<(), ForeignRunId> {
    let prefix = run.prefix();
    let me = euid();
    let entries = std::fs::read_dir(dir).into_iter().flatten().flatten();
    for e in entries {
        if !e.file_name().to_string_lossy().starts_with(&prefix) {
            continue;
        }
        if let Ok(m) = e.path().symlink_metadata()
            && m.uid() != me
        {
            return Err(ForeignRunId {
                run: run.to_string(),
                owner: describe_user(m.uid()),
                file: e.path(),
            });
        }
    }
    Ok(())
}

/// `name (uid N)`, or `uid N` when the user database has no name for it.
fn describe_user(uid: u32) -> String {
    match user_name(uid) {
        Some(name) => format!("user {name} (uid {uid})"),
        None => format!("uid {uid}"),
    }
}

/// The login name of `uid` from the user database.
fn user_name(uid: u32) -> Option<String> {
    let mut buf = vec![0 as libc::c_char; 4096];
    // SAFETY: an all-zero passwd is a valid value for getpwuid_r to overwrite.
    let mut pwd: libc::passwd = unsafe { std::mem::zeroed() };
    let mut result: *mut libc::passwd = std::ptr::null_mut();
    // SAFETY: every pointer is valid for the call and `buf.len()` is the buffer's size.
    let rc = unsafe { libc::getpwuid_r(uid, &mut pwd, buf.as_mut_ptr(), buf.len(), &mut result) };
    if rc != 0 || result.is_null() || pwd.pw_name.is_null() {
        return None;
    }
    // SAFETY: on success pw_name points to a NUL-terminated string inside `buf`.
    let name = unsafe { CStr::from_ptr(pwd.pw_name) };
    Some(name.to_string_lossy().into_owned())
}

fn euid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::service::validate_run_id;

    #[test]
    fn own_files_and_other_runs_files_are_fine() {
        let dir = crate::test_dirs::fresh("cosim-owner");
        std::fs::create_dir_all(&dir).unwrap();
        let run = validate_run_id("owner-test").unwrap();
        std::fs::write(dir.join(format!("{}x", run.prefix())), "").unwrap();
        assert_eq!(check_in(&dir, &run), Ok(()));
        let other = validate_run_id("owner-other").unwrap();
        assert_eq!(check_in(&dir, &other), Ok(()));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn root_is_named() {
        assert_eq!(describe_user(0), "user root (uid 0)");
    }
}
