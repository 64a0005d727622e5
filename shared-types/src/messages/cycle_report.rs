//! The guidance's report of one cycle: its prediction, correction and timing.

use super::*;

wire_message! {
    /// Guidance → monitor: what one guidance cycle did (service
    /// [`CYCLE_REPORT`](crate::service::CYCLE_REPORT)), published once per cycle right after the
    /// [`GuidanceCommand`].
    ///
    /// Miss vectors are `[dh_m (m), dlon_rad (rad), dlat_rad (rad), dV_mps (m/s), dgamma_rad (rad),
    /// dchi_rad (rad)]`, predicted terminal state minus target.
    pub struct CycleReport: "pmpc_cosim::CycleReport::v2" {
        /// Run id hash ([`RunId::hash`](crate::service::RunId::hash)).
        pub run_id: u64,
        /// Message sequence number of the guidance's cycle-report publisher, from 0.
        pub seq: u64,
        /// `tick` of the [`StateSample`] this cycle answered.
        pub answers_tick: u64,
        /// Predicted terminal miss before the correction (layout in the type docs).
        pub predicted_miss: [f64; N_MISS],
        /// Predicted terminal miss after the correction (equal to `predicted_miss` when the
        /// profile was kept).
        pub predicted_miss_after: [f64; N_MISS],
        /// The target terminal state, same layout and units as [`StateSample::x`].
        pub target: [f64; NX],
        /// Guidance's current estimate of the thrust scale `kT` (dimensionless, 1 = nominal).
        pub kt_est: f64,
        /// Commanded cut-off time after this cycle (simulated time), s.
        pub tf_s: f64,
        /// Time spent predicting, ns.
        pub predict_ns: u64,
        /// Time spent linearising, ns.
        pub linearize_ns: u64,
        /// Time spent in the solver, ns.
        pub solve_ns: u64,
        /// Total compute time of the cycle (state received to command ready), ns.
        pub compute_ns: u64,
        /// Cumulative count of received messages the guidance rejected.
        pub rejected_messages: u64,
        /// Number of profile corrections computed in this cycle (0 when the profile was kept).
        pub corrections: u32,
        /// QP solver iterations in this cycle (0 when no QP was solved).
        pub qp_iterations: u32,
        /// Inequality rows (bounds, rates, dtf) active in the cycle's last QP (0 in linear mode):
        /// whether the bounds shaped the step.
        pub qp_active_rows: u32,
        /// [`CycleStatus`] code.
        pub status: u8,
        /// [`FallbackReason`] code (0 = none).
        pub fallback_reason: u8,
        /// 1 = final report: the guidance saw the last state and stops.
        pub last: u8,
        /// Linear mode: command values (nodes, horizon ends, midpoints between nodes) that the
        /// cycle's secondary step pinned just inside an actuator bound (0 in QP mode): whether
        /// the bounds shaped the secondary pursuit.
        pub secondary_pins: u8,
    }
}

impl CycleReport {
    /// An all-zero report.
    pub const fn zeroed() -> Self {
        CycleReport {
            run_id: 0,
            seq: 0,
            answers_tick: 0,
            predicted_miss: [0.0; N_MISS],
            predicted_miss_after: [0.0; N_MISS],
            target: [0.0; NX],
            kt_est: 0.0,
            tf_s: 0.0,
            predict_ns: 0,
            linearize_ns: 0,
            solve_ns: 0,
            compute_ns: 0,
            rejected_messages: 0,
            corrections: 0,
            qp_iterations: 0,
            qp_active_rows: 0,
            status: 0,
            fallback_reason: 0,
            last: 0,
            secondary_pins: 0,
        }
    }

    decoded_codes!(status: CycleStatus, fallback_reason: FallbackReason);

    /// Checks the run id, the codes and that every float is finite.
    pub fn is_valid(&self, run_id: u64) -> Result<(), RejectReason> {
        check_run(run_id, self.run_id)?;
        self.status()?;
        self.fallback_reason()?;
        check_flags(&[("last", self.last)])?;
        check_finite("predicted_miss", &self.predicted_miss)?;
        check_finite("predicted_miss_after", &self.predicted_miss_after)?;
        check_finite("target", &self.target)?;
        check_finite("kt_est", &[self.kt_est])?;
        check_finite("tf_s", &[self.tf_s])?;
        Ok(())
    }
}
