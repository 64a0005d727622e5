//! The stopwatch that times a cycle's parts (`CycleTimings`) and what is left of the real-time
//! QP's time limit for its retry (`qp.time_limit_s`).
//!
//! With the `wall-clock` feature (which `process` turns on) it is [`std::time::Instant`].
//! Without it the library reads no clock itself: `elapsed` is always zero, so the cycle
//! timings read 0 and a retried real-time QP gets the whole limit again (Clarabel enforces the
//! limit of each attempt with its own clock). Lockstep results depend on neither (no wall
//! clock decides anything there; see `PmpcSettings::from_scenario`), so the pure library flies
//! a lockstep flight exactly as the process does.

#[cfg(feature = "wall-clock")]
pub use std::time::Instant;

/// A stopwatch that reads no clock: every interval is zero.
#[cfg(not(feature = "wall-clock"))]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Instant;

#[cfg(not(feature = "wall-clock"))]
impl Instant {
    /// A start mark (no clock is read).
    pub fn now() -> Instant {
        Instant
    }

    /// Always zero.
    pub fn elapsed(&self) -> std::time::Duration {
        std::time::Duration::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elapsed_is_real_time_with_the_wall_clock_and_zero_without() {
        let t = Instant::now();
        std::thread::sleep(std::time::Duration::from_millis(2));
        let e = t.elapsed();
        if cfg!(feature = "wall-clock") {
            assert!(e >= std::time::Duration::from_millis(2), "{e:?}");
        } else {
            assert_eq!(e, std::time::Duration::ZERO);
        }
    }
}
