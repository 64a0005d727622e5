//! Waiting for a peer's next message: busy-poll (lowest latency, burns a core) or event
//! wake-up (an iceoryx2 event service the publisher notifies after each send).

use std::time::Duration;

use iceoryx2::prelude::FileDescriptorBased;

use crate::clock::now_ns;
use crate::service::{Listener, ServiceError, Wake, wait_event};

/// Waits until the listener has a notification or `timeout` passes, with the kernel's timer
/// precision, then collects what is pending.
///
/// iceoryx2 0.10's own `timed_wait` overshoots its timeout by up to ~10 ms here (measured:
/// 8.9 ms mean for a 100 us timeout), which would wreck a 10 ms tick; polling the listener's
/// file descriptor with `ppoll` keeps the wake-up within microseconds.
pub fn wait_event_precise(listener: &Listener, timeout: Duration) -> Result<Wake, ServiceError> {
    // SAFETY: the descriptor belongs to the listener, which outlives this call; ppoll only
    // reads it.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: libc::c_long::from(timeout.subsec_nanos() as i32),
    };
    // SAFETY: one valid pollfd, a valid timespec, no signal mask change.
    let _ = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
    wait_event(listener, Some(Duration::ZERO))
}

/// How a receiver waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeMode {
    /// Spin on the subscriber.
    Busy,
    /// Block on the event listener.
    Event,
}

impl std::str::FromStr for WakeMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "busy" => Ok(WakeMode::Busy),
            "event" => Ok(WakeMode::Event),
            _ => Err(format!("--wake must be busy or event, got {s:?}")),
        }
    }
}

/// Waits until `ready()` returns `Some`, or `timeout_ns` passes (then `Ok(None)`).
/// In event mode the listener is waited on in slices of at most 1 ms, so a lost
/// notification costs at most that.
pub fn wait_until<T, E: From<ServiceError>>(
    mode: WakeMode,
    listener: Option<&Listener>,
    timeout_ns: u64,
    mut ready: impl FnMut() -> Result<Option<T>, E>,
) -> Result<Option<T>, E> {
    let start = now_ns();
    loop {
        if let Some(v) = ready()? {
            return Ok(Some(v));
        }
        let elapsed = now_ns().saturating_sub(start);
        if elapsed >= timeout_ns {
            return Ok(None);
        }
        match (mode, listener) {
            (WakeMode::Event, Some(l)) => {
                let left = Duration::from_nanos((timeout_ns - elapsed).min(1_000_000));
                wait_event_precise(l, left)?;
            }
            _ => {
                for _ in 0..64 {
                    std::hint::spin_loop();
                }
            }
        }
    }
}
