//! Gravity over the remaining burn (UPFG block 5): the coasting arc whose end, less its
//! start drifted at constant velocity, is the gravity part of the cut-off state.

use nalgebra::Vector3;
use shared_types::rk4::rk4_step;
use shared_types::state::State;

/// RK4 steps of the coasting arc per second of arc (at least [`MIN_STEPS`]).
const STEPS_PER_S: f64 = 0.5;
/// Fewest RK4 steps of one coasting arc.
const MIN_STEPS: usize = 8;

/// The gravity field PEG predicts with.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gravity {
    /// A point mass of gravitational parameter `mu_m3ps2` at the origin (the mission).
    Central {
        /// Gravitational parameter, m^3/s^2.
        mu_m3ps2: f64,
    },
    /// A uniform field (the flat-earth case of the classic linear-tangent law).
    Uniform {
        /// The acceleration of gravity, m/s^2.
        g_mps2: Vector3<f64>,
    },
}

impl Gravity {
    /// The acceleration of gravity at `r`, m/s^2.
    pub fn at(&self, r: &Vector3<f64>) -> Vector3<f64> {
        match *self {
            Gravity::Central { mu_m3ps2 } => -r * (mu_m3ps2 / r.norm().powi(3)),
            Gravity::Uniform { g_mps2 } => g_mps2,
        }
    }

    /// The state `(r, v)` after coasting `t_s` seconds under gravity alone.
    ///
    /// UPFG calls Goodyear's conic state extrapolation here; this integrates the same conic
    /// with RK4 (2 s steps: at the mission's 46 s the end differs from the exact conic by
    /// under a millimetre, see the test), which is shorter code. The uniform field has the
    /// exact parabola.
    pub fn coast(
        &self,
        r: &Vector3<f64>,
        v: &Vector3<f64>,
        t_s: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        match *self {
            Gravity::Uniform { g_mps2 } => {
                (r + v * t_s + g_mps2 * (0.5 * t_s * t_s), v + g_mps2 * t_s)
            }
            Gravity::Central { .. } => {
                let steps = ((t_s.abs() * STEPS_PER_S).ceil() as usize).max(MIN_STEPS);
                let h = t_s / steps as f64;
                let mut x = State::from([r.x, r.y, r.z, v.x, v.y, v.z, 0.0]);
                let f = |_t: f64, x: &State| {
                    let g = self.at(&Vector3::new(x[0], x[1], x[2]));
                    State::from([x[3], x[4], x[5], g.x, g.y, g.z, 0.0])
                };
                for k in 0..steps {
                    x = rk4_step(f, k as f64 * h, &x, h);
                }
                (
                    Vector3::new(x[0], x[1], x[2]),
                    Vector3::new(x[3], x[4], x[5]),
                )
            }
        }
    }

    /// UPFG block 5's gravity integrals over a burn of `tgo_s` with thrust integrals
    /// `rthrust`, `vthrust`: the coast starts from the state offset by the thrust,
    /// `rc1 = r - rthrust / 10 - vthrust tgo / 30`, `vc1 = v + 1.2 rthrust / tgo -
    /// vthrust / 10`, so that its gravity is sampled near the powered path; then
    /// `vgrav = vc2 - vc1`, `rgrav = rc2 - rc1 - vc1 tgo`.
    pub fn integrals(
        &self,
        r: &Vector3<f64>,
        v: &Vector3<f64>,
        rthrust: &Vector3<f64>,
        vthrust: &Vector3<f64>,
        tgo_s: f64,
    ) -> GravityIntegrals {
        let rc1 = r - rthrust * 0.1 - vthrust * (tgo_s / 30.0);
        let vc1 = v + rthrust * (1.2 / tgo_s) - vthrust * 0.1;
        let (rc2, vc2) = self.coast(&rc1, &vc1, tgo_s);
        GravityIntegrals {
            vgrav: vc2 - vc1,
            rgrav: rc2 - rc1 - vc1 * tgo_s,
        }
    }
}

/// The velocity and position gravity adds over the burn, m/s and m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityIntegrals {
    /// `∫ g dt`, m/s.
    pub vgrav: Vector3<f64>,
    /// `∫∫ g dt dt`, m.
    pub rgrav: Vector3<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::constants::MU_M3PS2;

    #[test]
    fn a_circular_coast_stays_on_its_circle() {
        // The exact conic of a circular orbit: the same radius and speed, turned by n t.
        let g = Gravity::Central { mu_m3ps2: MU_M3PS2 };
        let r0 = 6_500_000.0;
        let v0 = (MU_M3PS2 / r0).sqrt();
        let (r, v) = g.coast(
            &Vector3::new(r0, 0.0, 0.0),
            &Vector3::new(0.0, v0, 0.0),
            46.0,
        );
        let turn = v0 / r0 * 46.0;
        let exact = Vector3::new(r0 * turn.cos(), r0 * turn.sin(), 0.0);
        assert!((r - exact).norm() < 1e-3, "{} m", (r - exact).norm());
        assert!((v.norm() - v0).abs() < 1e-6);
    }

    #[test]
    fn uniform_gravity_integrals_are_the_parabola_for_any_thrust_offset() {
        let g = Gravity::Uniform {
            g_mps2: Vector3::new(0.0, -9.0, 0.0),
        };
        let k = g.integrals(
            &Vector3::new(1.0, 2.0, 3.0),
            &Vector3::new(100.0, 20.0, 0.0),
            &Vector3::new(3000.0, 500.0, 10.0),
            &Vector3::new(900.0, 40.0, 1.0),
            30.0,
        );
        assert!((k.vgrav - Vector3::new(0.0, -270.0, 0.0)).norm() < 1e-9);
        assert!((k.rgrav - Vector3::new(0.0, -4050.0, 0.0)).norm() < 1e-9);
    }
}
