//! The sections of a scenario and their defaults: the paper's nominal mission.

use super::*;

/// What the correction's cost weighs (docs/math.md §4 step 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Effort {
    /// `e = 1`: minimum total effort `|U + dU|^2` (paper eq. 9/12); its fixed point is the
    /// minimum-effort trajectory from the current state.
    Total,
    /// `e = 0`: minimum correction `|dU|^2`.
    Correction,
}

/// How the plant's clock advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClockMode {
    /// Deterministic: waits for each due command, never sleeps.
    Lockstep,
    /// Absolute CLOCK_MONOTONIC deadlines.
    Realtime,
}

/// Where the guidance's first control profile comes from.
///
/// Read from a table with `kind` (default `"reference"`) and the keys of that kind only:
/// `"constant"` takes `alpha_deg`, `beta_deg` (both default 0) and `tf_s` (required).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum InitialGuess {
    /// The computed nominal reference profile.
    Reference,
    /// A constant profile, deg (zero is the paper's Table 8 case).
    Constant {
        /// Pitch-plane angle, deg.
        alpha_deg: f64,
        /// Out-of-plane angle, deg.
        beta_deg: f64,
        /// Guessed burn time, s.
        tf_s: f64,
    },
}

/// The terminal target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetConfig {
    /// `true`: compute the nominal reference (min-effort profile meeting the
    /// `reference_*` conditions, free burn time) and aim at all six components of its end
    /// state. `false`: aim at the explicit `target` state.
    pub compute_reference: bool,
    /// Conditions the reference must meet (Table 3's terminal state, longitude free).
    #[serde(deserialize_with = "reference_conditions")]
    pub reference_conditions: Vec<Condition>,
    /// Values for the reference conditions (Table 3's terminal state); each key left out
    /// takes its Table 3 value.
    #[serde(deserialize_with = "reference_state")]
    pub reference_state: StateDeg,
    /// Explicit target (used when `compute_reference = false`); mass is the planned cut-off
    /// mass that `dm_kg` is measured against. Each key left out of the table takes its
    /// Table 3 terminal value.
    #[serde(deserialize_with = "explicit_target")]
    pub target: Option<StateDeg>,
}

impl Default for TargetConfig {
    fn default() -> Self {
        TargetConfig {
            compute_reference: true,
            reference_conditions: TABLE3_CONDITIONS.to_vec(),
            reference_state: NOMINAL_TARGET,
            target: None,
        }
    }
}

/// Table 3's terminal conditions: all but the longitude, which the paper leaves free.
const TABLE3_CONDITIONS: [Condition; 5] = [
    Condition::H,
    Condition::Lat,
    Condition::V,
    Condition::Gamma,
    Condition::Chi,
];

terminal_struct! {
    /// Terminal tolerances of the gate (paper step 2), each in its quantity's unit: inside all
    /// of them, the profile is kept.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields, default)]
    pub struct Tolerances {
        ..terminal,
    }
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            h_m: 1.0,
            lon_deg: 1e-5,
            lat_deg: 1e-5,
            v_mps: 0.01,
            gamma_deg: 1e-4,
            chi_deg: 1e-4,
        }
    }
}

impl Tolerances {
    /// The tolerance of one condition in SI/radian units.
    pub fn si(&self, c: Condition) -> f64 {
        match c {
            Condition::H => self.h_m,
            Condition::Lon => self.lon_deg.to_radians(),
            Condition::Lat => self.lat_deg.to_radians(),
            Condition::V => self.v_mps,
            Condition::Gamma => self.gamma_deg.to_radians(),
            Condition::Chi => self.chi_deg.to_radians(),
        }
    }
}

/// Guidance law settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GuidanceConfig {
    /// Number of LG nodes N (2..=64).
    pub nodes: usize,
    /// Guidance period G in plant ticks (1..=1000).
    pub period_ticks: u32,
    /// How the guidance corrects: linear or QP (unguided: it flies the reference as it is).
    pub mode: GuidanceMode,
    /// Conditions the guidance must meet.
    #[serde(deserialize_with = "primary_conditions")]
    pub primary: Vec<Condition>,
    /// Conditions pursued only with steps that do not spoil the primary ones.
    #[serde(deserialize_with = "secondary_conditions")]
    pub secondary: Vec<Condition>,
    /// Weight of the secondary misses (scaled units) against the control effort.
    pub secondary_weight: f64,
    /// Largest change of a node angle that the secondary conditions may add to one
    /// correction, deg: they are pursued gradually, so their steps stay near-linear.
    pub secondary_step_deg: f64,
    /// With less time to go than this, s, the secondary pursuit's steps may no longer let the
    /// primary misses drift (`secondary_drift`): they must keep them inside the gate. The
    /// pursuit itself goes on until `coast_s`.
    pub secondary_stop_s: f64,
    /// How far a step that pursues the secondary conditions may let the primary ones drift,
    /// in gate tolerances (the largest primary miss over its tolerance, as the nonlinear
    /// prediction sees it): the next correction meets the primary conditions again. 1 = the
    /// primary misses stay inside the gate. A drift is taken back by the corrections of the
    /// last `secondary_stop_s`, whose steps allow none, so it must leave a few guidance cycles
    /// for them (the default 5 s leaves 30 before `coast_s` at 10 Hz).
    pub secondary_drift: f64,
    /// Free final time: the correction also moves the cut-off.
    pub free_final_time: bool,
    /// Cost of the correction.
    pub effort: Effort,
    /// Weight of a cut-off change (per s^2) against a constant 1 rad steering change.
    pub dtf_weight: f64,
    /// Gate tolerances.
    pub tolerances: Tolerances,
    /// First profile.
    #[serde(deserialize_with = "initial_guess")]
    pub initial_guess: InitialGuess,
    /// Estimate the thrust scale from the sensed acceleration.
    pub estimate_thrust: bool,
    /// Estimate the control effectiveness per axis (beyond the paper).
    pub estimate_effectiveness: bool,
    /// Stop correcting when the time to go is below this, s.
    pub coast_s: f64,
    /// Largest change of a node angle in one correction, deg (globalisation).
    pub max_step_deg: f64,
    /// Largest change of the cut-off in one correction, s.
    pub max_dtf_s: f64,
    /// Corrections allowed in one cycle (re-predicting after each).
    pub max_corrections_per_cycle: u32,
    /// The secondary pursuit's pace, corrections per second of flight: a cycle that pursues
    /// the secondary conditions (its secondary steps; in QP mode its primary steps too
    /// after a change of the thrust estimate and in the last `secondary_stop_s`) may make
    /// `ceil(secondary_corrections_per_s x guidance period)` corrections (at least
    /// `max_corrections_per_cycle`, at most 20). Its steps are capped at
    /// `secondary_step_deg`, so the pace is set by how many are made per second, whatever
    /// the guidance period.
    pub secondary_corrections_per_s: f64,
}

impl Default for GuidanceConfig {
    fn default() -> Self {
        GuidanceConfig {
            nodes: 10,
            period_ticks: 10,
            mode: GuidanceMode::Linear,
            primary: TABLE3_CONDITIONS.to_vec(),
            secondary: vec![Condition::Lon],
            secondary_weight: 1.0e4,
            secondary_step_deg: 1.0,
            secondary_stop_s: 5.0,
            secondary_drift: 8.0,
            free_final_time: true,
            effort: Effort::Correction,
            dtf_weight: 0.01,
            tolerances: Tolerances::default(),
            initial_guess: InitialGuess::Reference,
            estimate_thrust: true,
            estimate_effectiveness: true,
            coast_s: 2.0,
            max_step_deg: 20.0,
            max_dtf_s: 10.0,
            max_corrections_per_cycle: 1,
            secondary_corrections_per_s: 120.0,
        }
    }
}

/// QP-mode settings (docs/math.md §5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QpConfig {
    /// Bound on `|dtf|` in one correction, s.
    pub dtf_max_s: f64,
    /// Weight `rho_s` of the terminal slack (scaled units).
    pub slack_weight: f64,
    /// Clarabel time limit per solve, s. Real time only; lockstep: iteration limit only
    /// (the guidance settings take the clock, see `guidance::settings::PmpcSettings`).
    pub time_limit_s: f64,
    /// Clarabel iteration limit.
    pub max_iter: u32,
}

impl Default for QpConfig {
    fn default() -> Self {
        QpConfig {
            dtf_max_s: 10.0,
            slack_weight: 1e9,
            time_limit_s: 0.05,
            max_iter: 100,
        }
    }
}

/// Thrust-vector actuator physics (always on, in the plant) and the QP's bounds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuatorConfig {
    /// Lower bound of alpha, deg.
    pub alpha_min_deg: f64,
    /// Upper bound of alpha, deg.
    pub alpha_max_deg: f64,
    /// Lower bound of beta, deg.
    pub beta_min_deg: f64,
    /// Upper bound of beta, deg.
    pub beta_max_deg: f64,
    /// Rate limit of either angle, deg/s.
    pub rate_max_dps: f64,
    /// Deflection of alpha at t = 0, deg, within `[alpha_min_deg, alpha_max_deg]`. Left out:
    /// the actuator has followed the steering before the flight, so it starts at the start-up
    /// command's value at t = 0 through the actuator chain (the reference profile's when the
    /// guidance's first cycle keeps it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_alpha_deg: Option<f64>,
    /// Deflection of beta at t = 0, deg, within `[beta_min_deg, beta_max_deg]`; left out as
    /// `initial_alpha_deg`. Both or neither.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_beta_deg: Option<f64>,
}

impl ActuatorConfig {
    /// The initial deflection `[alpha, beta]`, rad, when the scenario gives it (both keys).
    pub fn initial_deflection(&self) -> Option<Control> {
        match (self.initial_alpha_deg, self.initial_beta_deg) {
            (Some(a), Some(b)) => Some(Control::new(a.to_radians(), b.to_radians())),
            _ => None,
        }
    }
}

impl Default for ActuatorConfig {
    fn default() -> Self {
        ActuatorConfig {
            alpha_min_deg: -60.0,
            alpha_max_deg: 60.0,
            beta_min_deg: -20.0,
            beta_max_deg: 20.0,
            rate_max_dps: 20.0,
            initial_alpha_deg: None,
            initial_beta_deg: None,
        }
    }
}

/// A thrust-vector actuator fault on one axis (paper eq. 30, docs/math.md §7).
///
/// Read from a table with `kind` (default `"none"`) and the keys of that kind only: `"loe"`
/// takes `kc` (required), the others no key.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum ActuatorFault {
    /// No fault.
    None,
    /// Loss (or gain) of effectiveness: `u = kc u_cmd`.
    Loe {
        /// Effectiveness ratio.
        kc: f64,
    },
    /// Float: `u = 0`.
    Float,
    /// Lock in place: `u = u(t_F)`.
    LockInPlace,
    /// Hard-over to the upper bound at the rate limit.
    HardOverMax,
    /// Hard-over to the lower bound at the rate limit.
    HardOverMin,
}

/// Perturbations and faults, applied in the plant only.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerturbationConfig {
    /// Thrust scale `kT` (mass flow alike).
    #[serde(rename = "kT")]
    pub k_t: f64,
    /// Time the thrust change starts, s.
    #[serde(rename = "kT_start_s")]
    pub k_t_start_s: f64,
    /// Fault of the alpha actuator.
    #[serde(deserialize_with = "alpha_fault")]
    pub alpha_fault: ActuatorFault,
    /// Fault of the beta actuator.
    #[serde(deserialize_with = "beta_fault")]
    pub beta_fault: ActuatorFault,
    /// Time the actuator faults start, s.
    pub fault_start_s: f64,
}

impl Default for PerturbationConfig {
    fn default() -> Self {
        PerturbationConfig {
            k_t: 1.0,
            k_t_start_s: 0.0,
            alpha_fault: ActuatorFault::None,
            beta_fault: ActuatorFault::None,
            fault_start_s: 0.0,
        }
    }
}

impl PerturbationConfig {
    /// Both axes lose effectiveness by `kc` from the start (the paper's Table 5 cases).
    pub fn with_kc(mut self, kc: f64) -> Self {
        if kc != 1.0 {
            self.alpha_fault = ActuatorFault::Loe { kc };
            self.beta_fault = ActuatorFault::Loe { kc };
        }
        self
    }
}

/// Plant loop settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantConfig {
    /// Tick rate, Hz.
    pub rate_hz: u32,
    /// Ticks D between a state and the tick its command applies from.
    pub deadline_ticks: u32,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            rate_hz: 100,
            deadline_ticks: 1,
        }
    }
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Scenario {
    /// Name used in reports.
    pub name: String,
    /// Vehicle.
    pub vehicle: Vehicle,
    /// Initial state (Table 3); each key left out takes its Table 3 value.
    #[serde(deserialize_with = "initial_state")]
    pub initial: StateDeg,
    /// Target.
    pub target: TargetConfig,
    /// Guidance law.
    pub guidance: GuidanceConfig,
    /// QP mode.
    pub qp: QpConfig,
    /// Actuator.
    pub actuator: ActuatorConfig,
    /// Plant loop.
    pub plant: PlantConfig,
    /// Perturbations and faults.
    pub perturbation: PerturbationConfig,
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: "nominal".to_string(),
            vehicle: Vehicle::default(),
            initial: NOMINAL_INITIAL,
            target: TargetConfig::default(),
            guidance: GuidanceConfig::default(),
            qp: QpConfig::default(),
            actuator: ActuatorConfig::default(),
            plant: PlantConfig::default(),
            perturbation: PerturbationConfig::default(),
        }
    }
}
