//! Prediction (paper step 1, design-math 6.4.1): integrate the nonlinear model from the
//! measured state with the current profile to the cut-off, piecewise through the node times,
//! so that the node states are exact integration states.

use shared_types::dynamics::derivative;
use shared_types::rk4::{all_finite, rk4_step};
use shared_types::state::{Control, State};
use shared_types::vehicle::Propulsion;

use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::profile::ControlProfile;

/// What the guidance believes about the vehicle when it predicts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PredictionModel {
    /// Estimated propulsion (nominal thrust times the thrust estimate).
    pub propulsion: Propulsion,
    /// Estimated control effectiveness per axis: the angles flown are `kc .* u_cmd`.
    pub kc: [f64; 2],
    /// RK4 sub-steps per segment between consecutive node times.
    pub substeps: usize,
    /// Actuator lower bounds, rad: the plant clips the angles it flies to them.
    pub u_min: [f64; 2],
    /// Actuator upper bounds, rad.
    pub u_max: [f64; 2],
}

impl PredictionModel {
    /// The control actually flown for a commanded control: the effectiveness, then the
    /// actuator's position bounds (as the plant does).
    #[inline]
    pub fn effective(&self, u: &Control) -> Control {
        Control::new(
            (self.kc[0] * u[0]).clamp(self.u_min[0], self.u_max[0]),
            (self.kc[1] * u[1]).clamp(self.u_min[1], self.u_max[1]),
        )
    }

    /// `d(effective)/du` per axis: `kc` inside the bounds, zero where the actuator is held at
    /// a bound.
    #[inline]
    pub fn effective_gain(&self, u: &Control) -> [f64; 2] {
        let mut g = [0.0; 2];
        for c in 0..2 {
            let v = self.kc[c] * u[c];
            if v > self.u_min[c] && v < self.u_max[c] {
                g[c] = self.kc[c];
            }
        }
        g
    }

    /// A model with no actuator bounds.
    pub fn unbounded(propulsion: Propulsion, kc: [f64; 2], substeps: usize) -> PredictionModel {
        PredictionModel {
            propulsion,
            kc,
            substeps,
            u_min: [f64::NEG_INFINITY; 2],
            u_max: [f64::INFINITY; 2],
        }
    }
}

/// The predicted trajectory at the LG node times and at the cut-off.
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
}

impl Prediction {
    /// An empty prediction sized for `n` nodes (reused across cycles: no allocation per cycle).
    pub fn with_nodes(n: usize) -> Prediction {
        Prediction {
            x: vec![State::zeros(); n],
            u: vec![Control::zeros(); n],
            f: vec![State::zeros(); n],
            xf: State::zeros(),
        }
    }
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
        return Err(GuidanceError::BadHorizon {
            t0_s: t0,
            tf_s: tf,
        });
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
    let h = 0.5 * (tf - t0);
    let rhs = |t: f64, x: &State| {
        let u = profile.eval(grid, t);
        derivative(x, &model.effective(&u), &model.propulsion)
    };
    let substeps = model.substeps.max(1);
    let mut x = *x0;
    let mut t_prev = t0;
    for k in 0..=n {
        let t_next = if k < n {
            t0 + (grid.tau[k] + 1.0) * h
        } else {
            tf
        };
        let dt = (t_next - t_prev) / substeps as f64;
        for s in 0..substeps {
            // Time from the segment start times the step index: no accumulated float time.
            x = rk4_step(rhs, t_prev + s as f64 * dt, &x, dt);
        }
        if k < n {
            let u = Control::new(profile.u[k][0], profile.u[k][1]);
            out.x[k] = x;
            out.u[k] = u;
            out.f[k] = derivative(&x, &model.effective(&u), &model.propulsion);
        }
        t_prev = t_next;
    }
    if !all_finite(&x) {
        return Err(GuidanceError::NonFinite {
            what: "predicted state",
        });
    }
    out.xf = x;
    Ok(())
}
