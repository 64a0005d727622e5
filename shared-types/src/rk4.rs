//! The classic fourth-order Runge-Kutta step, shared by the plant and the prediction so that
//! both integrate the same way.

use crate::state::{Control, NX, State};

/// One RK4 step of `x' = f(t, x)` from `t` over `dt`.
#[inline]
pub fn rk4_step<F: FnMut(f64, &State) -> State>(mut f: F, t: f64, x: &State, dt: f64) -> State {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * dt, &(x + k1 * (0.5 * dt)));
    let k3 = f(t + 0.5 * dt, &(x + k2 * (0.5 * dt)));
    let k4 = f(t + dt, &(x + k3 * dt));
    x + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (dt / 6.0)
}

/// True when every component is finite.
pub fn all_finite(x: &State) -> bool {
    (0..NX).all(|i| x[i].is_finite())
}

/// True when both control angles are finite.
pub fn control_finite(u: &Control) -> bool {
    u[0].is_finite() && u[1].is_finite()
}
