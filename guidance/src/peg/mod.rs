//! Powered explicit guidance (PEG): the law flown today on exo-atmospheric upper stages, as
//! the baseline beside PMPC, flown on the same plant, deadlines and command message.
//!
//! The law is Unified Powered Flight Guidance (Brand, Brown and Higgins, *Unified Powered
//! Flight Guidance*, 1973, NTRS 19740004402), the Space Shuttle's form of Teren's linear-
//! tangent explicit guidance (*Explicit Guidance Equations for Multistage Boost
//! Trajectories*, 1966, NTRS 19660006073), for one constant-thrust stage:
//!
//! * thrust integrals `L, J, S, Q, P, H` of the remaining burn ([`integrals`], UPFG block 4);
//! * the velocity to be gained `vgo` and the time to go from the rocket equation, iterated
//!   ([`upfg::pass`], blocks 3, 5 and 6);
//! * linear-tangent steering `iF(t) = unit(lambda + lambda_dot (t - t_lambda))`
//!   ([`steering`], the turning-rate block);
//! * gravity over the remaining burn from the coasting conic of the thrust-offset state
//!   ([`gravity`]);
//! * the target: cut-off radius, speed, flight-path angle and orbit plane of the product's
//!   reference end state (`crate::reference`), downrange free ([`target`]).
//!
//! Where this departs from the report, and why:
//!
//! * **Gravity conic.** UPFG extrapolates the conic with Goodyear's CSE routine; here RK4
//!   integrates the same conic (2 s steps, under a millimetre off over the burn).
//! * **Sensed velocity.** UPFG subtracts the accelerometers' accumulated velocity change from
//!   `vgo` between cycles; the state sample carries the navigated state, so the change is
//!   the velocity change less the trapezoidal gravity over the interval.
//! * **Passes per cycle.** UPFG makes one pass per cycle and lets the cycles converge; here
//!   each cycle repeats the pass until the time to go changes by less than
//!   [`PegSettings::tgo_tol_s`] (at most [`PegSettings::max_passes`]; the first cycle,
//!   from the initial guess, [`PegSettings::first_passes`]), so every command is a
//!   converged one.
//! * **Command.** The law is an inertial direction; the product's command is `[alpha,
//!   beta]` at the LG node times relative to the velocity frame, read off the burn flown with
//!   the law ([`nodes`]). The plant flies the Lagrange polynomial through those nodes.
//! * **Thrust.** The thrust acceleration is the thrust estimate the PMPC uses (the sensed
//!   acceleration: `kT = |a| m / T`), with the vehicle's Isp.
//!
//! Cut-off is at the commanded time to go. Once it is below [`PegSettings::hold_s`] the
//! law's last command (steering and cut-off time) is held: `lambda_dot` grows without bound
//! as the burn shrinks to nothing, so the last seconds fly the last converged law.

pub mod gravity;
pub mod integrals;
pub mod nodes;
pub mod steering;
pub mod target;
pub mod upfg;

use nalgebra::Vector3;
use shared_types::constants::{G0_MPS2, MU_M3PS2};
use shared_types::dynamics::to_cartesian;
use shared_types::messages::CycleStatus;
use shared_types::scenario::Scenario;
use shared_types::state::{MASS, State};
use shared_types::vehicle::Vehicle;

use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::pmpc::{CycleTimings, Measurement};
use crate::profile::ControlProfile;
use crate::timing::Instant;
use gravity::Gravity;
use steering::Steering;
use target::PegTarget;
use upfg::{Burn, Memory, pass};

/// Most passes a cycle records the time-to-go change of.
pub const MAX_RECORDED_PASSES: usize = 64;

/// PEG's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PegSettings {
    /// The vehicle as the guidance knows it (nominal thrust, Isp, burnout mass).
    pub vehicle: Vehicle,
    /// Estimate the thrust from the sensed acceleration (else fly the nominal thrust).
    pub estimate_thrust: bool,
    /// Hold the last command once the time to go is below this, s.
    pub hold_s: f64,
    /// A cycle's passes stop when the time to go changes by less than this, s.
    pub tgo_tol_s: f64,
    /// Most passes of a cycle.
    pub max_passes: usize,
    /// Most passes of the first cycle (from the initial guess).
    pub first_passes: usize,
    /// The gravity field predicted with.
    pub gravity: Gravity,
}

impl PegSettings {
    /// The settings of a validated scenario: its vehicle, thrust estimate and the guidance's
    /// `coast_s` as the hold.
    pub fn from_scenario(s: &Scenario) -> PegSettings {
        PegSettings {
            vehicle: s.vehicle,
            estimate_thrust: s.guidance.estimate_thrust,
            hold_s: s.guidance.coast_s,
            // 1 ms of burn is 0.04 m/s of speed at the mission's cut-off acceleration.
            tgo_tol_s: 1e-4,
            max_passes: 8,
            first_passes: MAX_RECORDED_PASSES,
            gravity: Gravity::Central { mu_m3ps2: MU_M3PS2 },
        }
    }
}

/// What one PEG cycle did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PegOutcome {
    /// `Corrected`: a new converged law commanded; `Coast`: the last command held;
    /// `Fallback`: a pass failed and the previous command was kept.
    pub status: CycleStatus,
    /// Time to go after the cycle, s.
    pub tgo_s: f64,
    /// Passes made.
    pub passes: usize,
    /// `|tgo_k - tgo_{k-1}| / tgo_k` of pass `k` (the first against the time to go the
    /// cycle started from), for the first `passes` entries.
    pub tgo_changes: [f64; MAX_RECORDED_PASSES],
    /// The state at cut-off the commanded burn is predicted to reach.
    pub predicted_end: State,
    /// Compute split: `predict_ns` the node sampling, `solve_ns` the passes.
    pub timings: CycleTimings,
}

/// The position, velocity and time of the last cycle's state.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Last {
    t_s: f64,
    r: Vector3<f64>,
    v: Vector3<f64>,
}

/// One PEG instance: the settings, the target, UPFG's memory and the command.
#[derive(Debug, Clone)]
pub struct Peg {
    settings: PegSettings,
    target: PegTarget,
    grid: LgGrid,
    memory: Option<Memory>,
    last: Option<Last>,
    steering: Option<Steering>,
    profile: ControlProfile,
    predicted_end: State,
    kt_est: f64,
    held: bool,
}

impl Peg {
    /// PEG aiming at `target`'s radius, speed, flight-path angle and plane, commanding on
    /// `grid`'s nodes; `start` is commanded until the first cycle has a law.
    pub fn new(settings: PegSettings, target: &State, grid: LgGrid, start: ControlProfile) -> Peg {
        Peg {
            settings,
            target: PegTarget::from_state(target),
            grid,
            memory: None,
            last: None,
            steering: None,
            profile: start,
            predicted_end: *target,
            kt_est: 1.0,
            held: false,
        }
    }

    /// The commanded profile.
    pub fn profile(&self) -> &ControlProfile {
        &self.profile
    }

    /// The thrust scale estimate.
    pub fn kt_est(&self) -> f64 {
        self.kt_est
    }

    /// The target as PEG aims at it.
    pub fn target(&self) -> &PegTarget {
        &self.target
    }

    /// The current steering law (none before the first converged cycle).
    pub fn steering(&self) -> Option<&Steering> {
        self.steering.as_ref()
    }

    /// The thrust scale from the sensed acceleration, as the PMPC driver estimates it
    /// (`kT = |a| m / T`), when the settings ask for it.
    fn estimate_thrust(&mut self, m: &Measurement) {
        if self.settings.estimate_thrust {
            let kt = m.accel_sensed.norm() * m.x[MASS] / self.settings.vehicle.thrust_n;
            // No thrust sensed (the sample at cut-off): the estimate stays.
            if kt.is_finite() && kt > 0.05 {
                self.kt_est = kt;
            }
        }
    }

    /// One cycle on a measurement: thrust estimate, the passes, the command.
    pub fn cycle(&mut self, m: &Measurement) -> Result<PegOutcome, GuidanceError> {
        if !(m.t_s.is_finite()
            && m.x.iter().all(|v| v.is_finite())
            && m.accel_sensed.iter().all(|v| v.is_finite()))
        {
            return Err(GuidanceError::NonFinite {
                what: "measurement",
            });
        }
        let veh = self.settings.vehicle;
        let mass = m.x[MASS];
        self.estimate_thrust(m);
        let mut out = PegOutcome {
            status: CycleStatus::Coast,
            tgo_s: self.profile.tf_s - m.t_s,
            passes: 0,
            tgo_changes: [0.0; MAX_RECORDED_PASSES],
            predicted_end: self.predicted_end,
            timings: CycleTimings::default(),
        };
        if self.held {
            return Ok(out);
        }
        let (r, v) = to_cartesian(&m.x);
        let propulsion = veh.nominal().scaled(self.kt_est);
        let burn = Burn {
            ve_mps: G0_MPS2 * veh.isp_s,
            accel_mps2: propulsion.thrust_n / mass,
            max_s: 0.999 * veh.time_to_burnout_s(mass, self.kt_est),
        };
        let g = self.settings.gravity;
        let (mut mem, most) = match (self.memory, self.last) {
            (Some(mut mem), Some(last)) => {
                // What the thrust gained since the last cycle: the velocity change less
                // gravity's (trapezoidal over the interval).
                let dt = m.t_s - last.t_s;
                let dv_grav = (g.at(&r) + g.at(&last.r)) * (0.5 * dt);
                mem.vgo -= (v - last.v) - dv_grav;
                (mem, self.settings.max_passes)
            }
            _ => (
                Memory::initial(&r, &v, &burn, &self.target, &g),
                self.settings.first_passes,
            ),
        };
        self.last = Some(Last { t_s: m.t_s, r, v });
        let clock = Instant::now();
        let mut steering = None;
        for k in 0..most.min(MAX_RECORDED_PASSES) {
            let Some(p) = pass(m.t_s, &r, &v, &mem, &burn, &self.target, &g) else {
                break;
            };
            let change = (p.memory.tgo_s - mem.tgo_s).abs();
            out.tgo_changes[k] = change / p.memory.tgo_s;
            out.passes = k + 1;
            mem = p.memory;
            steering = Some(p.turning.steering);
            if change < self.settings.tgo_tol_s {
                break;
            }
        }
        out.timings.solve_ns = elapsed_ns(&clock);
        // Kept even when no pass succeeded: it holds the thrust's velocity change up to
        // this state, which the next cycle's update must not count again or lose.
        self.memory = Some(mem);
        let Some(law) = steering else {
            out.status = CycleStatus::Fallback;
            return Ok(out);
        };
        self.steering = Some(law);
        let tf = m.t_s + mem.tgo_s;
        if !(tf > m.t_s && tf.is_finite()) {
            return Err(GuidanceError::BadHorizon {
                t0_s: m.t_s,
                tf_s: tf,
            });
        }
        let clock = Instant::now();
        self.predicted_end = nodes::sample(
            &self.grid,
            &law,
            &propulsion,
            &g,
            (m.t_s, tf),
            (&r, &v, mass),
            &mut self.profile,
        );
        out.timings.predict_ns = elapsed_ns(&clock);
        if !self.profile.is_valid() {
            return Err(GuidanceError::NonFinite {
                what: "PEG command",
            });
        }
        self.held = mem.tgo_s < self.settings.hold_s;
        out.status = CycleStatus::Corrected;
        out.tgo_s = mem.tgo_s;
        out.predicted_end = self.predicted_end;
        Ok(out)
    }
}

fn elapsed_ns(t: &Instant) -> u64 {
    u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

#[cfg(test)]
mod tests;
