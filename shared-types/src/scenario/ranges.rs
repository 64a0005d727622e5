//! The allowed ranges of the scenario keys that a command line also sets: one source for
//! [`Scenario::validate`](super::Scenario::validate) and the flags' parsers, so a flag and
//! its key never disagree on what is allowed.

use std::ops::Bound::{self, Excluded, Included, Unbounded};

/// An integer key's range `[lo, hi]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IntRange {
    /// Smallest allowed value.
    pub lo: u64,
    /// Largest allowed value.
    pub hi: u64,
}

impl IntRange {
    /// The range `[lo, hi]`.
    pub const fn new(lo: u64, hi: u64) -> IntRange {
        IntRange { lo, hi }
    }

    /// Whether `v` is allowed.
    pub fn contains(self, v: u64) -> bool {
        (self.lo..=self.hi).contains(&v)
    }

    /// What is allowed, as messages say it: `integer in [lo, hi]`.
    pub fn describe(self) -> String {
        format!("integer in [{}, {}]", self.lo, self.hi)
    }
}

/// A real key's range (finite values only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RealRange {
    /// Lower bound.
    pub lo: Bound<f64>,
    /// Upper bound.
    pub hi: Bound<f64>,
}

impl RealRange {
    /// The range from `lo` to `hi`.
    pub const fn new(lo: Bound<f64>, hi: Bound<f64>) -> RealRange {
        RealRange { lo, hi }
    }

    /// Whether `v` is finite and allowed.
    pub fn contains(self, v: f64) -> bool {
        let above = match self.lo {
            Included(a) => v >= a,
            Excluded(a) => v > a,
            Unbounded => true,
        };
        let below = match self.hi {
            Included(b) => v <= b,
            Excluded(b) => v < b,
            Unbounded => true,
        };
        v.is_finite() && above && below
    }

    /// What is allowed, as messages say it: `> 0`, `>= 0` or an interval like `(0, 1e8]`.
    pub fn describe(self) -> String {
        fmt_range(self.lo, self.hi)
    }
}

/// `guidance.nodes` (`--nodes`): Legendre-Gauss nodes.
pub const NODES: IntRange = IntRange { lo: 2, hi: 64 };
/// `guidance.period_ticks` (`--period-ticks`); also the most `plant.deadline_ticks` may be.
pub const PERIOD_TICKS: IntRange = IntRange { lo: 1, hi: 1000 };
/// `plant.rate_hz` (`--rate-hz`).
pub const RATE_HZ: IntRange = IntRange { lo: 1, hi: 10_000 };
/// `perturbation.kT` (`--kT`): thrust scale.
pub const K_T: RealRange = RealRange::new(Excluded(0.0), Included(3.0));
/// `perturbation.*_fault.kc` (`--kc`): control effectiveness.
pub const KC: RealRange = RealRange::new(Included(0.0), Included(3.0));
/// `perturbation.kT_start_s` and `perturbation.fault_start_s` (`--kT-start-s`,
/// `--fault-start-s`), s.
pub const START_S: RealRange = RealRange::new(Included(0.0), Unbounded);

/// A number for a message: exponent form for very large or small magnitudes.
pub(super) fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && a.is_finite() && !(1e-3..1e5).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// The allowed range `lo..hi` as text: `> 0`, `>= 0` or an interval like `(0, 1e8]`.
pub(super) fn fmt_range(lo: Bound<f64>, hi: Bound<f64>) -> String {
    match (lo, hi) {
        (Excluded(a), Unbounded) => format!("> {}", fmt_num(a)),
        (Included(a), Unbounded) => format!(">= {}", fmt_num(a)),
        (Unbounded, Excluded(b)) => format!("< {}", fmt_num(b)),
        (Unbounded, Included(b)) => format!("<= {}", fmt_num(b)),
        (Unbounded, Unbounded) => "any finite number".to_string(),
        (lo, hi) => {
            let l = match lo {
                Included(a) => format!("[{}", fmt_num(a)),
                Excluded(a) => format!("({}", fmt_num(a)),
                Unbounded => unreachable!(),
            };
            let h = match hi {
                Included(b) => format!("{}]", fmt_num(b)),
                Excluded(b) => format!("{})", fmt_num(b)),
                Unbounded => unreachable!(),
            };
            format!("{l}, {h}")
        }
    }
}
