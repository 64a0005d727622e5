//! Linear-tangent steering (UPFG's turning-rate block): the thrust direction
//! `iF(t) = unit(lambda + lambda_dot (t - t_lambda))`, its parameters from the velocity and
//! position still to be gained, and the thrust integrals it flies.

use nalgebra::Vector3;
use shared_types::state::Control;

use super::integrals::ThrustIntegrals;

/// A linear-tangent steering law in inertial axes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steering {
    /// The thrust direction at `t_lambda_s` (a unit vector, along the velocity to be gained).
    pub lambda: Vector3<f64>,
    /// Its rate, perpendicular to `lambda`, 1/s.
    pub lambda_dot: Vector3<f64>,
    /// When `lambda` applies: now + `J / L`, s.
    pub t_lambda_s: f64,
}

impl Steering {
    /// The commanded thrust direction at time `t_s` (a unit vector).
    pub fn direction(&self, t_s: f64) -> Vector3<f64> {
        (self.lambda + self.lambda_dot * (t_s - self.t_lambda_s)).normalize()
    }
}

/// What the turning-rate block gives: the law, and the thrust part of the cut-off state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Turning {
    /// The steering law.
    pub steering: Steering,
    /// The velocity the law's thrust adds, m/s.
    pub vthrust: Vector3<f64>,
    /// The position it adds, m.
    pub rthrust: Vector3<f64>,
    /// `rgo - rthrust`: what the small-angle integrals leave of the position to gain, m.
    pub rbias: Vector3<f64>,
    /// `vgo - vthrust`, m/s.
    pub vbias: Vector3<f64>,
}

/// UPFG's turning-rate block at time `t_s`: from the velocity to be gained `vgo` and the
/// position still to gain `rgo` (already completed out of plane, block 5), with the burn's
/// thrust integrals `k`:
///
/// `lambda = vgo / |vgo|`, `lambda_dot = (rgo - S lambda) / (Q - S J / L)`,
/// `iF = unit(lambda - lambda_dot J / L)`, `phi = acos(iF . lambda)`, `phi_dot = -phi L / J`,
/// `vthrust = (L - L phi²/2 - J phi phi_dot - H phi_dot²/2) lambda - (L phi + J phi_dot) u`,
/// `rthrust = (S - S phi²/2 - Q phi phi_dot - P phi_dot²/2) lambda - (S phi + Q phi_dot) u`,
/// with `u` the unit vector along `lambda_dot`.
///
/// `None` when `vgo` is zero or the burn's integrals leave the law undefined.
pub fn turning(
    t_s: f64,
    vgo: &Vector3<f64>,
    rgo: &Vector3<f64>,
    k: &ThrustIntegrals,
) -> Option<Turning> {
    let lambda = vgo.try_normalize(0.0)?;
    let denom = k.q - k.s * k.j / k.l;
    if !(denom.is_finite() && denom != 0.0) {
        return None;
    }
    let lambda_dot = (rgo - lambda * k.s) / denom;
    let t_lambda = k.j / k.l;
    let i_f = (lambda - lambda_dot * t_lambda).try_normalize(0.0)?;
    let phi = i_f.dot(&lambda).clamp(-1.0, 1.0).acos();
    let phi_dot = -phi * k.l / k.j;
    // A law without turning has no turning axis; its terms vanish with phi.
    let u = lambda_dot.try_normalize(0.0).unwrap_or_else(Vector3::zeros);
    let vthrust = lambda
        * (k.l - 0.5 * k.l * phi * phi - k.j * phi * phi_dot - 0.5 * k.h * phi_dot * phi_dot)
        - u * (k.l * phi + k.j * phi_dot);
    let rthrust = lambda
        * (k.s - 0.5 * k.s * phi * phi - k.q * phi * phi_dot - 0.5 * k.p * phi_dot * phi_dot)
        - u * (k.s * phi + k.q * phi_dot);
    let out = Turning {
        steering: Steering {
            lambda,
            lambda_dot,
            t_lambda_s: t_s + t_lambda,
        },
        vthrust,
        rthrust,
        rbias: rgo - rthrust,
        vbias: vgo - vthrust,
    };
    [out.vthrust, out.rthrust, out.steering.lambda_dot]
        .iter()
        .all(|w| w.iter().all(|c| c.is_finite()))
        .then_some(out)
}

/// The product's control angles `[alpha, beta]` that point the thrust along the inertial
/// unit vector `dir` at position `r`, velocity `v`: the components of `dir` in the velocity
/// frame `(e_V, e_gamma, e_chi)` of `shared_types::dynamics` (thrust
/// `cos a cos b e_V + sin a cos b e_gamma + sin b e_chi`), with `e_gamma` the radial
/// direction's part normal to the velocity and `e_chi = e_gamma x e_V`.
pub fn control_angles(r: &Vector3<f64>, v: &Vector3<f64>, dir: &Vector3<f64>) -> Control {
    let e_v = v.normalize();
    let up = r.normalize();
    let e_gamma = (up - e_v * up.dot(&e_v)).normalize();
    let e_chi = e_gamma.cross(&e_v);
    Control::new(
        dir.dot(&e_gamma).atan2(dir.dot(&e_v)),
        dir.dot(&e_chi).clamp(-1.0, 1.0).asin(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::dynamics::{thrust_direction_cartesian, to_cartesian};
    use shared_types::scenario::NOMINAL_INITIAL;

    #[test]
    fn control_angles_invert_the_plants_thrust_direction() {
        let mut x = NOMINAL_INITIAL.to_state();
        x[shared_types::state::LAT] = 0.4;
        x[shared_types::state::CHI] = 0.3;
        let (r, v) = to_cartesian(&x);
        for (a, b) in [(0.2, -0.1), (-0.7, 0.3), (1.2, 0.05), (0.0, 0.0)] {
            let dir = thrust_direction_cartesian(&x, &Control::new(a, b));
            let u = control_angles(&r, &v, &dir);
            assert!(
                (u[0] - a).abs() < 1e-12 && (u[1] - b).abs() < 1e-12,
                "{u:?}"
            );
        }
    }

    #[test]
    fn the_law_turns_linearly_in_its_tangent() {
        // Along lambda_dot's axis the tangent of the angle from lambda is linear in time.
        let s = Steering {
            lambda: Vector3::new(1.0, 0.0, 0.0),
            lambda_dot: Vector3::new(0.0, -0.01, 0.0),
            t_lambda_s: 20.0,
        };
        for t in [0.0, 10.0, 33.0] {
            let d = s.direction(t);
            let tan = d.y / d.x;
            assert!((tan + 0.01 * (t - 20.0)).abs() < 1e-12);
            assert!((d.norm() - 1.0).abs() < 1e-15);
        }
    }
}
