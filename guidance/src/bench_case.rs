//! The benchmarked guidance cycle: one instance and one measurement that needs a real
//! correction (a 10 % thrust loss seen at t = 5 s on the reference trajectory). Shared by the
//! cycle benchmark (`benches/cycle.rs`) and latbench's matched transport floor, whose pong
//! computes this cycle between receiving the state and answering.

use nalgebra::Vector3;
use shared_types::dynamics::sensed_acceleration;
use shared_types::messages::GuidanceMode;
use shared_types::scenario::{ClockMode, Scenario};
use shared_types::state::Control;

use crate::driver::mission;
use crate::error::GuidanceError;
use crate::pmpc::{Measurement, Pmpc};
use crate::settings::PmpcSettings;

/// A guidance with `n` nodes in `mode` on the built-in scenario, and the measurement at
/// t = 5 s of the reference flown with 90 % thrust: its cycle rescales the horizon,
/// re-samples the profile, predicts, linearises, solves and checks a correction.
pub fn thrust_loss_case(
    n: usize,
    mode: GuidanceMode,
) -> Result<(Pmpc, Measurement), GuidanceError> {
    let mut s = Scenario::default();
    s.guidance.nodes = n;
    s.guidance.mode = mode;
    let m = mission(&s)?;
    // Real time: the benchmarked cycle is the one a real-time guidance runs (its 50 ms QP
    // limit is far above a cycle's compute).
    let settings = PmpcSettings::from_scenario(&s, ClockMode::Realtime);
    let pmpc = Pmpc::new(settings, m.target, m.reference.profile.clone())?;
    let model = pmpc.model();
    // The state at 5 s on the reference (nominal thrust up to then).
    let p = &m.reference.profile;
    let mut x = s.initial.to_state();
    let dt = 0.01;
    for k in 0..500 {
        let t = k as f64 * dt;
        x = shared_types::rk4::rk4_step(
            |tt, xx| {
                shared_types::dynamics::derivative(xx, &p.eval(pmpc.grid(), tt), &model.propulsion)
            },
            t,
            &x,
            dt,
        );
    }
    let u: Control = p.eval(pmpc.grid(), 5.0);
    let a = sensed_acceleration(&x, &u, &s.vehicle.nominal().scaled(0.9));
    let meas = Measurement {
        t_s: 5.0,
        x,
        accel_sensed: Vector3::new(a.x, a.y, a.z),
        u_flown: u,
    };
    Ok((pmpc, meas))
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::messages::CycleStatus;

    #[test]
    fn the_case_needs_and_gets_a_correction() {
        let (mut g, m) = thrust_loss_case(10, GuidanceMode::Linear).unwrap();
        let out = g.cycle(&m).unwrap();
        assert_eq!(out.status, CycleStatus::Corrected, "{out:?}");
        assert!(out.miss_before[0].abs() > 100.0, "{:?}", out.miss_before);
    }
}
