//! The plant model: one fixed tick of the vehicle, with the actuator, the thrust
//! perturbation, the engine cut-off exactly at the commanded time, and RK4.

use shared_types::dynamics::{derivative, sensed_acceleration};
use shared_types::interp::NodeProfile;
use shared_types::rk4::{all_finite, rk4_step};
use shared_types::scenario::Scenario;
use shared_types::state::{Control, MASS, State};
use shared_types::vehicle::{Propulsion, Vehicle};

use crate::actuator::Actuator;

/// What one tick produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickResult {
    /// State at the end of the tick (at cut-off if the engine stopped in it).
    pub x: State,
    /// Time at the end of the tick, s (the cut-off time for the last tick).
    pub t_end_s: f64,
    /// Actuator angles at the end of the tick, rad.
    pub u_applied: Control,
    /// Sensed acceleration at the end of the tick (velocity frame), m/s^2.
    pub accel_sensed: [f64; 3],
    /// An actuator axis was saturated during the tick.
    pub saturated: bool,
    /// The engine cut off in this tick: the flight is over.
    pub last: bool,
}

/// The simulated vehicle.
#[derive(Debug, Clone)]
pub struct PlantModel {
    vehicle: Vehicle,
    k_t: f64,
    k_t_start_s: f64,
    dt_s: f64,
    /// Current state.
    pub x: State,
    /// Current tick index.
    pub tick: u64,
    actuator: Actuator,
    done: bool,
}

impl PlantModel {
    /// The plant of a validated scenario at tick 0, its actuator at `u0`.
    pub fn new(s: &Scenario, u0: Control) -> PlantModel {
        let p = &s.perturbation;
        PlantModel {
            vehicle: s.vehicle,
            k_t: p.k_t,
            k_t_start_s: p.k_t_start_s,
            dt_s: 1.0 / f64::from(s.plant.rate_hz),
            x: s.initial.to_state(),
            tick: 0,
            actuator: Actuator::new(
                &s.actuator,
                [p.alpha_fault, p.beta_fault],
                p.fault_start_s,
                u0,
            ),
            done: false,
        }
    }

    /// Puts the actuator where following the command `u_cmd` would have put it by now (the
    /// plant does this once, with the start-up command's angle at time 0, before the first
    /// tick, when the scenario gives no initial deflection): the actuator chain without its
    /// rate limit, so bounds and a loss of effectiveness apply to the first deflection too.
    pub fn start_actuator_following(&mut self, u_cmd: Control) {
        let t = self.time_of(self.tick);
        self.actuator.start_following(t, u_cmd);
    }

    /// Tick length, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Simulated time of tick `k`, s: always `k * dt`, never an accumulated sum.
    pub fn time_of(&self, tick: u64) -> f64 {
        tick as f64 * self.dt_s
    }

    /// The engine as it runs at time `t_s`.
    pub fn propulsion_at(&self, t_s: f64) -> Propulsion {
        let k = if t_s >= self.k_t_start_s {
            self.k_t
        } else {
            1.0
        };
        self.vehicle.nominal().scaled(k)
    }

    /// The actuator angles now.
    pub fn actuator_position(&self) -> Control {
        Control::new(self.actuator.position[0], self.actuator.position[1])
    }

    /// Sensed acceleration at the current state with the current actuator angles.
    pub fn sensed_now(&self) -> [f64; 3] {
        let t = self.time_of(self.tick);
        let a = sensed_acceleration(&self.x, &self.actuator_position(), &self.propulsion_at(t));
        [a.x, a.y, a.z]
    }

    /// True once the engine has cut off.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// Flies one tick with `profile`, cutting the engine off at `profile.tf_s` (or at
    /// burnout) with a shortened last step.
    pub fn step(&mut self, profile: &NodeProfile) -> TickResult {
        let t0 = self.time_of(self.tick);
        let t1 = self.time_of(self.tick + 1);
        let p = self.propulsion_at(t0);
        let t_burnout =
            t0 + (self.x[MASS] - self.vehicle.burnout_mass_kg) / p.mdot_kgps.max(1e-300);
        let t_cut = profile.tf_s.min(t_burnout);
        let (t_end, last) = if t_cut <= t1 {
            (t_cut.max(t0), true)
        } else {
            (t1, false)
        };
        let dt = t_end - t0;
        let (u_start, u_end, saturated) = self.actuator.step(t0, profile.eval(t1), self.dt_s);
        // First-order hold between the tick's actuator positions (over the full tick; a
        // shortened last step uses the first part of it).
        let hold = |t: f64| {
            let f = ((t - t0) / self.dt_s).clamp(0.0, 1.0);
            Control::new(
                u_start[0] + f * (u_end[0] - u_start[0]),
                u_start[1] + f * (u_end[1] - u_start[1]),
            )
        };
        if dt > 0.0 {
            let x = rk4_step(|t, x| derivative(x, &hold(t), &p), t0, &self.x, dt);
            if all_finite(&x) {
                self.x = x;
            }
        }
        let u_applied = hold(t_end);
        self.tick += 1;
        self.done = last;
        let a = if last {
            [0.0; 3]
        } else {
            let a = sensed_acceleration(&self.x, &u_applied, &self.propulsion_at(t_end));
            [a.x, a.y, a.z]
        };
        TickResult {
            x: self.x,
            t_end_s: t_end,
            u_applied,
            accel_sensed: a,
            saturated,
            last,
        }
    }
}
