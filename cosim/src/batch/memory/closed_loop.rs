//! The IPC-free lockstep loop: the plant's tick and the guidance driver alternating in one
//! thread, as the processes do in lockstep (the plant answers the state of every guidance
//! tick before it flies that tick; the cut-off state is not answered).

use guidance::driver::{GuidanceDriver, Mission};
use guidance::error::GuidanceError;
use guidance::fault_detect::Detection;
use monitor::recorder::Recorder;
use plant::tick::{PlantTick, TickError, TickTime};
use shared_types::messages::{
    CycleReport, CycleStatus, GuidanceCommand, GuidanceMode, StateSample,
};
use shared_types::scenario::{ClockMode, Scenario};
use shared_types::state::{State, TerminalErrors};

/// The run tag of a memory flight's messages (the recorder accepts only its own run's).
const RUN_TAG: u64 = 1;

/// A flight that gives up: no cut-off after this many ticks (a lone flight has ~5300).
pub const MAX_TICKS: u64 = 1_000_000;

/// Why a memory flight did not reach its cut-off.
#[derive(Debug, thiserror::Error)]
pub enum MemoryError {
    /// The guidance law could not be set up or a cycle failed.
    #[error("guidance: {0}")]
    Guidance(#[from] GuidanceError),
    /// The plant could not fly a tick.
    #[error("plant: {0}")]
    Tick(#[from] TickError),
    /// No cut-off within [`MAX_TICKS`].
    #[error("no cut-off after {MAX_TICKS} ticks")]
    NoCutoff,
}

/// The result of one memory flight.
#[derive(Debug, Clone)]
pub struct Flight {
    /// Signed terminal errors against the mission target (as the monitor computes them: the
    /// cut-off state less the target the cycle reports carry).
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
    /// The plant's deadline misses (`plant.json`'s `deadline_misses`).
    pub deadline_misses: u64,
    /// What the monitor's recording rules made of the flight's tick and cycle reports: its
    /// counters and histograms (see the module doc of [`super`]).
    pub recorder: Recorder,
}

impl Flight {
    /// The six counts of a campaign row, in `rows.csv`'s order: guidance cycles,
    /// corrections, fallbacks, gate skips, due ticks, deadline misses (the plant's).
    pub fn counts(&self) -> [u64; 6] {
        let c = &self.recorder.counters;
        [
            c.guidance_cycles,
            c.corrections,
            c.fallbacks,
            c.gate_skips,
            c.deadline_met + c.deadline_misses,
            self.deadline_misses,
        ]
    }
}

/// Flies `s` in `mode` to the reference and target of `mission`, in lockstep; `on_cycle` is
/// called after every guidance cycle with the state answered, the command and the report.
pub fn fly_lockstep(
    s: &Scenario,
    mission: &Mission,
    mode: GuidanceMode,
    on_cycle: &mut dyn FnMut(&StateSample, &GuidanceCommand, &CycleReport),
) -> Result<Flight, MemoryError> {
    // Lockstep, as this loop is: no wall clock may change its result.
    let mut driver = GuidanceDriver::new(s, mission, mode, ClockMode::Lockstep, RUN_TAG)?;
    let mut plant = PlantTick::new(s, RUN_TAG);
    let mut recorder = Recorder::new(RUN_TAG);
    let (mut corrections, mut fallbacks, mut max_angle) = (0u64, 0u64, 0.0_f64);
    let (mut qp_active_cycles, mut pinned_cycles) = (0u64, 0u64);
    loop {
        let k = plant.model.tick;
        if plant.sched.is_guidance_tick(k) {
            let sample = &plant.sample;
            let (cmd, rep) = driver.on_state(sample)?;
            corrections += u64::from(rep.corrections);
            fallbacks += u64::from(rep.status == CycleStatus::Fallback.as_u8());
            qp_active_cycles += u64::from(rep.qp_active_rows > 0);
            pinned_cycles += u64::from(rep.secondary_pins > 0);
            for u in &cmd.node_u[..cmd.n_nodes as usize] {
                max_angle = max_angle.max(u[0].abs()).max(u[1].abs());
            }
            recorder.on_cycle(&rep);
            on_cycle(sample, &cmd, &rep);
            plant.sched.offer(cmd);
            if k == 0 {
                plant.take_start_command();
            }
        }
        // Lockstep: the plant process's tick, without its waits.
        let out = plant.step(TickTime::Lockstep, || 0)?;
        recorder.on_tick(&out.report);
        let r = out.result;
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
                deadline_misses: plant.sched.misses(),
                recorder,
            });
        }
        if plant.model.tick > MAX_TICKS {
            return Err(MemoryError::NoCutoff);
        }
    }
}
