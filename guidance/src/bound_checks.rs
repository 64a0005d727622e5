//! Where the linear mode's secondary step is kept inside what the actuator can fly.
//!
//! The linear correction (the paper's linear system) has no inequality constraints. Its
//! secondary step (the longitude, pursued in the primary conditions' null space) is refused
//! when it would take a command value further past an actuator limit than the primary step
//! does, and [`crate::pmpc`] pins such values (an equality on the step: an active-set step,
//! not the QP's optimum). The values are checked at the nodes, the two horizon ends and the
//! midpoints between adjacent nodes, where the interpolating polynomial overshoots a bound
//! that the nodes keep: the plant then saturates between the nodes, which the node-based
//! linearisation does not see, and the nonlinear check refuses the step.
//!
//! Measured and left out (cosim table, linear kT 1.10/1.15 and (kc, kT) = (1.25, 1.10)):
//! midpoints between the end nodes and the horizon ends (the extrapolated stretch) made the
//! longitude miss 40x worse; checks of the command's change against the rate limit changed
//! nothing on the paper's cases (the secondary step now pins the rate too, for a thrust
//! change during the burn: `Pmpc::pin_rates`).

use crate::gauss::LgGrid;

/// What the command may do, per axis (alpha, beta), rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    /// Lowest command.
    pub u_min: [f64; 2],
    /// Highest command.
    pub u_max: [f64; 2],
    /// How far inside a limit a pinned value sits, rad.
    pub margin: f64,
}

impl CommandLimits {
    /// Where a pin puts a value of axis `c` that would cross below / above: `margin` inside
    /// (the middle if the margin is wider than the range).
    pub fn pin_range(&self, c: usize) -> (f64, f64) {
        let (lo, hi) = (self.u_min[c], self.u_max[c]);
        let m = self.margin.min(0.5 * (hi - lo)).max(0.0);
        (lo + m, hi - m)
    }
}

/// The check points of a grid and their Lagrange weights, computed once.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundChecks {
    n: usize,
    /// Check points in increasing `tau`.
    taus: Vec<f64>,
    /// Lagrange weights, `n` per point, row-major.
    w: Vec<f64>,
}

impl BoundChecks {
    /// The check points of `grid`: `tau = -1`, its nodes with the midpoints between adjacent
    /// ones, and `tau = +1`.
    pub fn new(grid: &LgGrid) -> BoundChecks {
        let n = grid.n;
        let mut taus = Vec::with_capacity(2 * n + 1);
        taus.push(-1.0);
        for (i, &t) in grid.tau.iter().enumerate() {
            if i > 0 {
                taus.push(0.5 * (grid.tau[i - 1] + t));
            }
            taus.push(t);
        }
        taus.push(1.0);
        let mut w = vec![0.0; taus.len() * n];
        for (p, &tau) in taus.iter().enumerate() {
            grid.lagrange_weights_at(tau, &mut w[p * n..(p + 1) * n]);
        }
        BoundChecks { n, taus, w }
    }

    /// Number of check points.
    pub fn len(&self) -> usize {
        self.taus.len()
    }

    /// Whether there are none (never: a grid has at least two nodes).
    pub fn is_empty(&self) -> bool {
        self.taus.is_empty()
    }

    /// The Lagrange weights of check point `q`: the command there is `sum_k w_k U_k`.
    pub fn weights(&self, q: usize) -> &[f64] {
        &self.w[q * self.n..(q + 1) * self.n]
    }
}

/// How far `v` lies beyond `[lo, hi]` (0 inside).
pub fn excess(v: f64, lo: f64, hi: f64) -> f64 {
    (v - hi).max(lo - v).max(0.0)
}

/// Whether the candidate node values `cand` (the full step at `scale`) take the command at
/// any check point further past its limits than the primary step at the same scale,
/// `profile + scale z_primary` (`z_primary` interleaved `[alpha_1, beta_1, ...]`), does.
pub fn secondary_crosses(
    checks: &BoundChecks,
    limits: &CommandLimits,
    profile: &[[f64; 2]],
    z_primary: &[f64],
    scale: f64,
    cand: &[[f64; 2]],
) -> bool {
    // Below the solver's round-off.
    const SLACK_RAD: f64 = 1e-12;
    for q in 0..checks.len() {
        let w = checks.weights(q);
        for c in 0..2 {
            let (mut got, mut reference) = (0.0, 0.0);
            for (k, &a) in w.iter().enumerate() {
                got += a * cand[k][c];
                reference += a * (profile[k][c] + scale * z_primary[2 * k + c]);
            }
            let (lo, hi) = (limits.u_min[c], limits.u_max[c]);
            if excess(got, lo, hi) > excess(reference, lo, hi) + SLACK_RAD {
                return true;
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> CommandLimits {
        CommandLimits {
            u_min: [-1.0, -0.3],
            u_max: [1.0, 0.3],
            margin: 0.01,
        }
    }

    #[test]
    fn check_points_are_sorted_and_hold_the_ends_nodes_and_midpoints() {
        let g = LgGrid::new(6).unwrap();
        let c = BoundChecks::new(&g);
        assert_eq!(c.len(), 2 + 6 + 5);
        assert!(c.taus.windows(2).all(|p| p[0] < p[1]));
        assert_eq!(c.taus[0], -1.0);
        assert_eq!(*c.taus.last().unwrap(), 1.0);
        for &t in &g.tau {
            assert!(c.taus.contains(&t));
        }
        assert_eq!(c.taus[2], 0.5 * (g.tau[0] + g.tau[1]));
    }

    #[test]
    fn check_weights_evaluate_the_interpolating_polynomial() {
        let g = LgGrid::new(7).unwrap();
        let c = BoundChecks::new(&g);
        // Degree 3 < N = 7: interpolated exactly, also at the extrapolated ends.
        let u: Vec<[f64; 2]> = g.tau.iter().map(|&t| [t * t * t - 0.2, 0.1 * t]).collect();
        for q in 0..c.len() {
            let v: f64 = c.weights(q).iter().zip(&u).map(|(a, u)| a * u[0]).sum();
            let t = c.taus[q];
            assert!((v - (t * t * t - 0.2)).abs() < 1e-12, "tau {t}: {v}");
        }
    }

    #[test]
    fn pins_sit_inside_by_the_margin_or_at_the_middle() {
        let l = limits();
        assert_eq!(l.pin_range(0), (-0.99, 0.99));
        let wide = CommandLimits { margin: 5.0, ..l };
        assert_eq!(wide.pin_range(1), (0.0, 0.0));
    }

    #[test]
    fn a_step_that_pushes_past_a_bound_is_refused_and_one_that_does_not_passes() {
        let g = LgGrid::new(5).unwrap();
        let c = BoundChecks::new(&g);
        let lim = limits();
        let profile = vec![[0.9, 0.0]; 5];
        let z_primary = vec![0.0; 10];
        // +0.2 on alpha everywhere: 1.1 > 1.0.
        let up = vec![[1.1, 0.0]; 5];
        assert!(secondary_crosses(&c, &lim, &profile, &z_primary, 1.0, &up));
        let down = vec![[0.7, 0.0]; 5];
        assert!(!secondary_crosses(
            &c, &lim, &profile, &z_primary, 1.0, &down
        ));
        // Beyond already with the primary step: not further beyond passes, further is refused.
        let zp: Vec<f64> = (0..10)
            .map(|j| if j % 2 == 0 { 0.3 } else { 0.0 })
            .collect();
        let same = vec![[1.2, 0.0]; 5];
        assert!(!secondary_crosses(&c, &lim, &profile, &zp, 1.0, &same));
        let worse = vec![[1.25, 0.0]; 5];
        assert!(secondary_crosses(&c, &lim, &profile, &zp, 1.0, &worse));
        // Between the nodes: inside at every node, beyond at a midpoint.
        let mut wiggle = profile.clone();
        for (k, u) in wiggle.iter_mut().enumerate() {
            u[0] = if k % 2 == 0 { 0.999 } else { 0.6 };
        }
        let beyond = (0..c.len())
            .filter(|&q| {
                c.weights(q)
                    .iter()
                    .zip(&wiggle)
                    .map(|(a, u)| a * u[0])
                    .sum::<f64>()
                    > 1.0
            })
            .count();
        assert!(beyond > 0, "the wiggle should overshoot between nodes");
        assert!(secondary_crosses(
            &c, &lim, &profile, &z_primary, 1.0, &wiggle
        ));
    }
}
