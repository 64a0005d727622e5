//! Pseudospectral model predictive control (PMPC) guidance: pure functions, no IPC.
pub mod gauss;
