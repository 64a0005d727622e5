//! Evaluation of a control profile given by node times and node values: the Lagrange
//! polynomial through them, in barycentric form. The plant uses this on every command it
//! receives, so it needs no knowledge of how the guidance chose the nodes.

use crate::messages::{GuidanceCommand, MAX_NODES};
use crate::state::Control;

/// A profile ready to evaluate: the nodes, values and barycentric weights of one command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeProfile {
    n: usize,
    t: [f64; MAX_NODES],
    u: [[f64; 2]; MAX_NODES],
    w: [f64; MAX_NODES],
    /// Commanded engine cut-off, s.
    pub tf_s: f64,
}

impl NodeProfile {
    /// Builds the profile of a command (which must have passed `is_valid`). Node times are
    /// normalised to the horizon before the weights are formed, so the weights stay finite
    /// for any horizon length.
    pub fn from_command(cmd: &GuidanceCommand) -> NodeProfile {
        let n = (cmd.n_nodes as usize).min(MAX_NODES);
        let mut p = NodeProfile {
            n,
            t: [0.0; MAX_NODES],
            u: [[0.0; 2]; MAX_NODES],
            w: [0.0; MAX_NODES],
            tf_s: cmd.tf_s,
        };
        p.t[..n].copy_from_slice(&cmd.node_t_s[..n]);
        p.u[..n].copy_from_slice(&cmd.node_u[..n]);
        let span = (cmd.tf_s - cmd.t0_s).max(f64::MIN_POSITIVE);
        for j in 0..n {
            let mut prod = 1.0;
            for k in 0..n {
                if k != j {
                    prod *= 2.0 * (p.t[j] - p.t[k]) / span;
                }
            }
            p.w[j] = 1.0 / prod;
        }
        p
    }

    /// The control at time `t_s`: the polynomial (second-kind barycentric formula, which is
    /// invariant to the weights' common scale), also just outside the node span.
    pub fn eval(&self, t_s: f64) -> Control {
        let n = self.n;
        if n == 0 {
            return Control::zeros();
        }
        let mut num = [0.0; 2];
        let mut den = 0.0;
        for j in 0..n {
            let d = t_s - self.t[j];
            if d == 0.0 {
                return Control::new(self.u[j][0], self.u[j][1]);
            }
            let c = self.w[j] / d;
            num[0] += c * self.u[j][0];
            num[1] += c * self.u[j][1];
            den += c;
        }
        Control::new(num[0] / den, num[1] / den)
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.n
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_polynomial_through_the_nodes_and_near_them() {
        let mut cmd = GuidanceCommand::zeroed();
        cmd.n_nodes = 6;
        cmd.t0_s = 10.0;
        cmd.tf_s = 40.0;
        let poly = |t: f64| 0.1 - 0.02 * t + 1e-3 * t * t - 2e-5 * t.powi(3);
        for k in 0..6 {
            let t = 12.0 + 5.0 * k as f64 + 0.3 * (k as f64).sin();
            cmd.node_t_s[k] = t;
            cmd.node_u[k] = [poly(t), -poly(t)];
        }
        let p = NodeProfile::from_command(&cmd);
        for i in 0..=300 {
            let t = 10.0 + 0.1 * i as f64;
            let u = p.eval(t);
            assert!(
                (u[0] - poly(t)).abs() < 1e-12,
                "t {t}: {} vs {}",
                u[0],
                poly(t)
            );
            assert!((u[1] + poly(t)).abs() < 1e-12);
        }
        assert_eq!(p.eval(cmd.node_t_s[3])[0], cmd.node_u[3][0]);
    }
}
