//! The launcher's signal handling: SIGINT and SIGTERM are recorded (and acted on by the
//! supervision loop), children are sent SIGTERM, and each child is told by the kernel to
//! terminate if the launcher dies first.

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

pub use crate::batch::worker::terminate_with_parent;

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
