//! One PMPC correction (paper Sec. 3.2-3.3, docs/math.md §4): the minimum-effort LQ problem
//! with collocated linear dynamics, free final time and prioritised terminal conditions.
//!
//! Unknowns `z = [dU_1 (alpha, beta), .., dU_N, dtfs]` (rad, and `dtf / t_ref`). The cost is
//! `1/2 sum_k (w_k/2) |dU_k + e U_k|^2 + 1/2 rho_t dtfs^2`: the weight `w_k/2` makes a constant
//! 1 rad change cost 1/2 whatever the horizon, and `rho_t = dtf_weight * t_ref^2`.
//! The dynamics are collocated at the LG nodes with `dX_0 = 0`:
//! `sum_i D_ki dX_i = h (A_k dX_k + B_k dU_k) + 1/2 f_k dtf` and the terminal state follows
//! by Gauss quadrature, `dX_f = h sum_k w_k (A_k dX_k + B_k dU_k) + 1/2 sum_k w_k f_k dtf`.
//!
//! Three solutions of the same problem agree to ~1e-10: [`solve_condensed`] (the fast path,
//! through the sensitivity `G`), and, in the tests, `forms::solve_kkt` (the full KKT system)
//! and `forms::solve_paper` (the paper's TPBVP `S dz = K` with states and costates collocated
//! by `D` and `D†`).

use nalgebra::{DMatrix, DVector, SMatrix};
use shared_types::state::{CHI, GAMMA, LAT, LON, MASS, NU, NX, R, V};

use crate::dense::{solve_in_place, solve_slices};
use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::linearize::LinearModel;

#[cfg(test)]
mod forms;

mod spec;
pub use spec::*;
mod sensitivity;
pub use sensitivity::*;
mod solve;
pub use solve::*;
mod condensed;
use condensed::*;

#[cfg(test)]
pub(crate) mod tests;
