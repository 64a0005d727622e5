//! What one correction solves for, and the terminal miss it corrects.

use super::*;

/// Number of terminal conditions (the six position/velocity components, state order).
pub const NC: usize = 6;

/// What one correction solves for.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectionSpec {
    /// Conditions met exactly (state indices 0..6).
    pub primary: Vec<usize>,
    /// Conditions pursued softly, with weight `secondary_weight` on their scaled misses.
    pub secondary: Vec<usize>,
    /// Weight of the secondary scaled misses.
    pub secondary_weight: f64,
    /// `e` of the cost: 1 = minimum total effort, 0 = minimum correction.
    pub effort_e: f64,
    /// Whether `dtf` is an unknown.
    pub free_tf: bool,
    /// Weight of a 1 s change of the cut-off, per s^2.
    pub dtf_weight: f64,
}

impl CorrectionSpec {
    /// Number of unknowns `2N (+1 with free final time)`.
    pub fn nz(&self, n: usize) -> usize {
        NU * n + usize::from(self.free_tf)
    }

    /// Diagonal of the cost weight `W` and the cost's centre `z0` (`-e U` on the controls).
    pub fn weights(
        &self,
        grid: &LgGrid,
        u: &[[f64; 2]],
        t_ref_s: f64,
    ) -> (DVector<f64>, DVector<f64>) {
        let nz = self.nz(grid.n);
        let mut w = DVector::zeros(nz);
        let mut z0 = DVector::zeros(nz);
        self.weights_into(grid, u, t_ref_s, &mut w, &mut z0);
        (w, z0)
    }

    /// [`CorrectionSpec::weights`] into preallocated vectors (resized only if their length
    /// differs).
    pub fn weights_into(
        &self,
        grid: &LgGrid,
        u: &[[f64; 2]],
        t_ref_s: f64,
        w: &mut DVector<f64>,
        z0: &mut DVector<f64>,
    ) {
        let n = grid.n;
        let nz = self.nz(n);
        if w.len() != nz {
            *w = DVector::zeros(nz);
        }
        if z0.len() != nz {
            *z0 = DVector::zeros(nz);
        }
        for k in 0..n {
            for c in 0..NU {
                w[NU * k + c] = 0.5 * grid.w[k];
                z0[NU * k + c] = -self.effort_e * u[k][c];
            }
        }
        if self.free_tf {
            w[NU * n] = self.dtf_weight * t_ref_s * t_ref_s;
            z0[NU * n] = 0.0;
        }
    }
}

/// `target - predicted` on the six position/velocity components.
pub fn miss(target: &shared_types::state::State, xf: &shared_types::state::State) -> [f64; NC] {
    let mut d = [0.0; NC];
    for (c, v) in d.iter_mut().enumerate() {
        *v = target[c] - xf[c];
    }
    d
}
