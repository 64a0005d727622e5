//! The 3-DOF vacuum equations of motion over a spherical, non-rotating Earth
//! (paper eq. 27, docs/math.md §2) and their analytic Jacobians.

use nalgebra::{SMatrix, Vector3};

use crate::constants::MU_M3PS2;
use crate::state::{CHI, Control, GAMMA, LAT, LON, MASS, NU, NX, R, State, V};
use crate::vehicle::Propulsion;

/// `A = df/dx`, 7 x 7.
pub type StateJacobian = SMatrix<f64, NX, NX>;
/// `B = df/du`, 7 x 2.
pub type ControlJacobian = SMatrix<f64, NX, NU>;

/// What `f` and its Jacobians share at `(x, u)`.
struct Terms {
    /// Radius, m.
    r: f64,
    /// Speed, m/s.
    v: f64,
    /// Mass, kg.
    m: f64,
    /// Gravity `mu / r^2`, m/s^2.
    g: f64,
    /// Thrust acceleration `T / m`, m/s^2.
    a: f64,
    /// The sines of `[alpha, beta, gamma, chi, lat]`.
    sin: [f64; 5],
    /// Their cosines.
    cos: [f64; 5],
}

impl Terms {
    #[inline]
    fn at(x: &State, u: &Control, p: &Propulsion) -> Terms {
        let (r, m) = (x[R], x[MASS]);
        let angles = [u[0], u[1], x[GAMMA], x[CHI], x[LAT]];
        Terms {
            r,
            v: x[V],
            m,
            g: MU_M3PS2 / (r * r),
            a: p.thrust_n / m,
            sin: angles.map(f64::sin),
            cos: angles.map(f64::cos),
        }
    }
}

/// The state derivative `f(x, u)` for the given propulsion.
///
/// The thrust direction is `cos(a)cos(b) e_V + sin(a)cos(b) e_gamma + sin(b) e_chi`.
#[inline]
pub fn derivative(x: &State, u: &Control, p: &Propulsion) -> State {
    let Terms {
        r,
        v,
        g,
        a,
        sin,
        cos,
        ..
    } = Terms::at(x, u, p);
    let ([sa, sb, sg, sc, sl], [ca, cb, cg, cc, cl]) = (sin, cos);
    State::from([
        v * sg,
        v * cg * cc / (r * cl),
        v * cg * sc / r,
        a * ca * cb - g * sg,
        a * sa * cb / v - (g / v - v / r) * cg,
        a * sb / (v * cg) - (v / r) * cg * cc * sl / cl,
        -p.mdot_kgps,
    ])
}

/// The analytic Jacobians `(A, B) = (df/dx, df/du)` at `(x, u)`.
pub fn jacobians(x: &State, u: &Control, p: &Propulsion) -> (StateJacobian, ControlJacobian) {
    let Terms {
        r,
        v,
        m,
        g,
        a,
        sin,
        cos,
    } = Terms::at(x, u, p);
    let ([sa, sb, sg, sc, sl], [ca, cb, cg, cc, cl]) = (sin, cos);
    let tl = sl / cl;
    let mut am = StateJacobian::zeros();
    let mut bm = ControlJacobian::zeros();

    // r' = V sin(gamma)
    am[(R, V)] = sg;
    am[(R, GAMMA)] = v * cg;

    // lon' = V cos(gamma) cos(chi) / (r cos(lat))
    let f_lon = v * cg * cc / (r * cl);
    am[(LON, R)] = -f_lon / r;
    am[(LON, LAT)] = f_lon * tl;
    am[(LON, V)] = cg * cc / (r * cl);
    am[(LON, GAMMA)] = -v * sg * cc / (r * cl);
    am[(LON, CHI)] = -v * cg * sc / (r * cl);

    // lat' = V cos(gamma) sin(chi) / r
    let f_lat = v * cg * sc / r;
    am[(LAT, R)] = -f_lat / r;
    am[(LAT, V)] = cg * sc / r;
    am[(LAT, GAMMA)] = -v * sg * sc / r;
    am[(LAT, CHI)] = v * cg * cc / r;

    // V' = a cos(alpha) cos(beta) - g sin(gamma); dg/dr = -2 g / r
    am[(V, R)] = 2.0 * g / r * sg;
    am[(V, GAMMA)] = -g * cg;
    am[(V, MASS)] = -a / m * ca * cb;
    bm[(V, 0)] = -a * sa * cb;
    bm[(V, 1)] = -a * ca * sb;

    // gamma' = a sin(alpha) cos(beta) / V - (g/V - V/r) cos(gamma)
    am[(GAMMA, R)] = (2.0 * g / (r * v) - v / (r * r)) * cg;
    am[(GAMMA, V)] = -a * sa * cb / (v * v) + (g / (v * v) + 1.0 / r) * cg;
    am[(GAMMA, GAMMA)] = (g / v - v / r) * sg;
    am[(GAMMA, MASS)] = -a / m * sa * cb / v;
    bm[(GAMMA, 0)] = a * ca * cb / v;
    bm[(GAMMA, 1)] = -a * sa * sb / v;

    // chi' = a sin(beta) / (V cos(gamma)) - (V/r) cos(gamma) cos(chi) tan(lat)
    am[(CHI, R)] = v / (r * r) * cg * cc * tl;
    am[(CHI, LAT)] = -(v / r) * cg * cc / (cl * cl);
    am[(CHI, V)] = -a * sb / (v * v * cg) - cg * cc * tl / r;
    am[(CHI, GAMMA)] = a * sb * sg / (v * cg * cg) + (v / r) * sg * cc * tl;
    am[(CHI, CHI)] = (v / r) * cg * sc * tl;
    am[(CHI, MASS)] = -a / m * sb / (v * cg);
    bm[(CHI, 1)] = a * cb / (v * cg);

    (am, bm)
}

/// The sensed (non-gravitational) acceleration in the velocity frame `(e_V, e_gamma, e_chi)`,
/// m/s^2: what an inertial unit resolved in that frame reports.
pub fn sensed_acceleration(x: &State, u: &Control, p: &Propulsion) -> Vector3<f64> {
    let a = p.thrust_n / x[MASS];
    let (sa, ca) = u[0].sin_cos();
    let (sb, cb) = u[1].sin_cos();
    Vector3::new(a * ca * cb, a * sa * cb, a * sb)
}

/// Inertial Cartesian position and velocity of a state (non-rotating Earth-centred frame),
/// for cross-checks against an independent integration.
pub fn to_cartesian(x: &State) -> (Vector3<f64>, Vector3<f64>) {
    let (e_east, e_north, e_up) = local_frame(x);
    let (sg, cg) = x[GAMMA].sin_cos();
    let (sc, cc) = x[CHI].sin_cos();
    let pos = e_up * x[R];
    let vel = (e_east * (cg * cc) + e_north * (cg * sc) + e_up * sg) * x[V];
    (pos, vel)
}

/// The thrust direction of control `u` at state `x` in the inertial Cartesian frame.
pub fn thrust_direction_cartesian(x: &State, u: &Control) -> Vector3<f64> {
    let (e_east, e_north, e_up) = local_frame(x);
    let (sg, cg) = x[GAMMA].sin_cos();
    let (sc, cc) = x[CHI].sin_cos();
    let e_v = e_east * (cg * cc) + e_north * (cg * sc) + e_up * sg;
    let e_gamma = e_east * (-sg * cc) + e_north * (-sg * sc) + e_up * cg;
    let e_chi = e_east * (-sc) + e_north * cc;
    let (sa, ca) = u[0].sin_cos();
    let (sb, cb) = u[1].sin_cos();
    e_v * (ca * cb) + e_gamma * (sa * cb) + e_chi * sb
}

/// Converts an inertial position/velocity (and mass) back to the spherical state.
pub fn from_cartesian(pos: &Vector3<f64>, vel: &Vector3<f64>, m: f64) -> State {
    let r = pos.norm();
    let lon = pos.y.atan2(pos.x);
    let lat = (pos.z / r).asin();
    let (sl, cl) = lat.sin_cos();
    let (so, co) = lon.sin_cos();
    let e_east = Vector3::new(-so, co, 0.0);
    let e_north = Vector3::new(-sl * co, -sl * so, cl);
    let e_up = pos / r;
    let (ve, vn, vu) = (vel.dot(&e_east), vel.dot(&e_north), vel.dot(&e_up));
    let v = vel.norm();
    State::from([r, lon, lat, v, (vu / v).asin(), vn.atan2(ve), m])
}

fn local_frame(x: &State) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let (sl, cl) = x[LAT].sin_cos();
    let (so, co) = x[LON].sin_cos();
    let e_east = Vector3::new(-so, co, 0.0);
    let e_north = Vector3::new(-sl * co, -sl * so, cl);
    let e_up = Vector3::new(cl * co, cl * so, sl);
    (e_east, e_north, e_up)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rk4::rk4_step;
    use crate::vehicle::Vehicle;

    fn table3_initial() -> State {
        crate::scenario::NOMINAL_INITIAL.to_state()
    }

    /// A smooth steering law in time so that both integrations fly the same commands.
    fn steering(t: f64) -> Control {
        Control::new(
            (12.0 - 0.3 * t).to_radians(),
            (-1.5 + 0.05 * t).to_radians(),
        )
    }

    #[test]
    fn spherical_equations_match_cartesian_integration_over_the_burn() {
        let p = Vehicle::default().nominal();
        let mut x = table3_initial();
        let (mut pos, mut vel) = to_cartesian(&x);
        let mut m = x[MASS];
        let dt = 0.01;
        let steps = 4600; // 46 s burn
        for k in 0..steps {
            let t = k as f64 * dt;
            x = rk4_step(|tt, xx| derivative(xx, &steering(tt), &p), t, &x, dt);
            // The same flight in Cartesian coordinates: p'' = -mu p/|p|^3 + a e_T, where the
            // thrust direction is rebuilt from the Cartesian state each stage.
            let cart = |tt: f64, pv: &nalgebra::SVector<f64, 7>| {
                let pp = Vector3::new(pv[0], pv[1], pv[2]);
                let vv = Vector3::new(pv[3], pv[4], pv[5]);
                let sph = from_cartesian(&pp, &vv, pv[6]);
                let e_t = thrust_direction_cartesian(&sph, &steering(tt));
                let acc = -pp * (MU_M3PS2 / pp.norm().powi(3)) + e_t * (p.thrust_n / pv[6]);
                nalgebra::SVector::<f64, 7>::from([
                    vv.x,
                    vv.y,
                    vv.z,
                    acc.x,
                    acc.y,
                    acc.z,
                    -p.mdot_kgps,
                ])
            };
            let pv =
                nalgebra::SVector::<f64, 7>::from([pos.x, pos.y, pos.z, vel.x, vel.y, vel.z, m]);
            let next = rk4_step(cart, t, &pv, dt);
            pos = Vector3::new(next[0], next[1], next[2]);
            vel = Vector3::new(next[3], next[4], next[5]);
            m = next[6];
        }
        let (pos_s, vel_s) = to_cartesian(&x);
        let dp = (pos_s - pos).norm() / pos.norm();
        let dv = (vel_s - vel).norm() / vel.norm();
        assert!(dp < 1e-10, "position relative difference {dp:e}");
        assert!(dv < 1e-10, "velocity relative difference {dv:e}");
        assert!((x[MASS] - m).abs() < 1e-9);
    }

    #[test]
    fn round_trip_cartesian() {
        let x = table3_initial();
        let (p, v) = to_cartesian(&x);
        let y = from_cartesian(&p, &v, x[MASS]);
        for i in 0..NX {
            assert!(
                (x[i] - y[i]).abs() <= 1e-12 * x[i].abs().max(1.0),
                "component {i}"
            );
        }
    }

    #[test]
    fn jacobians_match_central_differences() {
        let p = Vehicle::default().nominal();
        let mut x = table3_initial();
        x[LAT] = 0.3; // away from the equator so that the tan(lat) terms are exercised
        x[CHI] = 0.4;
        let u = Control::new(0.2, -0.15);
        let (am, bm) = jacobians(&x, &u, &p);
        // Column `j` of an analytic Jacobian against the central difference `fd` of f.
        let check = |name: &str, j: usize, analytic: &dyn Fn(usize) -> f64, fd: State| {
            for i in 0..NX {
                let err = (fd[i] - analytic(i)).abs();
                let tol = 1e-7 * analytic(i).abs().max(fd[i].abs()) + 1e-12;
                assert!(
                    err < tol,
                    "{name}[{i},{j}] analytic {} fd {}",
                    analytic(i),
                    fd[i]
                );
            }
        };
        let scale = [1e3, 1e-4, 1e-4, 1.0, 1e-4, 1e-4, 1.0];
        // Central difference (f(+h) - f(-h)) / 2h of f(d), the derivative at the point moved by d.
        let central = |h: f64, f: &dyn Fn(f64) -> State| (f(h) - f(-h)) / (2.0 * h);
        for j in 0..NX {
            let fd = central(scale[j] * 1e-3, &|d| {
                let mut xd = x;
                xd[j] += d;
                derivative(&xd, &u, &p)
            });
            check("A", j, &|i| am[(i, j)], fd);
        }
        for j in 0..NU {
            let fd = central(1e-5, &|d| {
                let mut ud = u;
                ud[j] += d;
                derivative(&x, &ud, &p)
            });
            check("B", j, &|i| bm[(i, j)], fd);
        }
    }

    #[test]
    fn sensed_acceleration_has_thrust_magnitude_and_angles() {
        let p = Vehicle::default().nominal();
        let x = table3_initial();
        let u = Control::new(0.3, -0.1);
        let a = sensed_acceleration(&x, &u, &p);
        assert!((a.norm() - p.thrust_n / x[MASS]).abs() < 1e-12);
        assert!((a.y.atan2(a.x) - 0.3).abs() < 1e-14);
        assert!(((a.z / a.norm()).asin() + 0.1).abs() < 1e-14);
    }
}
