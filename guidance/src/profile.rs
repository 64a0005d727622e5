//! The control profile: node values of a Lagrange polynomial on the LG nodes of a horizon.

use shared_types::state::Control;

use crate::gauss::LgGrid;

/// A control profile `u(t)`: the degree N-1 polynomial through `u[k]` at the LG node times of
/// the horizon `[t0_s, tf_s]`. The control lives on normalised time, so changing `tf_s` at
/// fixed node values stretches `u(t)`.
#[derive(Debug, PartialEq)]
pub struct ControlProfile {
    /// Horizon start, s.
    pub t0_s: f64,
    /// Horizon end = commanded engine cut-off, s.
    pub tf_s: f64,
    /// Node values `[alpha, beta]`, rad, one per LG node.
    pub u: Vec<[f64; 2]>,
}

impl Clone for ControlProfile {
    fn clone(&self) -> Self {
        ControlProfile {
            t0_s: self.t0_s,
            tf_s: self.tf_s,
            u: self.u.clone(),
        }
    }

    /// Reuses `self.u`'s buffer (the guidance cycle copies profiles without allocating).
    fn clone_from(&mut self, src: &Self) {
        self.t0_s = src.t0_s;
        self.tf_s = src.tf_s;
        self.u.clone_from(&src.u);
    }
}

impl ControlProfile {
    /// A constant profile.
    pub fn constant(n: usize, t0_s: f64, tf_s: f64, u: [f64; 2]) -> ControlProfile {
        ControlProfile {
            t0_s,
            tf_s,
            u: vec![u; n],
        }
    }

    /// The control at time `t_s` (extrapolated by the polynomial outside the horizon).
    #[inline]
    pub fn eval(&self, grid: &LgGrid, t_s: f64) -> Control {
        let tau = LgGrid::tau_of(t_s, self.t0_s, self.tf_s);
        let u = grid.eval_control(tau, &self.u);
        Control::new(u[0], u[1])
    }

    /// The same function of time re-sampled at the LG nodes of `[t0_s, tf_s]` (the horizon
    /// moves forward between cycles; the polynomial it flies must not change).
    pub fn remapped(&self, grid: &LgGrid, t0_s: f64, tf_s: f64) -> ControlProfile {
        let u = grid
            .tau
            .iter()
            .map(|&tau| {
                let t = t0_s + (tau + 1.0) * 0.5 * (tf_s - t0_s);
                let v = self.eval(grid, t);
                [v[0], v[1]]
            })
            .collect();
        ControlProfile { t0_s, tf_s, u }
    }

    /// [`ControlProfile::remapped`] into `out` (same node count) without allocating.
    pub fn remap_into(&self, grid: &LgGrid, t0_s: f64, tf_s: f64, out: &mut ControlProfile) {
        out.u.resize(grid.n, [0.0; 2]);
        for (k, &tau) in grid.tau.iter().enumerate() {
            let t = t0_s + (tau + 1.0) * 0.5 * (tf_s - t0_s);
            let v = self.eval(grid, t);
            out.u[k] = [v[0], v[1]];
        }
        out.t0_s = t0_s;
        out.tf_s = tf_s;
    }

    /// The node times, s.
    pub fn node_times(&self, grid: &LgGrid) -> Vec<f64> {
        let mut t = vec![0.0; grid.n];
        grid.node_times(self.t0_s, self.tf_s, &mut t);
        t
    }

    /// True when every value is finite and the horizon is not empty.
    pub fn is_valid(&self) -> bool {
        self.t0_s.is_finite()
            && self.tf_s.is_finite()
            && self.tf_s > self.t0_s
            && self.u.iter().all(|v| v[0].is_finite() && v[1].is_finite())
    }
}
