//! Linearisation (paper eq. 6-7): `A_k, B_k` at the predicted node states, in scaled variables.

use nalgebra::{SMatrix, SVector};
use shared_types::dynamics::jacobians;
use shared_types::state::{NU, NX};

use crate::predict::{Prediction, PredictionModel};
use crate::scaling::Scaling;

/// The scaled linear model of one horizon: `dxs' = As dxs + Bs du` at each LG node, with the
/// node derivatives `fs` for the free-final-time terms.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    /// Half the horizon length `h = (tf - t0)/2`, s.
    pub h: f64,
    /// Time scale of `dtf`, s.
    pub t_ref_s: f64,
    /// Scaled `A_k = Sx^-1 A Sx`.
    pub a: Vec<SMatrix<f64, NX, NX>>,
    /// Scaled `B_k = Sx^-1 B diag(d effective / du)` (with respect to the commanded
    /// angles, rad; zero on an axis held at an actuator bound).
    pub b: Vec<SMatrix<f64, NX, NU>>,
    /// Scaled state derivatives `Sx^-1 f_k`.
    pub f: Vec<SVector<f64, NX>>,
}

impl LinearModel {
    /// An empty model sized for `n` nodes.
    pub fn with_nodes(n: usize) -> LinearModel {
        LinearModel {
            h: 0.0,
            t_ref_s: 1.0,
            a: vec![SMatrix::zeros(); n],
            b: vec![SMatrix::zeros(); n],
            f: vec![SVector::zeros(); n],
        }
    }

    /// Number of nodes.
    pub fn n(&self) -> usize {
        self.a.len()
    }
}

/// Fills `out` with the scaled Jacobians at the predicted nodes of a horizon of length `2h`.
pub fn linearize(
    model: &PredictionModel,
    pred: &Prediction,
    scaling: &Scaling,
    h: f64,
    out: &mut LinearModel,
) {
    let n = pred.x.len();
    if out.n() != n {
        *out = LinearModel::with_nodes(n);
    }
    out.h = h;
    out.t_ref_s = scaling.t_ref_s;
    let s = &scaling.sx;
    for k in 0..n {
        let u_eff = model.effective(&pred.u[k]);
        let gain = model.effective_gain(&pred.u[k]);
        let (a, b) = jacobians(&pred.x[k], &u_eff, &model.propulsion);
        for i in 0..NX {
            for j in 0..NX {
                out.a[k][(i, j)] = a[(i, j)] * s[j] / s[i];
            }
            for c in 0..NU {
                out.b[k][(i, c)] = b[(i, c)] * gain[c] / s[i];
            }
            out.f[k][i] = pred.f[k][i] / s[i];
        }
    }
}
