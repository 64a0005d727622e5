//! The steering law as the product's command: the control angles at the LG node times of
//! the burn, read off the burn flown with the law, and where that burn ends.
//!
//! The plant flies `[alpha, beta]` relative to the vehicle's velocity frame, which turns
//! during the burn, while linear-tangent steering is an inertial direction. So the burn is
//! flown here (inertial Cartesian, central gravity, the estimated thrust, RK4 through the
//! node times) and the angles are taken from the flown velocity frame at each node.

use nalgebra::Vector3;
use shared_types::dynamics::from_cartesian;
use shared_types::rk4::rk4_step;
use shared_types::state::State;
use shared_types::vehicle::Propulsion;

use super::gravity::Gravity;
use super::steering::{Steering, control_angles};
use crate::gauss::LgGrid;
use crate::profile::ControlProfile;

/// RK4 sub-steps per interval between node times.
const SUBSTEPS: usize = 4;

/// Samples `steering` at the LG node times of `[t0_s, tf_s]` into `out` (same node count as
/// `grid`) flying the burn from the Cartesian position `r`, velocity `v` and mass `m_kg` at
/// `t0_s` with propulsion `p`; returns the state at `tf_s` (spherical, as the plant's).
#[allow(clippy::too_many_arguments)]
pub fn sample(
    grid: &LgGrid,
    steering: &Steering,
    p: &Propulsion,
    gravity: &Gravity,
    (t0_s, tf_s): (f64, f64),
    (r, v, m_kg): (&Vector3<f64>, &Vector3<f64>, f64),
    out: &mut ControlProfile,
) -> State {
    let f = |t: f64, x: &State| {
        let rr = Vector3::new(x[0], x[1], x[2]);
        let a = gravity.at(&rr) + steering.direction(t) * (p.thrust_n / x[6]);
        State::from([x[3], x[4], x[5], a.x, a.y, a.z, -p.mdot_kgps])
    };
    let mut x = State::from([r.x, r.y, r.z, v.x, v.y, v.z, m_kg]);
    let mut t = t0_s;
    out.u.resize(grid.n, [0.0; 2]);
    out.t0_s = t0_s;
    out.tf_s = tf_s;
    let half = 0.5 * (tf_s - t0_s);
    let ends = grid.tau.iter().map(|&tau| t0_s + (tau + 1.0) * half);
    for (k, t_next) in ends.map(Some).chain(std::iter::once(None)).enumerate() {
        let t_end = t_next.unwrap_or(tf_s);
        let h = (t_end - t) / SUBSTEPS as f64;
        for _ in 0..SUBSTEPS {
            x = rk4_step(f, t, &x, h);
            t += h;
        }
        t = t_end;
        if t_next.is_some() {
            let (rr, vv) = (
                Vector3::new(x[0], x[1], x[2]),
                Vector3::new(x[3], x[4], x[5]),
            );
            let u = control_angles(&rr, &vv, &steering.direction(t));
            out.u[k] = [u[0], u[1]];
        }
    }
    from_cartesian(
        &Vector3::new(x[0], x[1], x[2]),
        &Vector3::new(x[3], x[4], x[5]),
        x[6],
    )
}
