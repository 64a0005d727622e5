//! Pseudospectral model predictive control (PMPC) guidance: pure functions, no IPC.
//!
//! One cycle reads top to bottom as the paper's steps: [`predict`] the trajectory with the
//! current profile, gate on the terminal miss, [`linearize`] at the predicted nodes, solve the
//! [`correction`] (or the [`qp`] correction with actuator bounds), update the profile.
//! [`driver`] turns state samples into commands with it, or with [`peg`], powered explicit
//! guidance (UPFG's linear-tangent steering), the baseline law of `--mode peg`.
//!
//! Features: `process` (default) adds the guidance process ([`process`]: its loop over
//! iceoryx2 and its files) and turns on `wall-clock` (cycle timings, see [`timing`]); `bench`
//! adds the benchmarked case (`bench_case`) for the benches and latbench. Without default
//! features the library builds without iceoryx2, clap and libc and reads no clock.

#[cfg(any(test, feature = "bench"))]
pub mod bench_case;
pub mod best;
pub mod bound_checks;
pub mod correction;
pub mod dense;
pub mod driver;
pub mod error;
pub mod fault_detect;
pub mod gauss;
pub mod least_squares;
pub mod linearize;
pub mod peg;
pub mod pmpc;
pub mod predict;
#[cfg(feature = "process")]
pub mod process;
pub mod profile;
pub mod qp;
pub mod reference;
pub mod report;
pub mod scaling;
pub mod settings;
pub mod timing;
