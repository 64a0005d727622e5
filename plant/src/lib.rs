//! The plant: the simulated vehicle and its fixed-tick loop.
//!
//! The library is pure (no iceoryx2, no clock, no I/O): the model ([`model`], [`actuator`]),
//! the command schedule with its deadlines ([`schedule`]) and one tick of both ([`tick`]).
//! The `process` feature (default) adds the process around it: the loop ([`process`]), the
//! real-time helpers ([`rt`]) and the files it writes ([`output`]).
pub mod actuator;
pub mod model;
#[cfg(feature = "process")]
pub mod output;
#[cfg(feature = "process")]
pub mod process;
#[cfg(feature = "process")]
pub mod rt;
pub mod schedule;
pub mod tick;
