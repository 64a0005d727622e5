//! Prediction (paper step 1, docs/math.md §4.1): integrate the nonlinear model from the
//! measured state with the current profile to the cut-off, piecewise through the node times,
//! so that the node states are exact integration states.

use shared_types::actuator::{ActuatorLimits, ActuatorModel, AxisBehaviour};
use shared_types::dynamics::derivative;
use shared_types::rk4::all_finite;
use shared_types::state::{Control, State};
use shared_types::vehicle::Propulsion;

use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::profile::ControlProfile;

/// Where the predicted actuator starts at the beginning of the horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ActuatorStart {
    /// No actuator state: the flown angles are the settled deflection of the command at every
    /// instant (no rate limit; the reference generation and tests).
    Settled,
    /// At this deflection (the measured one), rad; from there it moves toward the settled
    /// deflection of the command at most the rate limit.
    At(Control),
    /// At the settled deflection of the profile's own value at the horizon's start (the
    /// actuator has followed the steering before, as the plant's start-up without an initial
    /// deflection puts it), then as [`ActuatorStart::At`].
    FollowingProfile,
}

/// How one actuator axis flies, as the guidance predicts it. Today's behaviour, and every
/// axis's until a fault is detected ([`crate::fault_detect`]), is [`AxisModel::Follows`]: the
/// commanded angle times the effectiveness, bounded, through the rate limit. The other models
/// ignore the command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AxisModel {
    /// Follows the command with the effectiveness estimate `kc`.
    Follows,
    /// Held at this angle, rad (lock in place).
    Held(f64),
    /// Floating: driven to 0 at the rate limit.
    Floating,
    /// Driven to this bound, rad, at the rate limit (hard-over).
    Driven(f64),
}

impl AxisModel {
    /// The shared actuator model's behaviour of this axis (`shared_types::actuator`, what the
    /// plant flies), following with effectiveness `kc` when it follows its command.
    #[inline]
    pub fn behaviour(&self, kc: f64) -> AxisBehaviour {
        match *self {
            AxisModel::Follows => AxisBehaviour::Follows { kc },
            AxisModel::Held(v) => AxisBehaviour::Held(v),
            AxisModel::Floating => AxisBehaviour::Floating,
            AxisModel::Driven(b) => AxisBehaviour::DrivenTo(b),
        }
    }

    /// Whether the axis follows its command.
    pub fn follows(&self) -> bool {
        matches!(self, AxisModel::Follows)
    }

    /// A short name for reports: `follows`, `held`, `float`, `hard-over`.
    pub fn name(&self) -> &'static str {
        match self {
            AxisModel::Follows => "follows",
            AxisModel::Held(_) => "held",
            AxisModel::Floating => "float",
            AxisModel::Driven(_) => "hard-over",
        }
    }

    /// The angle the model holds or drives to, rad (`NaN` for `Follows`).
    pub fn value_rad(&self) -> f64 {
        match *self {
            AxisModel::Follows => f64::NAN,
            AxisModel::Held(v) | AxisModel::Driven(v) => v,
            AxisModel::Floating => 0.0,
        }
    }
}

/// What the guidance believes about the vehicle when it predicts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictionModel {
    /// Estimated propulsion (nominal thrust times the thrust estimate).
    pub propulsion: Propulsion,
    /// The actuator as the guidance believes it flies (`shared_types::actuator`, the plant's
    /// own model): each axis's behaviour (today `Follows { kc: kc_est }`), the deflection
    /// bounds and the rate limit.
    pub actuator: ActuatorModel,
    /// RK4 sub-steps per segment between consecutive node times.
    pub substeps: usize,
    /// Where the actuator starts. With a finite rate limit and a start other than
    /// [`ActuatorStart::Settled`] the prediction flies the actuator as the plant does, moving
    /// toward the commanded deflection at most the rate limit.
    pub start: ActuatorStart,
}

impl PredictionModel {
    /// The control actually flown for a commanded control: the axis behaviour (effectiveness),
    /// then the actuator's position bounds (as the plant does).
    #[inline]
    pub fn effective(&self, u: &Control) -> Control {
        self.actuator.settled(u)
    }

    /// `d(effective)/du` per axis: `kc` inside the bounds, zero where the actuator is held at
    /// a bound or the axis does not follow its command.
    #[inline]
    pub fn effective_gain(&self, u: &Control) -> [f64; 2] {
        self.actuator.settled_gain(u)
    }

    /// `from` moved toward `to` by at most the rate limit over `dt_s`.
    #[inline]
    fn rate_limited(&self, from: &Control, to: &Control, dt_s: f64) -> Control {
        let l = &self.actuator.limits;
        Control::new(
            l.rate_step(from[0], to[0], dt_s),
            l.rate_step(from[1], to[1], dt_s),
        )
    }

    /// A model with no actuator bounds.
    pub fn unbounded(propulsion: Propulsion, kc: [f64; 2], substeps: usize) -> PredictionModel {
        PredictionModel {
            propulsion,
            actuator: ActuatorModel::following(ActuatorLimits::unbounded(), kc),
            substeps,
            start: ActuatorStart::Settled,
        }
    }
}

/// The predicted trajectory at the LG node times and at the cut-off.
///
/// It also caches the Lagrange basis at every RK4 stage time of the horizon: the stage times
/// are fixed fractions of the normalised horizon, so the control at a stage is a dot product
/// with the node values instead of a barycentric evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// State at each LG node time.
    pub x: Vec<State>,
    /// Commanded control at each node (the profile's node values).
    pub u: Vec<Control>,
    /// State derivative at each node.
    pub f: Vec<State>,
    /// State at the cut-off `tf`.
    pub xf: State,
    /// Lagrange basis at the stage points, `(points) x N`, for `basis_key = (N, substeps)`.
    basis: Vec<f64>,
    basis_key: (usize, usize),
}

impl Prediction {
    /// An empty prediction sized for `n` nodes (reused across cycles: no allocation per cycle).
    pub fn with_nodes(n: usize) -> Prediction {
        Prediction {
            x: vec![State::zeros(); n],
            u: vec![Control::zeros(); n],
            f: vec![State::zeros(); n],
            xf: State::zeros(),
            basis: Vec::new(),
            basis_key: (0, 0),
        }
    }

    /// Fills the basis cache for `grid` and `substeps` if it is not already.
    fn ensure_basis(&mut self, grid: &LgGrid, substeps: usize) {
        let n = grid.n;
        if self.basis_key == (n, substeps) {
            return;
        }
        let per_segment = 2 * substeps;
        let points = (n + 1) * per_segment + 1;
        self.basis = vec![0.0; points * n];
        let mut tau_prev = -1.0;
        let mut idx = 0;
        for k in 0..=n {
            let tau_next = if k < n { grid.tau[k] } else { 1.0 };
            let dtau = (tau_next - tau_prev) / substeps as f64;
            for s in 0..substeps {
                for half in 0..2 {
                    let tau = tau_prev + (s as f64 + 0.5 * half as f64) * dtau;
                    grid.lagrange_weights_at(tau, &mut self.basis[idx * n..(idx + 1) * n]);
                    idx += 1;
                }
            }
            tau_prev = tau_next;
        }
        grid.lagrange_weights_at(1.0, &mut self.basis[idx * n..(idx + 1) * n]);
        self.basis_key = (n, substeps);
    }
}

/// The control at stage point `idx` of the cached basis.
#[inline]
fn stage_control(basis: &[f64], idx: usize, u: &[[f64; 2]]) -> Control {
    let n = u.len();
    let w = &basis[idx * n..(idx + 1) * n];
    let (mut a, mut b) = (0.0, 0.0);
    for (wk, uk) in w.iter().zip(u) {
        a += wk * uk[0];
        b += wk * uk[1];
    }
    Control::new(a, b)
}

/// Integrates from `x0` at `profile.t0_s` to `profile.tf_s`, writing into `out`.
pub fn predict(
    grid: &LgGrid,
    model: &PredictionModel,
    x0: &State,
    profile: &ControlProfile,
    out: &mut Prediction,
) -> Result<(), GuidanceError> {
    let (t0, tf) = (profile.t0_s, profile.tf_s);
    if !(t0.is_finite() && tf.is_finite() && tf > t0) {
        return Err(GuidanceError::BadHorizon { t0_s: t0, tf_s: tf });
    }
    if !all_finite(x0) {
        return Err(GuidanceError::NonFinite {
            what: "initial state",
        });
    }
    let n = grid.n;
    if out.x.len() != n {
        *out = Prediction::with_nodes(n);
    }
    if profile.u.len() != n {
        return Err(GuidanceError::BadHorizon { t0_s: t0, tf_s: tf });
    }
    let h = 0.5 * (tf - t0);
    let substeps = model.substeps.max(1);
    out.ensure_basis(grid, substeps);
    let f = |x: &State, u: &Control| derivative(x, &model.effective(u), &model.propulsion);
    // The plant's actuator lags a command that moves faster than its rate limit; the last
    // seconds of a flight, where the profile's end steepens, are where that matters. The
    // flown angles are then a state of the prediction: at the stage points of each RK4 step
    // they move toward the effective command at most the rate limit allows.
    let mut flown = match model.start {
        ActuatorStart::Settled => None,
        ActuatorStart::At(u) => Some(u),
        ActuatorStart::FollowingProfile => {
            Some(model.effective(&stage_control(&out.basis, 0, &profile.u)))
        }
    }
    .filter(|_| model.actuator.limits.rate_max_rps.is_finite());
    let g = |x: &State, uf: &Control| derivative(x, uf, &model.propulsion);
    let mut x = *x0;
    let mut tau_prev = -1.0;
    let mut idx = 0;
    for k in 0..=n {
        let tau_next = if k < n { grid.tau[k] } else { 1.0 };
        let dt = (tau_next - tau_prev) * h / substeps as f64;
        for _ in 0..substeps {
            // RK4 with the controls at the step's start, middle and end from the cache.
            let u0 = stage_control(&out.basis, idx, &profile.u);
            let um = stage_control(&out.basis, idx + 1, &profile.u);
            let u1 = stage_control(&out.basis, idx + 2, &profile.u);
            let (k1, k2, k3, k4);
            if let Some(a0) = flown {
                let am = model.rate_limited(&a0, &model.effective(&um), 0.5 * dt);
                let a1 = model.rate_limited(&am, &model.effective(&u1), 0.5 * dt);
                k1 = g(&x, &a0);
                k2 = g(&(x + k1 * (0.5 * dt)), &am);
                k3 = g(&(x + k2 * (0.5 * dt)), &am);
                k4 = g(&(x + k3 * dt), &a1);
                flown = Some(a1);
            } else {
                k1 = f(&x, &u0);
                k2 = f(&(x + k1 * (0.5 * dt)), &um);
                k3 = f(&(x + k2 * (0.5 * dt)), &um);
                k4 = f(&(x + k3 * dt), &u1);
            }
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0);
            idx += 2;
        }
        if k < n {
            let u = Control::new(profile.u[k][0], profile.u[k][1]);
            out.x[k] = x;
            out.u[k] = u;
            out.f[k] = f(&x, &u);
        }
        tau_prev = tau_next;
    }
    if !all_finite(&x) {
        return Err(GuidanceError::NonFinite {
            what: "predicted state",
        });
    }
    out.xf = x;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::rk4::rk4_step;
    use shared_types::vehicle::Vehicle;

    fn x0() -> State {
        shared_types::scenario::NOMINAL_INITIAL.to_state()
    }

    fn run(model: &PredictionModel, profile: &ControlProfile) -> State {
        let grid = LgGrid::new(profile.u.len()).unwrap();
        let mut out = Prediction::with_nodes(grid.n);
        predict(&grid, model, &x0(), profile, &mut out).unwrap();
        out.xf
    }

    fn model(rate_max_rps: f64, flown_start: Option<Control>) -> PredictionModel {
        let mut m = PredictionModel::unbounded(Vehicle::default().nominal(), [1.0, 1.0], 64);
        m.actuator.limits.rate_max_rps = rate_max_rps;
        m.start = flown_start.map_or(ActuatorStart::Settled, ActuatorStart::At);
        m
    }

    /// Without a finite rate limit the flown-angle state is not used at all: bit-identical.
    #[test]
    fn an_infinite_rate_limit_changes_nothing() {
        let p = ControlProfile::constant(10, 0.0, 46.0, [0.3, -0.05]);
        let free = run(&model(f64::INFINITY, None), &p);
        let with_start = run(&model(f64::INFINITY, Some(Control::new(0.0, 0.0))), &p);
        assert_eq!(free, with_start);
    }

    /// A command the actuator can follow (it starts there, the profile is constant) flies
    /// as if there were no limit.
    #[test]
    fn a_followable_command_flies_as_without_the_limit() {
        let p = ControlProfile::constant(10, 0.0, 46.0, [0.3, -0.05]);
        let free = run(&model(f64::INFINITY, None), &p);
        let limited = run(&model(0.35, Some(Control::new(0.3, -0.05))), &p);
        for i in 0..7 {
            let rel = (limited[i] - free[i]).abs() / free[i].abs().max(1e-3);
            assert!(rel < 1e-12, "state {i}: {} vs {}", limited[i], free[i]);
        }
    }

    /// A step command from rest: the flown angle ramps at the rate limit. Checked against an
    /// independent fine RK4 integration of the same ramp, u(t) = min(rate t, u_cmd); and the
    /// ramp must matter (the unlimited prediction is far off).
    #[test]
    fn a_step_command_ramps_at_the_rate_limit() {
        let (u_cmd, rate, tf) = (0.3_f64, 20.0_f64.to_radians(), 46.0);
        let p = ControlProfile::constant(10, 0.0, tf, [u_cmd, 0.0]);
        let m = model(rate, Some(Control::new(0.0, 0.0)));
        let limited = run(&m, &p);
        let free = run(&model(f64::INFINITY, None), &p);
        let steps = 46_000;
        let dt = tf / steps as f64;
        let mut x = x0();
        for i in 0..steps {
            let t = i as f64 * dt;
            x = rk4_step(
                |s: f64, x: &State| {
                    let u = Control::new((rate * s).min(u_cmd), 0.0);
                    derivative(x, &u, &m.propulsion)
                },
                t,
                &x,
                dt,
            );
        }
        let (dh, dh_free) = ((limited[0] - x[0]).abs(), (free[0] - x[0]).abs());
        let (dv, dv_free) = ((limited[3] - x[3]).abs(), (free[3] - x[3]).abs());
        assert!(
            dh < 2.0 && dv < 0.02,
            "limited vs fine: dh {dh} m, dV {dv} m/s"
        );
        assert!(
            dh_free > 20.0 * dh,
            "the ramp must matter: {dh_free} vs {dh}"
        );
        assert!(
            dv_free > 5.0 * dv,
            "the ramp must matter: {dv_free} vs {dv}"
        );
    }

    /// An axis that does not follow (held, floating, driven) flies its model whatever it is
    /// commanded, and its gain is 0; the other axis is unchanged.
    #[test]
    fn a_faulty_axis_ignores_its_command() {
        let start = Some(Control::new(0.3, -0.05));
        for axis in [
            AxisModel::Held(0.3),
            AxisModel::Floating,
            AxisModel::Driven(1.0),
        ] {
            let mut m = model(0.35, start);
            m.actuator.axes = [axis.behaviour(1.0), AxisModel::Follows.behaviour(1.0)];
            m.actuator.limits.u_min = [-1.0; 2];
            m.actuator.limits.u_max = [1.0; 2];
            let a = run(&m, &ControlProfile::constant(10, 0.0, 46.0, [0.3, -0.05]));
            let b = run(&m, &ControlProfile::constant(10, 0.0, 46.0, [-0.5, -0.05]));
            assert_eq!(a, b, "{axis:?}");
            assert_eq!(m.effective_gain(&Control::new(0.1, 0.1)), [0.0, 1.0]);
            let c = run(&m, &ControlProfile::constant(10, 0.0, 46.0, [0.3, 0.05]));
            assert_ne!(a, c, "beta still steers");
        }
        let mut held = model(0.35, start);
        held.actuator.axes[0] = AxisModel::Held(0.3).behaviour(1.0);
        let mut float = held;
        float.actuator.axes[0] = AxisModel::Floating.behaviour(1.0);
        let p = ControlProfile::constant(10, 0.0, 46.0, [0.3, -0.05]);
        assert_ne!(run(&held, &p), run(&float, &p));
        // Held at the commanded angle it started at: as if it followed.
        assert_eq!(run(&held, &p), run(&model(0.35, start), &p));
    }
}
