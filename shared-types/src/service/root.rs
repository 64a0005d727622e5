//! The iceoryx2 root directory of this user's runs, and the checks that it is usable and safe.

use super::*;

/// Environment variable that overrides the iceoryx2 root directory (see [`iceoryx2_root`]).
pub const ROOT_ENV: &str = "PMPC_ICEORYX2_ROOT";

/// iceoryx2's own environment variable for its log level; the project's default is
/// [`LogLevel::Error`] (see [`quiet_iceoryx2_log`]).
pub const LOG_LEVEL_ENV: &str = "IOX2_LOG_LEVEL";

/// Longest path of a listener's unix datagram socket (`<root>/<prefix><listener id>.event`):
/// `sun_path` holds 108 bytes on Linux, one of them the terminating NUL.
pub const SOCKET_PATH_MAX: usize = 107;

/// Bytes of a listener's socket path after the run prefix: a listener id (a `u128` in
/// decimal, at most 39 digits) and `.event`.
pub(super) const SOCKET_NAME_TAIL: usize = 39 + ".event".len();

/// The effective user id of this process.
pub(super) fn euid() -> u32 {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() }
}

/// The iceoryx2 root directory of this user's runs, with a trailing `/`: the value of
/// [`ROOT_ENV`] (`PMPC_ICEORYX2_ROOT`) if it is set and not empty, else
/// `/tmp/iceoryx2-<effective uid>/`. It holds `services/`, `nodes/` and the event sockets.
///
/// Per user because iceoryx2 creates its root owner-only: with one fixed root (iceoryx2's
/// default `/tmp/iceoryx2/`) the first user's root keeps every other user from creating
/// nodes (`NodeCreationFailure::InternalError`). Not under `$XDG_RUNTIME_DIR`: the three
/// processes of a run must compute the same root, and the effective uid is the same for all
/// of them whereas `XDG_RUNTIME_DIR` differs or is missing between a login shell, `sudo`,
/// cron and service managers (which would split one run in two); it is also removed at
/// logout and longer, and the event socket paths are limited to [`SOCKET_PATH_MAX`] bytes.
///
/// Every function of this module that touches the root goes through this one, and so do the
/// tests. A malformed override is reported by [`make_node`] ([`StartRefusal::InvalidRoot`]).
pub fn iceoryx2_root() -> PathBuf {
    let given = std::env::var(ROOT_ENV).unwrap_or_default();
    let mut root = if given.is_empty() {
        format!("/tmp/iceoryx2-{}/", euid())
    } else {
        given
    };
    if !root.ends_with('/') {
        root.push('/');
    }
    PathBuf::from(root)
}

/// Checks that [`iceoryx2_root`] can hold the files of run `run`: an absolute path that
/// iceoryx2 accepts, short enough for the run's event socket paths ([`SOCKET_PATH_MAX`]).
pub fn check_root_setting(run: &RunId) -> Result<(), StartRefusal> {
    let root = iceoryx2_root();
    let shown = root.to_string_lossy().into_owned();
    let fail = |problem: String| {
        Err(StartRefusal::InvalidRoot {
            path: shown.clone(),
            problem,
        })
    };
    if !root.is_absolute() {
        return fail("not an absolute path".to_owned());
    }
    let Some(text) = root.to_str() else {
        return fail("not valid UTF-8".to_owned());
    };
    if Path::new(text.as_bytes()).is_err() {
        return fail("not a path iceoryx2 accepts (too long or a forbidden character)".to_owned());
    }
    let longest = text.len() + run.prefix().len() + SOCKET_NAME_TAIL;
    if longest > SOCKET_PATH_MAX {
        let most = SOCKET_PATH_MAX.saturating_sub(run.prefix().len() + SOCKET_NAME_TAIL);
        return fail(format!(
            "{} bytes long; with run id {run} ({} characters) its event socket paths would reach {longest} bytes, more than the {SOCKET_PATH_MAX} a unix socket allows: use a root of at most {most} bytes or a shorter run id",
            text.len(),
            run.as_str().len()
        ));
    }
    Ok(())
}

/// Whether `path` is owned by the effective user (false if it cannot be inspected).
pub(super) fn owned_by_me(path: &StdPath) -> bool {
    use std::os::unix::fs::MetadataExt;
    std::fs::symlink_metadata(path).is_ok_and(|m| m.uid() == euid())
}

/// Checks that the iceoryx2 root directory of `config` ([`iceoryx2_root`]), if it
/// exists, is a directory owned by the current user or root that neither the group nor others
/// may write to, and that this user may write to. A missing root is fine: iceoryx2 creates
/// it owner-only.
pub fn check_root_dir(config: &Config) -> Result<(), UnsafeRoot> {
    use std::os::unix::fs::MetadataExt;
    let path = ice_path_to_std(config.global.root_path());
    let m = match std::fs::symlink_metadata(&path) {
        Ok(m) => m,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => {
            return Err(UnsafeRoot {
                path,
                problem: format!("cannot inspect it: {e}"),
            });
        }
    };
    let me = euid();
    let problem = if !m.is_dir() {
        Some("it is not a directory (a symbolic link or a file)".to_owned())
    } else if m.uid() != me && m.uid() != 0 {
        Some(format!(
            "it is owned by uid {}, not by you (uid {me}) or root",
            m.uid()
        ))
    } else if m.mode() & 0o022 != 0 {
        Some(format!(
            "its mode {:o} lets the group or others write to it",
            m.mode() & 0o7777
        ))
    } else if m.uid() != me && !writable(&path) {
        // Root's root (e.g. `PMPC_ICEORYX2_ROOT` pointing at a folder of root): iceoryx2
        // would fail with a bare `NodeCreationFailure::InternalError`.
        Some(format!(
            "it belongs to root and you (uid {me}) cannot write to it; unset {ROOT_ENV} or point it at a folder of yours"
        ))
    } else {
        None
    };
    match problem {
        None => Ok(()),
        Some(problem) => Err(UnsafeRoot { path, problem }),
    }
}

/// Whether this process may create files in directory `dir`.
pub(super) fn writable(dir: &StdPath) -> bool {
    use std::os::unix::ffi::OsStrExt;
    let Ok(c) = std::ffi::CString::new(dir.as_os_str().as_bytes()) else {
        return false;
    };
    // SAFETY: `c` is a valid NUL-terminated path; access only reads it.
    unsafe { libc::access(c.as_ptr(), libc::W_OK | libc::X_OK) == 0 }
}
