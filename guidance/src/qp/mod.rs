//! The PMPC correction as a QP with actuator bounds, solved by Clarabel (docs/math.md §5).
//!
//! Unknowns `x = (z, s)`: `z = [dU_1 (alpha, beta), .., dU_N, dtfs]` exactly as in
//! [`crate::correction`] (`dtfs = dtf / t_ref`, present only with free final time) and one slack
//! `s_r` per primary condition. The problem is
//!
//! ```text
//! min  1/2 (z - z0)' W (z - z0) + 1/2 sigma |G_s z - b_s|^2 + 1/2 rho_s |s|^2
//! s.t. G_p z + s = b_p                                      (ZeroCone rows, first)
//!      u_min <= U_k + dU_k <= u_max                          (two rows per node and axis)
//!      |U_{k+1} + dU_{k+1} - U_k - dU_k| <= rate_max (t_{k+1} - t_k)
//!      |dtfs| <= dtf_max / t_ref                             (free final time only)
//!      u_min <= e_end, e_start <= u_max,  |e_end - U_N - dU_N| <= rate_max (tf - t_N),
//!      |U_1 + dU_1 - e_start| <= rate_max (t_1 - t0)         (with QpEnds: end rows)
//! ```
//!
//! where `e_end = w_end . (U + dU)` and `e_start = w_start . (U + dU)` are the new profile's
//! values at the horizon's ends (per axis: the node polynomial extrapolated), bounded as the
//! nodes are. With [`QpSolverSettings::end_unknowns`] their changes `w . dU` are unknowns
//! after the slacks, defined by equality rows after the slacked ones (the current profile's
//! part, `w . U`, goes into `b` as the nodes' `U_k` do).
//!
//! in Clarabel's form `min 1/2 x'Px + q'x  s.t.  Ax + s_c = b, s_c in K`. Every inequality is a
//! bound on the *new* profile `U + dU`, so it holds even where the current profile already
//! violates it; a constant profile inside the bounds meets all of them and the slack meets the
//! equalities, so the QP is always feasible. With no bound active and a large `rho_s` the step
//! is the [`crate::correction::solve_condensed`] step.
//!
//! Three things keep the solve small (BENCHMARKS.md "QP speed"). The secondary term
//! is solved as slacked rows `G_s z + t = b_s` with cost `1/2 sigma |t|^2`, the same problem
//! with a diagonal `P` ([`QpSolverSettings::sparse_secondary`]); the profile's values at the
//! horizon's ends are unknowns of their own, so that the end rows are sparse
//! ([`QpSolverSettings::end_unknowns`], [`QpEnds`]); and a linear step that meets every
//! inequality row is the answer without a Clarabel call ([`QpWorkspace::solve_from`]).

use crate::timing::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use shared_types::state::NU;

use crate::correction::{CorrectionSpec, NC};
use crate::error::GuidanceError;
use crate::gauss::LgGrid;

mod settings;
pub use settings::*;
mod problem;
pub use problem::*;
mod layout;
pub use layout::*;
mod workspace;
pub use workspace::*;
mod assemble;
use assemble::*;

#[cfg(test)]
mod tests;
