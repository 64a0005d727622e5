//! What a cycle is given and what it gives back: the measurement, the timings and the outcome.

use super::*;

/// What the guidance measures at the start of a cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Simulated time of the state, s.
    pub t_s: f64,
    /// Measured state.
    pub x: State,
    /// Sensed non-gravitational acceleration in the velocity frame, m/s^2.
    pub accel_sensed: Vector3<f64>,
    /// The measured deflection `[alpha, beta]` (the state sample's `u_applied`), rad.
    pub u_flown: Control,
}

/// Wall-clock split of one cycle's compute, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CycleTimings {
    /// Predictions (the first and every trial step).
    pub predict_ns: u64,
    /// Linearisation and sensitivity.
    pub linearize_ns: u64,
    /// The step (linear solve or QP).
    pub solve_ns: u64,
    /// Of `solve_ns`, the time inside the QP calls (matrix fill, Clarabel setup or in-place
    /// update, and solve).
    pub qp_ns: u64,
}

/// The outcome of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleOutcome {
    /// How the cycle ended: corrected, gate skip, coast or fallback (never `Initial`, which
    /// only the driver's first command carries).
    pub status: CycleStatus,
    /// Why it fell back (`None` unless `status` is `Fallback`).
    pub fallback: FallbackReason,
    /// Corrections accepted in this cycle.
    pub corrections: u32,
    /// Predicted misses `target - predicted` (state order, SI/rad) before the cycle.
    pub miss_before: [f64; NC],
    /// Predicted misses with the profile the cycle ends with.
    pub miss_after: [f64; NC],
    /// Compute split.
    pub timings: CycleTimings,
    /// QP iterations (0 in linear mode).
    pub qp_iterations: u32,
    /// Inequality rows (node bounds, rates, dtf) active at the QP solution, the most of the
    /// cycle's QPs (0 in linear mode).
    pub qp_active_bounds: u32,
    /// Linear mode: command values its secondary step pinned onto a bound, and changes it
    /// pinned at the rate limit, the most of the cycle's steps (0 in QP mode and when no
    /// secondary step was tried).
    pub secondary_pins: u32,
}

impl CycleOutcome {
    /// A cycle that has changed nothing yet: predicted miss `miss` before and after, no
    /// correction, no QP.
    pub(super) fn gate_skip(miss: [f64; NC], timings: CycleTimings) -> CycleOutcome {
        CycleOutcome {
            status: CycleStatus::GateSkip,
            fallback: FallbackReason::None,
            corrections: 0,
            miss_before: miss,
            miss_after: miss,
            timings,
            qp_iterations: 0,
            qp_active_bounds: 0,
            secondary_pins: 0,
        }
    }
}
