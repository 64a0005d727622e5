//! The launcher's signal handling: SIGINT and SIGTERM are recorded (and acted on by the
//! supervision loop), children are sent SIGTERM, and each child is told by the kernel to
//! terminate if the launcher dies first.

use std::process::Command;

/// Records SIGINT and SIGTERM instead of dying on them (the processes' own handler,
/// [`shared_types::stop`]).
pub fn install() {
    shared_types::stop::install();
}

/// The signal received since [`install`], if any.
pub fn received() -> Option<i32> {
    shared_types::stop::requested()
}

/// Sends SIGTERM to process `pid`.
pub fn terminate(pid: u32) {
    let Ok(pid) = libc::pid_t::try_from(pid) else {
        return;
    };
    // SAFETY: kill has no memory-safety preconditions; `pid` is a child not yet reaped.
    unsafe {
        libc::kill(pid, libc::SIGTERM);
    }
}

/// Makes the kernel send SIGTERM to the child when the launcher dies (even by SIGKILL), so a
/// killed launcher leaves no orphaned plant spinning on its real-time loop.
pub fn terminate_with_parent(cmd: &mut Command) {
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: getpid is async-signal-safe.
        let parent = unsafe { libc::getpid() };
        // SAFETY: the closure runs between fork and exec and calls only async-signal-safe
        // functions (prctl, getppid, raise).
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The launcher died between fork and prctl.
                if libc::getppid() != parent {
                    libc::raise(libc::SIGTERM);
                }
                Ok(())
            });
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = cmd;
}

/// The conventional name of a signal number.
pub fn name(sig: i32) -> &'static str {
    match sig {
        libc::SIGHUP => "SIGHUP",
        libc::SIGINT => "SIGINT",
        libc::SIGQUIT => "SIGQUIT",
        libc::SIGILL => "SIGILL",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGKILL => "SIGKILL",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGPIPE => "SIGPIPE",
        libc::SIGTERM => "SIGTERM",
        _ => "signal",
    }
}
