//! Known answers of the whole law: the flat-earth optimum, and the time to go converging
//! in a closed-loop burn of the mission.

use nalgebra::Vector3;
use shared_types::dynamics::{derivative, sensed_acceleration, to_cartesian};
use shared_types::rk4::rk4_step;
use shared_types::scenario::Scenario;
use shared_types::state::{GAMMA, MASS, R, V};

use super::gravity::Gravity;
use super::target::Aim;
use super::upfg::{Burn, Memory, pass};
use super::*;
use crate::driver::mission;

/// A flat-earth target: altitude `y_m` (y up), velocity `vd` in the x-y plane, downrange x
/// free.
struct Flat {
    y_m: f64,
    vd: Vector3<f64>,
}

impl Aim for Flat {
    fn desired(&self, rp: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        (Vector3::new(rp.x, self.y_m, 0.0), self.vd)
    }

    fn downrange(&self, _rd: &Vector3<f64>) -> Option<Vector3<f64>> {
        Some(Vector3::x())
    }
}

/// The flat-earth burn: constant gravity `g` down, thrust acceleration `ve / (tau - t)`.
const G_FLAT: f64 = 4.5;
const VE: f64 = 9.806_65 * 316.0;
const TAU: f64 = 134.9;

/// Flies the steering `dir(t)` from the state (y = 0, v0) for `t_end` in flat earth;
/// returns `(y, vx, vy)` at the end.
fn fly_flat(dir: impl Fn(f64) -> Vector3<f64>, v0: Vector3<f64>, t_end: f64) -> [f64; 3] {
    let n = 4000;
    let h = t_end / n as f64;
    let f = |t: f64, x: &shared_types::state::State| {
        let a = dir(t) * (VE / (TAU - t));
        shared_types::state::State::from([x[3], x[4], 0.0, a.x, a.y - G_FLAT, 0.0, 0.0])
    };
    let mut x = shared_types::state::State::from([0.0, 0.0, 0.0, v0.x, v0.y, 0.0, 0.0]);
    for k in 0..n {
        x = rk4_step(f, k as f64 * h, &x, h);
    }
    [x[1], x[3], x[4]]
}

/// The flat-earth burn's start: the mission's first state flattened (5418 m/s at 9.5 deg).
const V0: [f64; 2] = [5343.0, 892.0];
/// Its burn time, s.
const T: f64 = 51.0;

/// PEG's converged law for the end state of the linear-tangent law `tan theta(t) = A - B t`
/// (theta from the x axis) flown for [`T`] from [`V0`]: its largest angle from that law
/// over the burn, rad, its time to go, s, and the law's turn, rad.
fn peg_against_linear_tangent(a: f64, b: f64) -> (f64, f64, f64) {
    let v0 = Vector3::new(V0[0], V0[1], 0.0);
    let theta_opt = |t: f64| (a - b * t).atan();
    let [y, vx, vy] = fly_flat(|t| Vector3::new(1.0, a - b * t, 0.0).normalize(), v0, T);
    let target = Flat {
        y_m: y,
        vd: Vector3::new(vx, vy, 0.0),
    };
    let g = Gravity::Uniform {
        g_mps2: Vector3::new(0.0, -G_FLAT, 0.0),
    };
    let burn = Burn {
        ve_mps: VE,
        accel_mps2: VE / TAU,
        max_s: 100.0,
    };
    let r0 = Vector3::zeros();
    let mut mem = Memory::initial(&r0, &v0, &burn, &target, &g);
    let mut law = None;
    for _ in 0..200 {
        let p = pass(0.0, &r0, &v0, &mem, &burn, &target, &g).expect("a pass");
        let change = (p.memory.tgo_s - mem.tgo_s).abs();
        mem = p.memory;
        law = Some(p.turning.steering);
        if change < 1e-10 {
            break;
        }
    }
    let law = law.expect("a law");
    let worst = (0..=50)
        .map(|k| {
            let t = T * f64::from(k) / 50.0;
            let d = law.direction(t);
            (d.y.atan2(d.x) - theta_opt(t)).abs()
        })
        .fold(0.0, f64::max);
    (worst, mem.tgo_s, theta_opt(0.0) - theta_opt(T))
}

#[test]
fn flat_earth_steering_is_the_optimal_linear_tangent_law() {
    // In a uniform field with a constant exhaust speed the optimal burn to a velocity and an
    // altitude, downrange free, is linear tangent, and the three end conditions fix its
    // three constants: the end state of a linear-tangent law has that law as its optimum.
    // UPFG's law is linear tangent about lambda, the direction at the thrust-weighted mean
    // time J / L, where the optimum's symmetry axis (here the x axis, at t = A / B = 35 s)
    // may be elsewhere: the two agree to second order in the steering angles, the
    // difference is of third. So a small turn is the optimum closely, and halving the
    // angles cuts the difference about eightfold (asserted: more than sixfold).
    let cases = [(0.35, 0.01), (0.175, 0.005), (0.0875, 0.0025)];
    let mut prev: Option<f64> = None;
    for (a, b) in cases {
        let (worst, tgo, turn) = peg_against_linear_tangent(a, b);
        eprintln!(
            "flat earth: turn {:.2} deg, largest angle from the optimum {:.5} deg, tgo {tgo:.5} s vs {T} s",
            turn.to_degrees(),
            worst.to_degrees()
        );
        assert!((tgo - T).abs() < 0.01, "{tgo} vs {T}");
        if let Some(p) = prev {
            assert!(worst < p / 6.0, "{worst} after {p}");
        }
        prev = Some(worst);
    }
    let smallest = prev.unwrap_or(f64::INFINITY).to_degrees();
    assert!(smallest < 0.02, "{smallest} deg");
}

/// One closed-loop burn of the default mission at `k_t` with PEG at 10 Hz on an ideal
/// vehicle (no actuator): the outcomes of every cycle, and the state at cut-off.
fn closed_loop(
    k_t: f64,
) -> (
    Vec<PegOutcome>,
    shared_types::state::State,
    State,
    PegTarget,
) {
    let s = Scenario::default();
    let m = mission(&s).expect("the reference");
    let grid = LgGrid::new(s.guidance.nodes).expect("a grid");
    let mut peg = Peg::new(
        PegSettings::from_scenario(&s),
        &m.target,
        grid.clone(),
        m.reference.profile.clone(),
    );
    let p = s.vehicle.nominal().scaled(k_t);
    let dt = 0.01;
    let mut x = s.initial.to_state();
    let mut outcomes = Vec::new();
    for tick in 0u32.. {
        let t = f64::from(tick) * dt;
        let u = peg.profile().eval(&grid, t);
        if tick % 10 == 0 {
            let a = sensed_acceleration(&x, &u, &p);
            let meas = Measurement {
                t_s: t,
                x,
                accel_sensed: a,
                u_flown: u,
            };
            outcomes.push(peg.cycle(&meas).expect("a cycle"));
        }
        let tf = peg.profile().tf_s;
        let h = (tf - t).min(dt);
        let prof = peg.profile().clone();
        x = rk4_step(|tt, xx| derivative(xx, &prof.eval(&grid, tt), &p), t, &x, h);
        if tf - t <= dt {
            break;
        }
        assert!(tick < 20_000, "no cut-off");
    }
    let target = *peg.target();
    (outcomes, x, m.target, target)
}

#[test]
fn time_to_go_converges_within_three_passes_once_settled() {
    let (outcomes, _, _, _) = closed_loop(0.9);
    let settled: Vec<_> = outcomes
        .iter()
        .skip(3)
        .filter(|o| o.status == CycleStatus::Corrected)
        .collect();
    assert!(settled.len() > 400, "{} cycles", settled.len());
    for o in settled {
        let within = o.tgo_changes[..o.passes.min(3)].iter().any(|&c| c < 0.01);
        assert!(
            within,
            "tgo {} s: changes {:?}",
            o.tgo_s,
            &o.tgo_changes[..o.passes]
        );
        assert!(o.passes <= 8, "{} passes", o.passes);
    }
}

#[test]
fn the_ideal_closed_loop_meets_radius_speed_angle_and_plane() {
    let (outcomes, xf, target, aim) = closed_loop(0.9);
    let (r, v) = to_cartesian(&xf);
    let plane = aim.plane_miss_rad(&r, &v).to_degrees();
    let dr = xf[R] - target[R];
    let dv = xf[V] - target[V];
    let dg = (xf[GAMMA] - target[GAMMA]).to_degrees();
    eprintln!(
        "ideal closed loop kT 0.9: dr {dr:.3} m, dV {dv:.4} m/s, dgamma {dg:.5} deg, plane {plane:.6} deg, {} cycles, cut-off mass {:.1} kg",
        outcomes.len(),
        xf[MASS]
    );
    assert!(dr.abs() < 100.0 && dv.abs() < 0.5 && dg.abs() < 0.01 && plane < 0.01);
}
