//! Guidance settings, built and validated once from a scenario, then passed down as plain values.

use shared_types::actuator::ActuatorLimits;
use shared_types::messages::GuidanceMode;

use crate::correction::CorrectionSpec;
use shared_types::scenario::{ClockMode, Effort, InitialGuess, Scenario};
use shared_types::state::{Condition, Control};
use shared_types::vehicle::Vehicle;

/// Everything one guidance instance needs, in SI/radian units.
#[derive(Debug, Clone, PartialEq)]
pub struct PmpcSettings {
    /// LG nodes.
    pub nodes: usize,
    /// Linear or QP correction (an unguided driver never asks for one: see [`Self::qp`]).
    pub mode: GuidanceMode,
    /// What a full correction solves for: the primary and secondary conditions (state
    /// indices), the secondary weight, the cost's `e`, free final time and the cut-off
    /// change's weight (the primary-only step is this without the secondary conditions).
    pub correction: CorrectionSpec,
    /// Largest angle the secondary conditions may add to one correction, rad.
    pub secondary_step_rad: f64,
    /// With less time to go than this, s, the secondary pursuit keeps the primary misses
    /// inside the gate (no drift).
    pub secondary_stop_s: f64,
    /// A step that pursues the secondary conditions is accepted while it leaves the primary
    /// measure (gate tolerances) below `max(before, secondary_drift)` (below `max(before, 1)`
    /// in the last `secondary_stop_s`); primary-only steps below `max(before, 1)`.
    pub secondary_drift: f64,
    /// Gate tolerances per condition (state order), SI/rad.
    pub tolerances: [f64; 6],
    /// Estimate the thrust scale from the sensed acceleration.
    pub estimate_thrust: bool,
    /// Estimate the effectiveness per axis.
    pub estimate_effectiveness: bool,
    /// No corrections when the time to go is below this, s.
    pub coast_s: f64,
    /// Largest node-angle change in one correction, rad.
    pub max_step_rad: f64,
    /// Largest cut-off change in one correction, s.
    pub max_dtf_s: f64,
    /// Corrections allowed per cycle.
    pub max_corrections: u32,
    /// Corrections allowed per cycle while the secondary conditions are pursued with the
    /// primary misses within the drift ceiling (in QP mode also while it re-plans after a
    /// thrust change and in the last `secondary_stop_s`; `Pmpc::corrections_allowed`).
    pub secondary_corrections: u32,
    /// RK4 sub-steps per prediction segment.
    pub substeps: usize,
    /// Vehicle as the guidance knows it (nominal thrust).
    pub vehicle: Vehicle,
    /// Actuator deflection bounds and rate limit (the QP bounds the deflection `kc_est u`
    /// with them; reported in both modes).
    pub bounds: ActuatorLimits,
    /// The scenario's initial deflection, rad; `None`: the actuator starts where the start-up
    /// command puts it (the first prediction starts it following the profile).
    pub initial_deflection: Option<Control>,
    /// QP: bound on |dtf| per correction, s.
    pub qp_dtf_max_s: f64,
    /// QP: slack weight.
    pub qp_slack_weight: f64,
    /// QP: wall-clock limit of one solve, s, in real time; `None` in lockstep, where only
    /// `qp_max_iter` bounds a solve. A lockstep result must not depend on how loaded the
    /// machine is, and a wall-clock limit lets it (the same QP trips it or not).
    pub qp_time_limit_s: Option<f64>,
    /// QP: iteration limit.
    pub qp_max_iter: u32,
    /// Wall-clock time after which a cycle makes no more corrections beyond
    /// `max_corrections` (the pursuit's extra ones), s: in real time half the time from a
    /// state to its command's deadline, so that a faster pursuit never costs a deadline;
    /// `None` in lockstep, where the corrections are counted, not timed (as
    /// `qp_time_limit_s`).
    pub pursuit_budget_s: Option<f64>,
    /// The plant's tick, s: the actuator moves once per tick (the fault detector flies a
    /// healthy actuator over each guidance period tick by tick).
    pub tick_s: f64,
    /// Ticks after the state it answers that a command applies (`plant.deadline_ticks`):
    /// until then the previous command flies.
    pub command_delay_ticks: u32,
    /// A command may apply after its due tick (real time: a deadline miss leaves the previous
    /// one flying); in lockstep every command applies at its due tick.
    pub commands_may_be_late: bool,
}

fn indices(c: &[Condition]) -> Vec<usize> {
    c.iter().map(|c| c.state_index()).collect()
}

/// The most corrections one pursuing cycle makes: the pace (corrections per second of
/// flight) times the guidance period, rounded up.
pub const MAX_PURSUIT_CORRECTIONS: u32 = 20;

/// Corrections per pursuing cycle at `per_s` corrections a second and a guidance period of
/// `period_s`: `ceil(per_s period_s)`, in `[1, MAX_PURSUIT_CORRECTIONS]`.
pub fn pursuit_corrections(per_s: f64, period_s: f64) -> u32 {
    // `as` saturates (and takes NaN to 0), so the clamp bounds every input.
    ((per_s * period_s - 1e-9).ceil() as u32).clamp(1, MAX_PURSUIT_CORRECTIONS)
}

impl PmpcSettings {
    /// Whether the correction is solved as a QP; otherwise as the linear system (also what
    /// an unguided instance would run, though its driver only predicts with it).
    pub fn qp(&self) -> bool {
        self.mode == GuidanceMode::Qp
    }

    /// Settings of a validated scenario, flown under `clock`: real time takes the scenario's
    /// `qp.time_limit_s`, lockstep no wall-clock limit at all (see
    /// [`PmpcSettings::qp_time_limit_s`]).
    pub fn from_scenario(s: &Scenario, clock: ClockMode) -> PmpcSettings {
        let g = &s.guidance;
        let t = &g.tolerances;
        let a = &s.actuator;
        PmpcSettings {
            nodes: g.nodes,
            mode: g.mode,
            correction: CorrectionSpec {
                primary: indices(s.primary()),
                secondary: indices(s.secondary()),
                secondary_weight: g.secondary_weight,
                effort_e: match g.effort {
                    Effort::Total => 1.0,
                    Effort::Correction => 0.0,
                },
                free_tf: g.free_final_time,
                dtf_weight: g.dtf_weight,
            },
            secondary_step_rad: g.secondary_step_deg.to_radians(),
            secondary_stop_s: g.secondary_stop_s,
            secondary_drift: g.secondary_drift,
            tolerances: Condition::ALL.map(|c| t.si(c)),
            estimate_thrust: g.estimate_thrust,
            estimate_effectiveness: g.estimate_effectiveness,
            coast_s: g.coast_s,
            max_step_rad: g.max_step_deg.to_radians(),
            max_dtf_s: g.max_dtf_s,
            max_corrections: g.max_corrections_per_cycle,
            secondary_corrections: pursuit_corrections(
                g.secondary_corrections_per_s,
                s.guidance_period_s(),
            ),
            // RK4 sub-steps per segment: at N = 10 four give a terminal prediction error of
            // ~1e-5 m and ~4e-6 m/s against a converged integration, at least 1e3 below every
            // gate tolerance (1e5 for h; tests/tests/closed_loop.rs asserts it).
            substeps: 4,
            vehicle: s.vehicle,
            bounds: ActuatorLimits::from_config(a),
            initial_deflection: a.initial_deflection(),
            qp_dtf_max_s: s.qp.dtf_max_s,
            qp_slack_weight: s.qp.slack_weight,
            qp_time_limit_s: match clock {
                ClockMode::Realtime => Some(s.qp.time_limit_s),
                ClockMode::Lockstep => None,
            },
            qp_max_iter: s.qp.max_iter,
            pursuit_budget_s: match clock {
                ClockMode::Realtime => {
                    Some(0.5 * f64::from(s.plant.deadline_ticks) / f64::from(s.plant.rate_hz))
                }
                ClockMode::Lockstep => None,
            },
            tick_s: 1.0 / f64::from(s.plant.rate_hz),
            command_delay_ticks: s.plant.deadline_ticks,
            commands_may_be_late: clock == ClockMode::Realtime,
        }
    }

    /// Whether the scenario starts from the computed reference profile.
    pub fn starts_from_reference(s: &Scenario) -> bool {
        matches!(s.guidance.initial_guess, InitialGuess::Reference)
    }
}
