//! Helpers for the integration tests: an IPC-free closed loop over the libraries (plant model
//! and guidance driver alternating, exactly as the processes do in lockstep), and utilities to
//! spawn the real binaries.

pub mod bins;
pub mod cpu;
pub mod files;
pub mod logs;
pub mod proc;
pub mod scenarios;
pub mod scratch;

use guidance::driver::{GuidanceDriver, Mission};
use guidance::fault_detect::Detection;
use plant::tick::{PlantTick, TickTime};
use shared_types::messages::{CycleStatus, GuidanceMode};
use shared_types::scenario::{ClockMode, Scenario};
use shared_types::state::{State, TerminalErrors};

/// The result of one IPC-free flight.
#[derive(Debug, Clone)]
pub struct Flight {
    /// Signed terminal errors against the mission target.
    pub errors: TerminalErrors,
    /// Cut-off time, s.
    pub cutoff_s: f64,
    /// State at cut-off.
    pub final_state: State,
    /// Ticks flown.
    pub ticks: u64,
    /// Corrections accepted.
    pub corrections: u64,
    /// Cycles that fell back.
    pub fallbacks: u64,
    /// Largest commanded node angle, rad.
    pub max_node_angle_rad: f64,
    /// Guidance cycles whose QPs had an inequality row active (0 in linear mode).
    pub qp_active_cycles: u64,
    /// Guidance cycles whose secondary step pinned a command value inside a bound (linear
    /// mode; 0 in QP mode).
    pub pinned_cycles: u64,
    /// The actuator faults the guidance detected, per axis.
    pub detections: [Option<Detection>; 2],
}

/// Flies a scenario in lockstep without IPC.
pub fn fly_without_ipc(
    s: &Scenario,
    mission: &Mission,
    mode: GuidanceMode,
) -> anyhow::Result<Flight> {
    // Lockstep, as this loop is: no wall clock may change its result.
    let mut driver = GuidanceDriver::new(s, mission, mode, ClockMode::Lockstep, 1)?;
    let mut plant = PlantTick::new(s, 1);
    let (mut corrections, mut fallbacks, mut max_angle) = (0u64, 0u64, 0.0_f64);
    let mut qp_active_cycles = 0u64;
    let mut pinned_cycles = 0u64;
    loop {
        let k = plant.model.tick;
        if plant.sched.is_guidance_tick(k) {
            let sample = &plant.sample;
            let (cmd, rep) = driver.on_state(sample)?;
            corrections += u64::from(rep.corrections);
            fallbacks += u64::from(rep.status == CycleStatus::Fallback.as_u8());
            qp_active_cycles += u64::from(rep.qp_active_rows > 0);
            pinned_cycles += u64::from(rep.secondary_pins > 0);
            let mut cycle_max = 0.0_f64;
            for u in &cmd.node_u[..cmd.n_nodes as usize] {
                cycle_max = cycle_max.max(u[0].abs()).max(u[1].abs());
            }
            max_angle = max_angle.max(cycle_max);
            if std::env::var_os("DEBUG_FLIGHT").is_some() {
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
            }
            plant.sched.offer(cmd);
            if k == 0 {
                plant.take_start_command();
            }
        }
        // Lockstep: the plant process's tick, without its waits.
        let r = plant.step(TickTime::Lockstep, || 0)?.result;
        if r.last {
            return Ok(Flight {
                errors: TerminalErrors::between(&r.x, &mission.target),
                cutoff_s: r.t_end_s,
                final_state: r.x,
                ticks: plant.model.tick,
                corrections,
                fallbacks,
                max_node_angle_rad: max_angle,
                qp_active_cycles,
                pinned_cycles,
                detections: driver.pmpc().fault_detections(),
            });
        }
        if plant.model.tick > 1_000_000 {
            anyhow::bail!("no cut-off after a million ticks");
        }
    }
}
