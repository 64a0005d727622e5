//! Waiting for a peer's next message: busy-poll (lowest latency, burns a core) or event
//! wake-up (an iceoryx2 event service the publisher notifies after each send).

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::time::Duration;

use iceoryx2::prelude::FileDescriptorBased;

use crate::clock::now_ns;
use crate::service::{Listener, TransferError, Wake, wait_event};

/// Waits until the listener has a notification or `timeout` passes, with the kernel's timer
/// precision, then collects what is pending.
///
/// iceoryx2 0.10's own `timed_wait` overshoots its timeout by up to ~10 ms here (measured:
/// 8.9 ms mean for a 100 us timeout), which would wreck a 10 ms tick; polling the listener's
/// file descriptor with `ppoll` keeps the wake-up within microseconds.
pub fn wait_event_precise(listener: &Listener, timeout: Duration) -> Result<Wake, TransferError> {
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

/// A CLOCK_MONOTONIC `timerfd` armed at absolute times: a tick deadline that `ppoll` can
/// wait on beside a listener. The timer's expiry has no timer slack (unlike a `ppoll`
/// timeout, which the kernel pads by 0.1 % of the timeout, 10 us for a 10 ms tick), so one
/// wait covers both the commands that arrive during the tick and the wake-up at its end.
#[derive(Debug)]
pub struct DeadlineTimer {
    fd: OwnedFd,
}

impl DeadlineTimer {
    /// A disarmed timer.
    pub fn new() -> std::io::Result<DeadlineTimer> {
        // SAFETY: plain syscall; the returned descriptor is checked and then owned.
        let fd = unsafe {
            libc::timerfd_create(
                libc::CLOCK_MONOTONIC,
                libc::TFD_CLOEXEC | libc::TFD_NONBLOCK,
            )
        };
        if fd < 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: `fd` is a fresh descriptor that nothing else owns.
        Ok(DeadlineTimer {
            fd: unsafe { OwnedFd::from_raw_fd(fd) },
        })
    }

    /// Arms the timer to expire once at the absolute CLOCK_MONOTONIC time `t_ns` (at once if
    /// it is past), clearing an earlier expiry that was not waited on.
    pub fn arm_at(&self, t_ns: u64) -> std::io::Result<()> {
        self.clear();
        // An all-zero it_value would disarm the timer: a deadline at 0 is at once anyway.
        let t_ns = t_ns.max(1);
        let spec = libc::itimerspec {
            it_interval: libc::timespec {
                tv_sec: 0,
                tv_nsec: 0,
            },
            it_value: libc::timespec {
                tv_sec: (t_ns / 1_000_000_000) as libc::time_t,
                tv_nsec: (t_ns % 1_000_000_000) as libc::c_long,
            },
        };
        // SAFETY: valid descriptor and itimerspec; the old value is not asked for.
        let rc = unsafe {
            libc::timerfd_settime(
                self.fd.as_raw_fd(),
                libc::TFD_TIMER_ABSTIME,
                &spec,
                std::ptr::null_mut(),
            )
        };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(())
    }

    /// Reads (and so clears) a pending expiry; whether there was one.
    fn clear(&self) -> bool {
        let mut n = 0u64;
        // SAFETY: reads 8 bytes into a u64 from our own non-blocking descriptor.
        let rc = unsafe {
            libc::read(
                self.fd.as_raw_fd(),
                (&mut n as *mut u64).cast(),
                std::mem::size_of::<u64>(),
            )
        };
        rc == std::mem::size_of::<u64>() as isize
    }
}

/// Waits until the listener has a notification or `timer` expires, whichever comes first,
/// in one `ppoll`; then collects what the listener has pending. Returns whether the timer
/// expired (its expiry is consumed). A wait never exceeds `max_wait`, a guard against a
/// timer that was not armed.
pub fn wait_event_or_deadline(
    listener: &Listener,
    timer: &DeadlineTimer,
    max_wait: Duration,
) -> Result<bool, TransferError> {
    // SAFETY: the descriptor belongs to the listener, which outlives this call; ppoll only
    // reads it.
    let lfd = unsafe { listener.file_descriptor().native_handle() };
    let mut pfd = [
        libc::pollfd {
            fd: lfd,
            events: libc::POLLIN,
            revents: 0,
        },
        libc::pollfd {
            fd: timer.fd.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        },
    ];
    let ts = libc::timespec {
        tv_sec: max_wait.as_secs() as libc::time_t,
        tv_nsec: libc::c_long::from(max_wait.subsec_nanos() as i32),
    };
    // SAFETY: two valid pollfds, a valid timespec, no signal mask change.
    let _ = unsafe { libc::ppoll(pfd.as_mut_ptr(), 2, &ts, std::ptr::null()) };
    let expired = pfd[1].revents & libc::POLLIN != 0 && timer.clear();
    if pfd[0].revents & libc::POLLIN != 0 {
        wait_event(listener, Some(Duration::ZERO))?;
    }
    Ok(expired)
}

/// How a receiver waits.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WakeMode {
    /// Spin on the subscriber.
    Busy,
    /// Block on the event listener.
    Event,
}

/// A `--wake` value that is neither `busy` nor `event`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--wake must be busy or event, got {0:?}")]
pub struct UnknownWake(pub String);

impl std::str::FromStr for WakeMode {
    type Err = UnknownWake;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "busy" => Ok(WakeMode::Busy),
            "event" => Ok(WakeMode::Event),
            _ => Err(UnknownWake(s.to_owned())),
        }
    }
}

/// Waits until `ready()` returns `Some`, or `timeout_ns` passes (then `Ok(None)`).
/// In event mode the listener is waited on in slices of at most 1 ms, so a lost
/// notification costs at most that.
pub fn wait_until<T, E: From<TransferError>>(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::{COMMAND_EVENT, cleanup_run, make_node, open_listener, open_notifier};
    use crate::service::{RunId, validate_run_id};

    /// Cleans the run's iceoryx2 files up on drop, also when the test fails.
    struct Run(RunId);
    impl Drop for Run {
        fn drop(&mut self) {
            let _ = cleanup_run(&self.0);
        }
    }

    #[test]
    fn the_timer_expires_at_its_time_and_not_before() {
        let t = DeadlineTimer::new().unwrap();
        t.arm_at(now_ns() + 10_000_000_000).unwrap();
        assert!(!t.clear(), "a timer 10 s ahead has not expired");
        let at = now_ns() + 2_000_000;
        t.arm_at(at).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        assert!(t.clear(), "a timer 2 ms ahead has expired after 20 ms");
        assert!(!t.clear(), "an expiry is read once");
        // Re-arming in the past expires at once; re-arming clears an unread expiry.
        t.arm_at(1).unwrap();
        std::thread::sleep(Duration::from_millis(1));
        t.arm_at(now_ns() + 10_000_000_000).unwrap();
        assert!(!t.clear(), "arming cleared the earlier expiry");
    }

    #[test]
    fn one_wait_returns_on_a_notification_or_at_the_deadline() {
        let run = Run(validate_run_id(&format!("t{}-deadline-wait", std::process::id())).unwrap());
        let node = make_node(&run.0, "plant").unwrap();
        let listener = open_listener(&node, COMMAND_EVENT).unwrap();
        let notifier = open_notifier(&node, COMMAND_EVENT).unwrap();
        let timer = DeadlineTimer::new().unwrap();

        // No notification: the wait ends at the timer, never before it.
        let at = now_ns() + 5_000_000;
        timer.arm_at(at).unwrap();
        let expired = wait_event_or_deadline(&listener, &timer, Duration::from_secs(1)).unwrap();
        let woke = now_ns();
        assert!(expired, "the timer ended the wait");
        assert!(woke >= at, "woke {} ns early", at - woke);
        assert!(woke - at < 500_000_000, "woke {} ns late", woke - at);

        // A notification first: the wait ends on it, the timer (1 s ahead) still armed.
        timer.arm_at(now_ns() + 1_000_000_000).unwrap();
        notifier.notify().unwrap();
        let start = now_ns();
        let expired = wait_event_or_deadline(&listener, &timer, Duration::from_secs(2)).unwrap();
        assert!(!expired, "the notification ended the wait");
        assert!(now_ns() - start < 900_000_000, "returned before the timer");
    }
}
