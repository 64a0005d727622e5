//! The campaign floor: the flights of a campaign spec flown with no IPC and no files, as the
//! arithmetic alone allows, against the same spec flown by `cosim campaign`.
//!
//! - [`fly`]: each draw's reference solved as the guidance solves it at start-up, then the
//!   plant tick and the guidance driver alternating in one thread (the closed loop of the
//!   campaign's memory engine, `cosim::batch::memory::fly_lockstep`), the draws spread over
//!   one thread per job.
//! - [`campaign`]: `cosim campaign SPEC --jobs J` (its default engine, or `--engine
//!   processes`), its `shard.json` and `rows.csv`.
//! - [`agree`]: whether the floor flew the campaign's flights: each row's terminal errors,
//!   cut-off and counts equal to the digits `rows.csv` writes.

pub mod agree;
pub mod campaign;
mod cpu_time;
pub mod fly;

use std::time::Duration;

/// `count` per second of `wall` (0 for no time: a run too short to measure has no rate).
pub fn per_second(count: usize, wall: Duration) -> f64 {
    let s = wall.as_secs_f64();
    if s > 0.0 { count as f64 / s } else { 0.0 }
}
