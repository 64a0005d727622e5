//! CLOCK_MONOTONIC in nanoseconds: the one time base every process stamps its messages with,
//! so stamps are comparable across processes on one machine. Reading the clock ([`now_ns`])
//! comes with the `ipc` feature; the arithmetic on stamps is pure.

/// Now on CLOCK_MONOTONIC, ns.
#[cfg(feature = "ipc")]
pub fn now_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC is always available on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    if rc != 0 {
        return 0;
    }
    (ts.tv_sec as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(ts.tv_nsec as u64)
}

/// Signed difference `a - b` of two stamps, ns.
pub fn diff_ns(a: u64, b: u64) -> i64 {
    (a as i128 - b as i128).clamp(i64::MIN as i128, i64::MAX as i128) as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "ipc")]
    #[test]
    fn monotonic() {
        let a = now_ns();
        let b = now_ns();
        assert!(a > 0 && b >= a);
    }

    #[test]
    fn signed_difference() {
        assert_eq!(diff_ns(5, 7), -2);
        assert_eq!(diff_ns(7, 5), 2);
    }
}
