//! Pseudospectral model predictive control (PMPC) guidance: pure functions, no IPC.
//!
//! One cycle reads top to bottom as the paper's steps: [`predict`] the trajectory with the
//! current profile, gate on the terminal miss, [`linearize`] at the predicted nodes, solve the
//! [`correction`] (or the [`qp`] correction with actuator bounds), update the profile.

pub mod bench_case;
pub mod bound_checks;
pub mod correction;
pub mod dense;
pub mod driver;
pub mod error;
pub mod gauss;
pub mod linearize;
pub mod pmpc;
pub mod predict;
pub mod process;
pub mod profile;
pub mod qp;
pub mod reference;
pub mod report;
pub mod scaling;
pub mod settings;
