//! Real-time helpers: absolute CLOCK_MONOTONIC sleeps (never accumulated), sleep-then-spin,
//! SCHED_FIFO, mlockall and CPU pinning. Each privileged option reports clearly when the OS
//! refuses it, and the plant goes on without it.

use shared_types::clock::now_ns;

/// Sleeps until the absolute CLOCK_MONOTONIC time `deadline_ns`; the last `spin_ns` are spent
/// spinning, which trades a core for a tighter wake-up. Returns the wake-up time.
pub fn sleep_until(deadline_ns: u64, spin_ns: u64) -> u64 {
    let sleep_to = deadline_ns.saturating_sub(spin_ns);
    if now_ns() < sleep_to {
        let ts = libc::timespec {
            tv_sec: (sleep_to / 1_000_000_000) as libc::time_t,
            tv_nsec: (sleep_to % 1_000_000_000) as libc::c_long,
        };
        loop {
            // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
            let rc = unsafe {
                libc::clock_nanosleep(
                    libc::CLOCK_MONOTONIC,
                    libc::TIMER_ABSTIME,
                    &ts,
                    std::ptr::null_mut(),
                )
            };
            // EINTR: a signal woke us early; sleep again to the same absolute time.
            if rc != libc::EINTR {
                break;
            }
        }
    }
    let mut now = now_ns();
    while now < deadline_ns {
        std::hint::spin_loop();
        now = now_ns();
    }
    now
}

/// A real-time option the OS refused (the plant goes on without it), with the OS's error.
#[derive(Debug, thiserror::Error)]
pub enum RtRefused {
    /// `prctl(PR_SET_TIMERSLACK)` failed.
    #[error("timer slack refused by the OS ({0})")]
    TimerSlack(std::io::Error),
    /// `sched_setscheduler(SCHED_FIFO)` failed.
    #[error(
        "SCHED_FIFO priority {priority} refused by the OS ({os}); running with the default scheduler"
    )]
    Fifo {
        /// The priority asked for.
        priority: i32,
        /// The OS's error.
        os: std::io::Error,
    },
    /// `mlockall` failed.
    #[error("mlockall refused by the OS ({0}); pages may be swapped")]
    LockMemory(std::io::Error),
    /// The CPU number does not fit the affinity mask.
    #[error("CPU {0} is beyond the affinity mask")]
    CpuBeyondMask(usize),
    /// `sched_setaffinity` failed.
    #[error("pinning to CPU {cpu} refused by the OS ({os}); running unpinned")]
    Pin {
        /// The CPU asked for.
        cpu: usize,
        /// The OS's error.
        os: std::io::Error,
    },
}

/// Sets this thread's timer slack to 1 ns (Linux's default of 50 us delays every sleep's
/// wake-up by up to that much).
pub fn tighten_timer_slack() -> Result<(), RtRefused> {
    // SAFETY: prctl with PR_SET_TIMERSLACK takes one integer argument.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
    refused_unless(rc == 0, RtRefused::TimerSlack)
}

/// Switches the calling thread to SCHED_FIFO at `priority` (1..=99).
pub fn set_fifo(priority: i32) -> Result<(), RtRefused> {
    let param = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: plain syscall on the calling thread (pid 0) with a valid param.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    refused_unless(rc == 0, |os| RtRefused::Fifo { priority, os })
}

/// Locks all current and future pages in memory.
pub fn lock_memory() -> Result<(), RtRefused> {
    // SAFETY: plain syscall with constant flags.
    let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
    refused_unless(rc == 0, RtRefused::LockMemory)
}

/// Pins the calling thread to CPU `cpu`.
pub fn pin_cpu(cpu: usize) -> Result<(), RtRefused> {
    // SAFETY: the set is zero-initialised and only manipulated through the libc macros' fns.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_ZERO(&mut set);
        if cpu >= 8 * std::mem::size_of::<libc::cpu_set_t>() {
            return Err(RtRefused::CpuBeyondMask(cpu));
        }
        libc::CPU_SET(cpu, &mut set);
        let rc = libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
        refused_unless(rc == 0, |os| RtRefused::Pin { cpu, os })
    }
}

/// `Ok` when the OS granted an option, else the error `refused` makes of the OS's error
/// (read right after the call, before anything else can overwrite errno).
fn refused_unless(
    granted: bool,
    refused: impl FnOnce(std::io::Error) -> RtRefused,
) -> Result<(), RtRefused> {
    if granted {
        Ok(())
    } else {
        Err(refused(std::io::Error::last_os_error()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sleeps_to_an_absolute_deadline_never_early() {
        for spin in [0, 200_000] {
            let deadline = now_ns() + 2_000_000;
            let woke = sleep_until(deadline, spin);
            assert!(woke >= deadline);
        }
        // A deadline in the past returns at once.
        let past = now_ns() - 1;
        assert!(sleep_until(past, 0) >= past);
    }

    #[test]
    fn pinning_to_an_absurd_cpu_is_a_clear_error() {
        let e = pin_cpu(100_000).unwrap_err();
        assert!(matches!(e, RtRefused::CpuBeyondMask(100_000)), "{e}");
        assert!(e.to_string().contains("CPU 100000"), "{e}");
    }
}
