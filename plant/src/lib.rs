//! The plant: the simulated vehicle and its fixed-tick loop.
pub mod actuator;
pub mod model;
pub mod output;
pub mod process;
pub mod rt;
pub mod schedule;
pub mod tick;
