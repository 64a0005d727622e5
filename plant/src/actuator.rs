//! The plant's thrust-vector actuator: the one actuator model of
//! [`shared_types::actuator`] (behaviour, deflection bounds, rate limit, in that order) with
//! the faults of paper eq. 30 (`docs/math.md §7`) switched on at their time. It moves once per
//! tick; within a tick the angle is interpolated linearly between the tick's start and end
//! positions (a first-order hold), so the integration sees a continuous control.

use shared_types::actuator::{ActuatorLimits, ActuatorModel, AxisBehaviour};
use shared_types::scenario::{ActuatorConfig, ActuatorFault};
use shared_types::state::Control;

/// The actuator's state and settings, SI/radian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    model: ActuatorModel,
    faults: [ActuatorFault; 2],
    fault_start_s: f64,
    /// The faults have replaced the healthy behaviours (from the first tick at or after
    /// `fault_start_s`).
    faulted: bool,
    /// Current position `[alpha, beta]`, rad.
    pub position: [f64; 2],
}

impl Actuator {
    /// An actuator at `position` (clipped to its bounds).
    pub fn new(
        cfg: &ActuatorConfig,
        faults: [ActuatorFault; 2],
        fault_start_s: f64,
        position: Control,
    ) -> Actuator {
        let limits = ActuatorLimits::from_config(cfg);
        Actuator {
            model: ActuatorModel::healthy(limits),
            faults,
            fault_start_s,
            faulted: false,
            position: [limits.bound(0, position[0]), limits.bound(1, position[1])],
        }
    }

    /// The actuator model it flies now (healthy before the fault time).
    pub fn model(&self) -> &ActuatorModel {
        &self.model
    }

    /// Switches the faults on at `t_s` if their time has come: each axis's behaviour becomes
    /// its fault's (a lock holds the position it has now).
    fn activate_faults(&mut self, t_s: f64) {
        if self.faulted || t_s < self.fault_start_s {
            return;
        }
        for c in 0..2 {
            self.model.axes[c] =
                AxisBehaviour::from_fault(self.faults[c], &self.model.limits, c, self.position[c]);
        }
        self.faulted = true;
    }

    /// Puts the actuator where it would be at `t_s` had it followed the command `u_cmd` for
    /// long enough (the start-up: "as if the actuator had followed the steering before the
    /// flight"): the healthy deflection inside the bounds, then, when a fault is active at
    /// `t_s`, a loss of effectiveness applied at once; the other faults (held, floating,
    /// driven to a bound) act from there at the rate limit, tick by tick.
    pub fn start_following(&mut self, t_s: f64, u_cmd: Control) {
        self.position = ActuatorModel::healthy(self.model.limits)
            .settled(&u_cmd)
            .into();
        self.activate_faults(t_s);
        for c in 0..2 {
            if let AxisBehaviour::Follows { .. } = self.model.axes[c] {
                self.position[c] = self.model.bounded_target(c, u_cmd[c]);
            }
        }
    }

    /// Moves toward the command `u_cmd` over one tick of `dt_s` that starts at `t_s`; returns
    /// the positions at the start and the end of the tick and whether any axis was saturated
    /// (bound or rate limit).
    pub fn step(&mut self, t_s: f64, u_cmd: Control, dt_s: f64) -> ([f64; 2], [f64; 2], bool) {
        self.activate_faults(t_s);
        let start = self.position;
        let (end, saturated) = self.model.step(&start, &u_cmd, dt_s);
        self.position = end;
        (start, end, saturated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> ActuatorConfig {
        ActuatorConfig {
            alpha_min_deg: -10.0,
            alpha_max_deg: 10.0,
            beta_min_deg: -5.0,
            beta_max_deg: 5.0,
            rate_max_dps: 10.0,
            initial_alpha_deg: None,
            initial_beta_deg: None,
        }
    }

    #[test]
    fn bounds_and_rate_limit_hold() {
        let mut a = Actuator::new(&cfg(), [ActuatorFault::None; 2], 0.0, Control::zeros());
        let (_, end, sat) = a.step(0.0, Control::new(1.0, -1.0), 0.01);
        assert!(
            (end[0] - 0.1_f64.to_radians()).abs() < 1e-15,
            "rate limit 10 deg/s over 10 ms"
        );
        assert!(sat);
        for k in 0..300 {
            a.step(0.01 * k as f64, Control::new(1.0, -1.0), 0.01);
        }
        assert!((a.position[0] - 10_f64.to_radians()).abs() < 1e-15);
        assert!((a.position[1] + 5_f64.to_radians()).abs() < 1e-15);
    }

    /// At start-up the deflection is the command through the chain: bounds, and a loss of
    /// effectiveness active at t = 0 (not the bare command).
    #[test]
    fn the_start_applies_bounds_and_effectiveness() {
        // kc 0.5: 0.5 rad flies 0.25 rad, beyond the 10 deg bound.
        let u = Control::new(0.5, -0.03);
        let mut loe = Actuator::new(&cfg(), [ActuatorFault::Loe { kc: 0.5 }; 2], 0.0, u);
        loe.start_following(0.0, u);
        assert_eq!(loe.position, [10_f64.to_radians(), -0.015]);
        let mut late = Actuator::new(&cfg(), [ActuatorFault::Loe { kc: 0.5 }; 2], 1.0, u);
        late.start_following(0.0, Control::new(0.05, -0.03));
        assert_eq!(late.position, [0.05, -0.03], "no fault before its time");
        let mut lock = Actuator::new(&cfg(), [ActuatorFault::LockInPlace; 2], 0.0, u);
        lock.start_following(0.0, Control::new(0.05, 0.5));
        lock.step(0.0, Control::new(-0.1, 0.0), 0.01);
        assert_eq!(
            lock.position,
            [0.05, 5_f64.to_radians()],
            "locked where it started"
        );
    }

    #[test]
    fn faults_act_from_their_start() {
        let u = Control::new(0.05, 0.02);
        let mut loe = Actuator::new(&cfg(), [ActuatorFault::Loe { kc: 0.5 }; 2], 1.0, u);
        loe.step(0.5, u, 0.01);
        assert_eq!(loe.position, [0.05, 0.02]);
        for k in 0..100 {
            loe.step(1.0 + 0.01 * k as f64, u, 0.01);
        }
        assert!((loe.position[0] - 0.025).abs() < 1e-15);
        let mut lip = Actuator::new(&cfg(), [ActuatorFault::LockInPlace; 2], 0.0, u);
        lip.step(0.0, Control::new(-0.1, 0.0), 0.01);
        assert_eq!(lip.position, [0.05, 0.02]);
        let mut hof = Actuator::new(
            &cfg(),
            [ActuatorFault::HardOverMax, ActuatorFault::Float],
            0.0,
            u,
        );
        for k in 0..200 {
            hof.step(0.01 * k as f64, u, 0.01);
        }
        assert!((hof.position[0] - 10_f64.to_radians()).abs() < 1e-15);
        assert_eq!(hof.position[1], 0.0);
    }
}
