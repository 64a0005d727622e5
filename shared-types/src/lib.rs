//! Types and models shared by the plant, guidance and monitor processes.
//!
//! This crate knows nothing of processes: it holds physical constants, the vehicle,
//! the scenario configuration, the equations of motion with their Jacobians, and the
//! message types and service helper that every process uses to talk over iceoryx2.

pub mod cli;
pub mod clock;
pub mod constants;
pub mod dynamics;
pub mod interp;
pub mod messages;
pub mod rk4;
pub mod scenario;
pub mod service;
pub mod state;
pub mod stop;
pub mod vehicle;
pub mod verdict;
pub mod wait;
