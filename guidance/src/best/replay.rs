//! The plant's own tick, replayed offline: a control profile flown open loop from a tick of
//! a flight, with the plant's integrator (one RK4 step per tick over a first-order hold of
//! the actuator's positions), its actuator chain (behaviour, bounds, rate limit, the faults
//! switched on at their time) and its thrust change, cut off at the commanded time or at
//! burnout. The best-achievable solve judges its candidates with it, so that its numbers are
//! those of a flight the plant would fly, not of the guidance's coarser prediction.

use shared_types::actuator::{ActuatorLimits, ActuatorModel, AxisBehaviour};
use shared_types::dynamics::derivative;
use shared_types::rk4::{all_finite, rk4_step};
use shared_types::scenario::Scenario;
use shared_types::state::{Control, MASS, State};

use crate::gauss::LgGrid;
use crate::profile::ControlProfile;

/// Where a replay starts: a tick of the flight, its state and actuator positions, and each
/// axis's behaviour (the faults already switched on, or not yet).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayStart {
    /// The plant tick.
    pub tick: u64,
    /// The state at the start of that tick.
    pub x: State,
    /// The actuator's positions then, rad.
    pub position: [f64; 2],
    /// Each axis's behaviour once the faults are on (`None`: they are not on yet, and switch
    /// on at the scenario's fault time with the position they find).
    pub faulted: Option<[AxisBehaviour; 2]>,
}

/// What a replay ends with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayEnd {
    /// The state at the end (at cut-off when the engine stopped).
    pub x: State,
    /// The time of that state, s.
    pub t_s: f64,
    /// The actuator's positions then, rad.
    pub position: [f64; 2],
    /// The tick the replay stopped at (the next one to fly).
    pub tick: u64,
    /// The axes' behaviour then (`None`: the faults are not on yet).
    pub faulted: Option<[AxisBehaviour; 2]>,
    /// The engine cut off.
    pub cut_off: bool,
}

/// The plant of a scenario, for replays.
#[derive(Debug, Clone)]
pub struct PlantReplay<'a> {
    s: &'a Scenario,
    grid: &'a LgGrid,
    limits: ActuatorLimits,
    dt_s: f64,
}

impl ReplayEnd {
    /// The start of a replay that carries on from here.
    pub fn next_start(&self) -> ReplayStart {
        ReplayStart {
            tick: self.tick,
            x: self.x,
            position: self.position,
            faulted: self.faulted,
        }
    }
}

impl<'a> PlantReplay<'a> {
    /// The plant of validated scenario `s`; profiles are evaluated on `grid`.
    pub fn new(s: &'a Scenario, grid: &'a LgGrid) -> PlantReplay<'a> {
        PlantReplay {
            s,
            grid,
            limits: ActuatorLimits::from_config(&s.actuator),
            dt_s: 1.0 / f64::from(s.plant.rate_hz),
        }
    }

    /// The grid the replayed profiles are evaluated on.
    pub fn grid(&self) -> &'a LgGrid {
        self.grid
    }

    /// The tick length, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The time of tick `k`, s (`k dt`, as the plant computes it).
    pub fn time_of(&self, k: u64) -> f64 {
        k as f64 * self.dt_s
    }

    /// The first tick at or after `t_s` (where the plant switches a fault or a thrust change
    /// on).
    pub fn tick_at(&self, t_s: f64) -> u64 {
        let mut k = (t_s / self.dt_s).floor().max(0.0) as u64;
        while self.time_of(k) < t_s {
            k += 1;
        }
        while k > 0 && self.time_of(k - 1) >= t_s {
            k -= 1;
        }
        k
    }

    /// The start of a flight of profile `p` from t = 0, as the plant starts it: the initial
    /// state, the scenario's initial deflection or, without one, the profile's angle at 0
    /// through the actuator chain (a fault active at 0 applies at once).
    pub fn flight_start(&self, p: &ControlProfile) -> ReplayStart {
        let s = self.s;
        let mut start = ReplayStart {
            tick: 0,
            x: s.initial.to_state(),
            position: [0.0; 2],
            faulted: None,
        };
        let u0 = s.actuator.initial_deflection();
        let healthy = ActuatorModel::healthy(self.limits);
        match u0 {
            Some(u) => {
                start.position = [self.limits.bound(0, u[0]), self.limits.bound(1, u[1])];
                start.faulted = self.faults_at(0.0, start.position);
            }
            None => {
                let cmd = p.eval(self.grid, 0.0);
                start.position = healthy.settled(&cmd).into();
                start.faulted = self.faults_at(0.0, start.position);
                if let Some(axes) = start.faulted {
                    let m = ActuatorModel {
                        limits: self.limits,
                        axes,
                    };
                    for c in 0..2 {
                        if let AxisBehaviour::Follows { .. } = axes[c] {
                            start.position[c] = m.bounded_target(c, cmd[c]);
                        }
                    }
                }
            }
        }
        start
    }

    /// The axes' behaviour with the faults on at `t_s`, the positions then `position`
    /// (`None` before the fault time).
    pub fn faults_at(&self, t_s: f64, position: [f64; 2]) -> Option<[AxisBehaviour; 2]> {
        let p = &self.s.perturbation;
        (t_s >= p.fault_start_s).then(|| {
            let f = [p.alpha_fault, p.beta_fault];
            std::array::from_fn(|c| AxisBehaviour::from_fault(f[c], &self.limits, c, position[c]))
        })
    }

    /// Flies `p` from `start` to its cut-off (or burnout), or until tick `until` when given.
    pub fn fly(&self, start: &ReplayStart, p: &ControlProfile, until: Option<u64>) -> ReplayEnd {
        let v = &self.s.vehicle;
        let pert = &self.s.perturbation;
        let mut x = start.x;
        let mut pos = start.position;
        let mut faulted = start.faulted;
        let mut k = start.tick;
        let mut t = self.time_of(k);
        loop {
            if until.is_some_and(|u| k >= u) {
                return ReplayEnd {
                    x,
                    t_s: t,
                    position: pos,
                    tick: k,
                    faulted,
                    cut_off: false,
                };
            }
            let t0 = self.time_of(k);
            let t1 = self.time_of(k + 1);
            let kt = if t0 >= pert.k_t_start_s {
                pert.k_t
            } else {
                1.0
            };
            let prop = v.nominal().scaled(kt);
            let t_burnout = t0 + (x[MASS] - v.burnout_mass_kg) / prop.mdot_kgps.max(1e-300);
            let t_cut = p.tf_s.min(t_burnout);
            let (t_end, last) = if t_cut <= t1 {
                (t_cut.max(t0), true)
            } else {
                (t1, false)
            };
            if faulted.is_none() {
                faulted = self.faults_at(t0, pos);
            }
            let model = ActuatorModel {
                limits: self.limits,
                axes: faulted.unwrap_or([AxisBehaviour::HEALTHY; 2]),
            };
            let u_start = pos;
            let (u_end, _) = model.step(&u_start, &p.eval(self.grid, t1), self.dt_s);
            let hold = |tt: f64| {
                let f = ((tt - t0) / self.dt_s).clamp(0.0, 1.0);
                Control::new(
                    u_start[0] + f * (u_end[0] - u_start[0]),
                    u_start[1] + f * (u_end[1] - u_start[1]),
                )
            };
            let dt = t_end - t0;
            if dt > 0.0 {
                let xn = rk4_step(|tt, xx| derivative(xx, &hold(tt), &prop), t0, &x, dt);
                if all_finite(&xn) {
                    x = xn;
                }
            }
            let h = hold(t_end);
            pos = [h[0], h[1]];
            k += 1;
            t = t_end;
            if last {
                return ReplayEnd {
                    x,
                    t_s: t,
                    position: pos,
                    tick: k,
                    faulted,
                    cut_off: true,
                };
            }
        }
    }
}
