//! The experiments: `cosim table` (the paper's Tables 4-8 beside our flights, with its fault
//! section) and `cosim compare` (linear against qp, and the real-time sweep).

pub mod compare;
pub mod faults;
pub mod paper;
pub mod table;
