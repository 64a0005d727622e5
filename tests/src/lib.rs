//! Helpers for the integration tests: the IPC-free closed loop over the libraries (plant model
//! and guidance driver alternating, exactly as the processes do in lockstep: the campaign's
//! memory engine, `cosim::batch::memory`), and utilities to spawn the real binaries.

pub mod bins;
pub mod campaign;
pub mod cpu;
pub mod files;
pub mod logs;
pub mod proc;
pub mod scenarios;
pub mod scratch;

use guidance::driver::Mission;
use shared_types::messages::GuidanceMode;
use shared_types::scenario::Scenario;

/// The result of one IPC-free flight (the memory engine's: `cosim::batch::memory`).
pub use cosim::batch::memory::Flight;

/// Flies a scenario in lockstep without IPC: the memory engine's closed loop
/// ([`cosim::batch::memory::fly_lockstep`]). With `DEBUG_FLIGHT` set in the environment, one
/// line per guidance cycle on stderr (predicted misses before and after, the horizon, the
/// largest node angle, the thrust estimate).
pub fn fly_without_ipc(
    s: &Scenario,
    mission: &Mission,
    mode: GuidanceMode,
) -> anyhow::Result<Flight> {
    let debug = std::env::var_os("DEBUG_FLIGHT").is_some();
    let mut on_cycle = |sample: &shared_types::messages::StateSample,
                        cmd: &shared_types::messages::GuidanceCommand,
                        rep: &shared_types::messages::CycleReport| {
        if !debug {
            return;
        }
        let cycle_max = cmd.node_u[..cmd.n_nodes as usize]
            .iter()
            .fold(0.0_f64, |a, u| a.max(u[0].abs()).max(u[1].abs()));
        eprintln!(
            "t {:6.2} st {} fb {} corr {} dh {:10.3} dV {:9.4} dg {:9.2e} dlon {:9.2e} -> dh {:10.3} dV {:9.4} dlon {:9.2e} tf {:.3} max {:.1} kt {:.3}",
            sample.t_s,
            rep.status,
            rep.fallback_reason,
            rep.corrections,
            rep.predicted_miss[0],
            rep.predicted_miss[3],
            rep.predicted_miss[4].to_degrees(),
            rep.predicted_miss[1].to_degrees(),
            rep.predicted_miss_after[0],
            rep.predicted_miss_after[3],
            rep.predicted_miss_after[1].to_degrees(),
            rep.tf_s,
            cycle_max.to_degrees(),
            rep.kt_est
        );
    };
    Ok(cosim::batch::memory::fly_lockstep(
        s,
        mission,
        mode,
        &mut on_cycle,
    )?)
}
