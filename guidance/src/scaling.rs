//! Scaling of the correction (docs/math.md §2): each scaled state component is an equivalent
//! 1 km miss after 10 s, so the linear systems are solved with condition numbers ~1e3-1e8
//! instead of ~1e12-1e16 in SI units.

use nalgebra::SVector;
use shared_types::constants::{L_REF_M, M_REF_KG, T_REF_S};
use shared_types::state::{LAT, NX, R, State, V};

/// The diagonal state scale `Sx` and the time scale of `dtf`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scaling {
    /// `dx = sx .* dxs`.
    pub sx: SVector<f64, NX>,
    /// `dtf = t_ref * dtfs`, s.
    pub t_ref_s: f64,
}

impl Scaling {
    /// The scale at a representative state (the target): radius, latitude and speed fix the
    /// angle and rate scales.
    pub fn at(x: &State) -> Scaling {
        let (l, tr) = (L_REF_M, T_REF_S);
        Scaling {
            sx: SVector::<f64, NX>::from([
                l,
                l / (x[R] * x[LAT].cos()),
                l / x[R],
                l / tr,
                l / (x[V] * tr),
                l / (x[V] * tr),
                M_REF_KG,
            ]),
            t_ref_s: tr,
        }
    }

    /// Scaled deviation of an SI deviation.
    pub fn scale(&self, dx: &State) -> State {
        dx.component_div(&self.sx)
    }
}
