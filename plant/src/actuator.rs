//! The thrust-vector actuator: position bounds, rate limit and the faults of paper eq. 30
//! (design-math 6.7). It moves once per tick; within a tick the angle is interpolated linearly
//! between the tick's start and end positions (a first-order hold), so the integration sees a
//! continuous control.

use shared_types::scenario::{ActuatorConfig, ActuatorFault};
use shared_types::state::Control;

/// The actuator's state and settings, SI/radian.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuator {
    u_min: [f64; 2],
    u_max: [f64; 2],
    rate_max_rps: f64,
    faults: [ActuatorFault; 2],
    fault_start_s: f64,
    locked: [Option<f64>; 2],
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
        let u_min = [
            cfg.alpha_min_deg.to_radians(),
            cfg.beta_min_deg.to_radians(),
        ];
        let u_max = [
            cfg.alpha_max_deg.to_radians(),
            cfg.beta_max_deg.to_radians(),
        ];
        Actuator {
            u_min,
            u_max,
            rate_max_rps: cfg.rate_max_dps.to_radians(),
            faults,
            fault_start_s,
            locked: [None; 2],
            position: [
                position[0].clamp(u_min[0], u_max[0]),
                position[1].clamp(u_min[1], u_max[1]),
            ],
        }
    }

    /// Moves toward the command `u_cmd` over one tick of `dt_s` that starts at `t_s`; returns
    /// the positions at the start and the end of the tick and whether any axis was saturated
    /// (bound or rate limit).
    pub fn step(&mut self, t_s: f64, u_cmd: Control, dt_s: f64) -> ([f64; 2], [f64; 2], bool) {
        let start = self.position;
        let mut saturated = false;
        let active = t_s >= self.fault_start_s;
        for c in 0..2 {
            let target = if active {
                match self.faults[c] {
                    ActuatorFault::None => u_cmd[c],
                    ActuatorFault::Loe { kc } => kc * u_cmd[c],
                    ActuatorFault::Float => 0.0,
                    ActuatorFault::LockInPlace => *self.locked[c].get_or_insert(start[c]),
                    ActuatorFault::HardOverMax => self.u_max[c],
                    ActuatorFault::HardOverMin => self.u_min[c],
                }
            } else {
                u_cmd[c]
            };
            let bounded = target.clamp(self.u_min[c], self.u_max[c]);
            let max_move = self.rate_max_rps * dt_s;
            let moved = start[c] + (bounded - start[c]).clamp(-max_move, max_move);
            // A saturation is a command the actuator could not follow: a bound cut it, or the
            // rate limit held it back.
            if bounded != target || (moved - bounded).abs() > 1e-12 {
                saturated = true;
            }
            self.position[c] = moved;
        }
        (start, self.position, saturated)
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
