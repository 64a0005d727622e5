//! The plant's state sample, published every tick.

use super::*;

wire_message! {
    /// Plant → guidance, monitor: the vehicle state at the end of one plant tick (service
    /// [`STATE`](crate::service::STATE)), published every tick (100 Hz by default).
    pub struct StateSample: "pmpc_cosim::StateSample::v1" {
        /// Run id hash ([`RunId::hash`](crate::service::RunId::hash)).
        pub run_id: u64,
        /// Message sequence number of the plant's state publisher, from 0.
        pub seq: u64,
        /// Plant tick index; simulated time is `tick * dt`.
        pub tick: u64,
        /// Simulated time of this state, s (`tick * dt`, stored for convenience).
        pub t_s: f64,
        /// State: `[r_m (m, radius from the Earth's center), lon_rad (rad), lat_rad (rad),
        /// v_mps (m/s), gamma_rad (rad, flight-path angle), chi_rad (rad, heading), mass_kg (kg)]`,
        /// indexed by [`crate::state::R`] .. [`crate::state::MASS`].
        pub x: [f64; NX],
        /// Sensed (non-gravitational) acceleration in the velocity frame
        /// `[e_V, e_gamma, e_chi]`, m/s^2.
        pub accel_sensed: [f64; 3],
        /// The measured deflection `[alpha, beta]` at the end of this tick, rad: what the
        /// actuator chain (`crate::actuator`: faults, bounds, rate limit) flies. At tick 0 the
        /// initial deflection: the scenario's `actuator.initial_*_deg`, or, without them, 0 in
        /// the first send and the start-up command's deflection once the plant has taken it. The
        /// guidance's prediction starts the actuator here.
        pub u_applied: [f64; NU],
        /// `seq` of the [`GuidanceCommand`] whose profile was flown in this tick (0 before the
        /// first command; check `TickReport::applied_answers_tick` to tell them apart).
        pub applied_cmd_seq: u64,
        /// CLOCK_MONOTONIC ns at the start of the tick that produced this state.
        pub stamp_tick_start_ns: u64,
        /// CLOCK_MONOTONIC ns immediately before the sample was sent.
        pub stamp_published_ns: u64,
        /// 1 if the engine was burning during this tick, 0 otherwise.
        pub engine_on: u8,
        /// 1 = final sample at cut-off: the flight is over and no more states follow.
        pub last: u8,
        /// Always 0.
        pub _reserved: [u8; 6],
    }
}

impl StateSample {
    /// An all-zero sample (run id 0, invalid for any real run).
    pub const fn zeroed() -> Self {
        StateSample {
            run_id: 0,
            seq: 0,
            tick: 0,
            t_s: 0.0,
            x: [0.0; NX],
            accel_sensed: [0.0; 3],
            u_applied: [0.0; NU],
            applied_cmd_seq: 0,
            stamp_tick_start_ns: 0,
            stamp_published_ns: 0,
            engine_on: 0,
            last: 0,
            _reserved: [0; 6],
        }
    }

    /// The state as a nalgebra vector.
    pub fn state(&self) -> crate::state::State {
        crate::state::State::from_column_slice(&self.x)
    }

    /// Whether this is the final sample of the flight.
    pub fn is_last(&self) -> bool {
        self.last != 0
    }

    /// Checks that the sample belongs to `run_id`, every float is finite and the flags are
    /// 0 or 1.
    pub fn is_valid(&self, run_id: u64) -> Result<(), RejectReason> {
        check_run(run_id, self.run_id)?;
        check_finite("t_s", &[self.t_s])?;
        check_finite("x", &self.x)?;
        check_finite("accel_sensed", &self.accel_sensed)?;
        check_finite("u_applied", &self.u_applied)?;
        check_flags(&[("engine_on", self.engine_on), ("last", self.last)])?;
        Ok(())
    }
}
