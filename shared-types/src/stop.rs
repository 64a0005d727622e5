//! A process's graceful stop on SIGINT or SIGTERM: the handler only records the signal; the
//! process loops look at it between ticks and inside their waits, then write their files
//! (marked incomplete) and exit with [`STOPPED_EXIT`].
//!
//! The waits of the loops are `ppoll`s and `clock_nanosleep`s of at most a few tens of
//! milliseconds, so a stop is acted on within one wait slice (the README promises 1 s).

use std::sync::atomic::{AtomicI32, Ordering};

/// Exit status of a process stopped by SIGINT or SIGTERM (after writing its files).
pub const STOPPED_EXIT: u8 = 130;

/// The last SIGINT/SIGTERM received, 0 if none.
static RECEIVED: AtomicI32 = AtomicI32::new(0);

extern "C" fn on_signal(sig: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    RECEIVED.store(sig, Ordering::SeqCst);
}

/// Records SIGINT and SIGTERM instead of dying on them. Without `SA_RESTART`, so that a
/// blocking wait returns early with `EINTR` and the loop sees the stop at once.
pub fn install() {
    let handler = on_signal as extern "C" fn(libc::c_int);
    for sig in [libc::SIGINT, libc::SIGTERM] {
        // SAFETY: a zeroed sigaction is a valid "no flags, empty mask" value; the handler
        // only stores to an atomic.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = handler as libc::sighandler_t;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// The signal received since [`install`], if any.
pub fn requested() -> Option<i32> {
    match RECEIVED.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// `Err(Stopped)` once a stop was requested: for `?` inside a loop's waits.
pub fn check() -> Result<(), Stopped> {
    requested().map_or(Ok(()), |s| Err(Stopped(s)))
}

/// The conventional name of a stop signal.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// A loop ended because SIGINT or SIGTERM arrived (the signal number).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("stopped by {}", signal_name(*.0))]
pub struct Stopped(pub i32);

/// How a process ends on a [`Stopped`] error: it prints `<program>: <stop>; <written>` (what it
/// wrote before it stopped) and exits with [`STOPPED_EXIT`]; `None` when `stopped` is none.
pub fn stopped_exit(
    program: &str,
    stopped: Option<&Stopped>,
    written: &str,
) -> Option<std::process::ExitCode> {
    let s = stopped?;
    eprintln!("{program}: {s}; {written}");
    Some(std::process::ExitCode::from(STOPPED_EXIT))
}
