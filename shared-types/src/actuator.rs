//! The thrust-vector actuator model, in one place: the plant flies it and the guidance predicts
//! and bounds with it (docs/math.md §7, README "The actuator chain").
//!
//! Per axis, in this order:
//!
//! ```text
//! command u_cmd --(behaviour: kc u_cmd, held, floating at 0, driven to a bound)--> target
//!               --(deflection bounds u_min .. u_max)--> bounded target
//!               --(rate limit rate_max per step)--> deflection flown
//! ```
//!
//! The plant's faults ([`ActuatorFault`]) are axis behaviours from the fault time on (before
//! it every axis follows its command with `kc = 1`); the guidance predicts with the behaviour
//! it believes (today `Follows { kc: kc_est }`). The guidance's commands stay inside the
//! [command range](ActuatorLimits::command_range): the deflection bounds divided by
//! [`MIN_EFFECTIVENESS`], the smallest effectiveness the guidance's estimate may take (below
//! it no command could reach a bound anyway, so a larger command would only wind up).

use crate::scenario::{ActuatorConfig, ActuatorFault};
use crate::state::Control;

/// The smallest control effectiveness the guidance's estimate may take; the command range is
/// the deflection bounds divided by it.
pub const MIN_EFFECTIVENESS: f64 = 0.5;

/// The largest control effectiveness the guidance's estimate may take.
pub const MAX_EFFECTIVENESS: f64 = 3.0;

/// Deflection bounds and rate limit per axis `[alpha, beta]`, rad and rad/s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorLimits {
    /// Lower deflection bounds, rad.
    pub u_min: [f64; 2],
    /// Upper deflection bounds, rad.
    pub u_max: [f64; 2],
    /// Rate limit of either deflection, rad/s (`INFINITY`: none).
    pub rate_max_rps: f64,
}

impl ActuatorLimits {
    /// The limits of a scenario's `[actuator]` table (degrees to radians).
    pub fn from_config(cfg: &ActuatorConfig) -> ActuatorLimits {
        ActuatorLimits {
            u_min: [
                cfg.alpha_min_deg.to_radians(),
                cfg.beta_min_deg.to_radians(),
            ],
            u_max: [
                cfg.alpha_max_deg.to_radians(),
                cfg.beta_max_deg.to_radians(),
            ],
            rate_max_rps: cfg.rate_max_dps.to_radians(),
        }
    }

    /// No bounds and no rate limit.
    pub fn unbounded() -> ActuatorLimits {
        ActuatorLimits {
            u_min: [f64::NEG_INFINITY; 2],
            u_max: [f64::INFINITY; 2],
            rate_max_rps: f64::INFINITY,
        }
    }

    /// `v` inside the deflection bounds of axis `c`.
    #[inline]
    pub fn bound(&self, c: usize, v: f64) -> f64 {
        v.clamp(self.u_min[c], self.u_max[c])
    }

    /// `from` moved toward `to` by at most the rate limit over `dt_s`.
    #[inline]
    pub fn rate_step(&self, from: f64, to: f64, dt_s: f64) -> f64 {
        let d = self.rate_max_rps * dt_s;
        from + (to - from).clamp(-d, d)
    }

    /// The command range `(lower, upper)` per axis, rad: the deflection bounds divided by
    /// [`MIN_EFFECTIVENESS`]. The guidance never commands outside it.
    pub fn command_range(&self) -> ([f64; 2], [f64; 2]) {
        (
            self.u_min.map(|v| v / MIN_EFFECTIVENESS),
            self.u_max.map(|v| v / MIN_EFFECTIVENESS),
        )
    }

    /// The commands `(lower, upper)` per axis that fly inside the deflection bounds with
    /// effectiveness `kc` (> 0), cut to the command range: `u_min / kc <= u <= u_max / kc`.
    /// A non-positive or non-finite `kc` gives the command range.
    pub fn command_bounds(&self, kc: [f64; 2]) -> ([f64; 2], [f64; 2]) {
        let (lo_r, hi_r) = self.command_range();
        let mut lo = lo_r;
        let mut hi = hi_r;
        for c in 0..2 {
            if kc[c] > 0.0 && kc[c].is_finite() {
                lo[c] = (self.u_min[c] / kc[c]).max(lo_r[c]);
                hi[c] = (self.u_max[c] / kc[c]).min(hi_r[c]);
            }
        }
        (lo, hi)
    }
}

/// How one axis's deflection responds to its command.
///
/// The plant flies every kind (its faults map onto them, see
/// [`AxisBehaviour::from_fault`]); the guidance predicts with what it believes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisBehaviour {
    /// The deflection follows `kc` times the command (`kc = 1`: healthy; otherwise a loss or
    /// gain of effectiveness).
    Follows {
        /// Effectiveness ratio.
        kc: f64,
    },
    /// The deflection is held at a value, rad (a lock in place).
    Held(f64),
    /// The deflection floats to 0 at the rate limit.
    Floating,
    /// The deflection is driven to a value (a bound: a hard-over) at the rate limit, rad.
    DrivenTo(f64),
}

impl AxisBehaviour {
    /// A healthy axis: `Follows { kc: 1 }`.
    pub const HEALTHY: AxisBehaviour = AxisBehaviour::Follows { kc: 1.0 };

    /// The behaviour of a plant fault on axis `c`, once active; `position` is the deflection
    /// at the fault time (a lock holds it).
    pub fn from_fault(
        fault: ActuatorFault,
        limits: &ActuatorLimits,
        c: usize,
        position: f64,
    ) -> AxisBehaviour {
        match fault {
            ActuatorFault::None => AxisBehaviour::HEALTHY,
            ActuatorFault::Loe { kc } => AxisBehaviour::Follows { kc },
            ActuatorFault::Float => AxisBehaviour::Floating,
            ActuatorFault::LockInPlace => AxisBehaviour::Held(position),
            ActuatorFault::HardOverMax => AxisBehaviour::DrivenTo(limits.u_max[c]),
            ActuatorFault::HardOverMin => AxisBehaviour::DrivenTo(limits.u_min[c]),
        }
    }

    /// The deflection this axis heads for under command `u_cmd` (before bounds and rate).
    #[inline]
    pub fn target(&self, u_cmd: f64) -> f64 {
        match *self {
            AxisBehaviour::Follows { kc } => kc * u_cmd,
            AxisBehaviour::Held(v) | AxisBehaviour::DrivenTo(v) => v,
            AxisBehaviour::Floating => 0.0,
        }
    }

    /// `d target / d u_cmd`: `kc` when it follows, 0 otherwise.
    #[inline]
    pub fn gain(&self) -> f64 {
        match *self {
            AxisBehaviour::Follows { kc } => kc,
            _ => 0.0,
        }
    }
}

/// The actuator: its limits and each axis's behaviour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorModel {
    /// Deflection bounds and rate limit.
    pub limits: ActuatorLimits,
    /// Behaviour of `[alpha, beta]`.
    pub axes: [AxisBehaviour; 2],
}

impl ActuatorModel {
    /// A healthy actuator with `limits`.
    pub fn healthy(limits: ActuatorLimits) -> ActuatorModel {
        ActuatorModel {
            limits,
            axes: [AxisBehaviour::HEALTHY; 2],
        }
    }

    /// Every axis following with effectiveness `kc` inside `limits`.
    pub fn following(limits: ActuatorLimits, kc: [f64; 2]) -> ActuatorModel {
        ActuatorModel {
            limits,
            axes: [
                AxisBehaviour::Follows { kc: kc[0] },
                AxisBehaviour::Follows { kc: kc[1] },
            ],
        }
    }

    /// The deflection commanded `u_cmd` heads for on axis `c`: behaviour, then bounds.
    #[inline]
    pub fn bounded_target(&self, c: usize, u_cmd: f64) -> f64 {
        self.limits.bound(c, self.axes[c].target(u_cmd))
    }

    /// [`ActuatorModel::bounded_target`] of both axes: the deflection an actuator that has
    /// had time to follow would fly (no rate limit).
    #[inline]
    pub fn settled(&self, u_cmd: &Control) -> Control {
        Control::new(
            self.bounded_target(0, u_cmd[0]),
            self.bounded_target(1, u_cmd[1]),
        )
    }

    /// `d settled / d u_cmd` per axis: the behaviour's gain inside the bounds, 0 where the
    /// bound holds the deflection.
    #[inline]
    pub fn settled_gain(&self, u_cmd: &Control) -> [f64; 2] {
        let mut g = [0.0; 2];
        for (c, gc) in g.iter_mut().enumerate() {
            let v = self.axes[c].target(u_cmd[c]);
            if v > self.limits.u_min[c] && v < self.limits.u_max[c] {
                *gc = self.axes[c].gain();
            }
        }
        g
    }

    /// One step of `dt_s` of the whole chain from deflection `from` under command `u_cmd`:
    /// the settled deflection, approached at most the rate limit. Also whether an axis could
    /// not follow (a bound cut its target, or the rate limit held it back).
    #[inline]
    pub fn step(&self, from: &[f64; 2], u_cmd: &Control, dt_s: f64) -> ([f64; 2], bool) {
        let mut out = *from;
        let mut saturated = false;
        for (c, o) in out.iter_mut().enumerate() {
            let target = self.axes[c].target(u_cmd[c]);
            let bounded = self.limits.bound(c, target);
            let moved = self.limits.rate_step(from[c], bounded, dt_s);
            if bounded != target || (moved - bounded).abs() > 1e-12 {
                saturated = true;
            }
            *o = moved;
        }
        (out, saturated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const D: f64 = std::f64::consts::PI / 180.0;

    fn limits() -> ActuatorLimits {
        ActuatorLimits {
            u_min: [-60.0 * D, -20.0 * D],
            u_max: [60.0 * D, 20.0 * D],
            rate_max_rps: 20.0 * D,
        }
    }

    /// The chain's order: effectiveness, then the bounds, then the rate limit.
    #[test]
    fn effectiveness_then_bounds_then_rate() {
        let m = ActuatorModel::following(limits(), [0.55, 2.0]);
        // 100 deg commanded at kc 0.55 flies 55 deg (inside); 15 deg at kc 2 heads for 30
        // deg, the 20 deg bound cuts it.
        let u = Control::new(100.0 * D, 15.0 * D);
        let s = m.settled(&u);
        assert!((s[0] - 55.0 * D).abs() < 1e-15);
        assert_eq!(s[1], 20.0 * D);
        assert_eq!(m.settled_gain(&u), [0.55, 0.0]);
        let (next, sat) = m.step(&[50.0 * D, 0.0], &u, 0.1);
        assert!(sat, "the rate limit holds beta back, the bound cuts it");
        assert!((next[0] - 52.0 * D).abs() < 1e-15, "2 deg in 0.1 s");
        assert!((next[1] - 2.0 * D).abs() < 1e-15);
        let (still, sat) = m.step(&s.into(), &u, 0.1);
        assert_eq!(still, <[f64; 2]>::from(s));
        assert!(sat, "beta's target is beyond its bound");
        let free = ActuatorModel::following(limits(), [1.0, 1.0]);
        let (at, sat) = free.step(&[0.1, 0.1], &Control::new(0.1, 0.1), 0.01);
        assert_eq!(at, [0.1, 0.1]);
        assert!(!sat);
    }

    /// Commands with effectiveness `kc` fly inside the bounds exactly within
    /// `command_bounds(kc)`, never wider than the command range.
    #[test]
    fn command_bounds_map_the_deflection_bounds() {
        let l = limits();
        let (lo, hi) = l.command_bounds([0.55, 1.25]);
        assert!((hi[0] - 60.0 * D / 0.55).abs() < 1e-12);
        assert!((lo[1] + 20.0 * D / 1.25).abs() < 1e-12);
        let m = ActuatorModel::following(l, [0.55, 1.25]);
        for c in 0..2 {
            let mut u = Control::zeros();
            u[c] = hi[c];
            assert!((m.settled(&u)[c] - l.u_max[c]).abs() < 1e-12);
            u[c] = hi[c] * 1.01;
            assert_eq!(m.settled(&u)[c], l.u_max[c]);
            assert_eq!(m.settled_gain(&u)[c], 0.0);
        }
        let (rlo, rhi) = l.command_range();
        assert_eq!(rhi[0], 120.0 * D);
        let (lo, hi) = l.command_bounds([0.2, 0.0]);
        assert_eq!((lo[0], hi[0]), (rlo[0], rhi[0]), "cut to the command range");
        assert_eq!((lo[1], hi[1]), (rlo[1], rhi[1]), "kc 0: the command range");
    }

    /// Each plant fault is one behaviour: held, floating, driven to a bound.
    #[test]
    fn faults_are_axis_behaviours() {
        let l = limits();
        let f = |fault, c| AxisBehaviour::from_fault(fault, &l, c, 0.3);
        assert_eq!(f(ActuatorFault::None, 0), AxisBehaviour::HEALTHY);
        assert_eq!(
            f(ActuatorFault::Loe { kc: 0.7 }, 0),
            AxisBehaviour::Follows { kc: 0.7 }
        );
        assert_eq!(f(ActuatorFault::LockInPlace, 1).target(5.0), 0.3);
        assert_eq!(f(ActuatorFault::Float, 1).target(5.0), 0.0);
        assert_eq!(f(ActuatorFault::HardOverMax, 1).target(-5.0), l.u_max[1]);
        assert_eq!(f(ActuatorFault::HardOverMin, 0).target(5.0), l.u_min[0]);
        assert_eq!(f(ActuatorFault::Float, 0).gain(), 0.0);
    }
}
