//! Types and models shared by the plant, guidance and monitor processes.
//!
//! Without features this crate is pure: physical constants, the vehicle, the actuator model
//! ([`actuator`]), the scenario configuration, the equations of motion with their Jacobians,
//! and the message types as plain `#[repr(C)]` structs. The `ipc` feature adds what only processes need: the iceoryx2
//! service helpers ([`service`]), the waits ([`wait`]), the command line ([`cli`]), signal
//! handling ([`stop`]), `CLOCK_MONOTONIC` ([`clock`]), and the messages' `ZeroCopySend`
//! derive. The libraries of `plant`, `guidance` and `monitor` use the crate without it; their
//! `process` features turn it on.

pub mod actuator;
#[cfg(feature = "ipc")]
pub mod cli;
pub mod clock;
pub mod constants;
pub mod dynamics;
pub mod interp;
pub mod messages;
pub mod records;
pub mod rk4;
pub mod scenario;
#[cfg(feature = "ipc")]
pub mod service;
pub mod state;
#[cfg(feature = "ipc")]
pub mod stop;
pub mod utc;
pub mod vehicle;
pub mod verdict;
#[cfg(feature = "ipc")]
pub mod wait;
#[cfg(feature = "ipc")]
pub mod worker;
