//! The scenario: everything a flight needs, read from TOML and validated once on load.
//!
//! Every section and key is optional, each independently; a missing one takes the paper's
//! nominal mission value, so an empty file is the nominal Titan II case. The exceptions are
//! the keys a chosen `kind` needs and has no natural value for (`kc` of a `"loe"` fault,
//! `tf_s` of a `"constant"` guess). Unknown keys are errors, and so is a key of another
//! `kind` than the one chosen (`kc` with `kind = "none"`).

use std::ops::Bound::{self, Excluded, Included, Unbounded};
use std::path::Path;

use serde::de::{self, Deserializer};
use serde::{Deserialize, Serialize};

use crate::messages::GuidanceMode;
use crate::state::{Condition, Control, StateDeg};
use crate::vehicle::Vehicle;
use ranges::{IntRange, RealRange, fmt_num};

pub mod ranges;

/// What the correction's cost weighs (design-math 6.4 step 4).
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
    /// Stop pursuing the secondary conditions when the time to go is below this, s.
    pub secondary_stop_s: f64,
    /// How far a step that pursues the secondary conditions may let the primary ones drift,
    /// in gate tolerances (the largest primary miss over its tolerance, as the nonlinear
    /// prediction sees it): the next correction meets the primary conditions again. 1 = the
    /// primary misses stay inside the gate. The drift is taken back only by corrections after
    /// the pursuit stops, so `secondary_stop_s` must leave a few guidance cycles for them
    /// (the default 5 s leaves 50 at 10 Hz).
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
            secondary_drift: 4.0,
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
        }
    }
}

/// QP-mode settings (design-math 6.5).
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

/// A thrust-vector actuator fault on one axis (paper eq. 30, design-math 6.7).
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

/// The paper's Table 3 initial state: the default of `[initial]`, key by key (and the
/// tests' realistic starting point).
pub const NOMINAL_INITIAL: StateDeg = StateDeg {
    h_m: 118_640.0,
    lon_deg: -0.00043,
    lat_deg: 2.044,
    v_mps: 5418.45,
    gamma_deg: 9.4767,
    chi_deg: -0.036473,
    m_kg: 17_428.82,
};

/// The paper's Table 3 terminal state: the default of `[target.reference_state]` and of an
/// explicit `[target.target]`, key by key.
const NOMINAL_TARGET: StateDeg = StateDeg {
    h_m: 144_000.0,
    lon_deg: 1.9858,
    lat_deg: 2.0379,
    v_mps: 6733.0,
    gamma_deg: 3.3968,
    chi_deg: -0.107,
    m_kg: 10_900.0,
};

/// A state table as written, any key left out ([`StateDeg`] itself needs all seven, as the
/// messages between the processes must).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartialState {
    h_m: Option<f64>,
    lon_deg: Option<f64>,
    lat_deg: Option<f64>,
    v_mps: Option<f64>,
    gamma_deg: Option<f64>,
    chi_deg: Option<f64>,
    m_kg: Option<f64>,
}

impl PartialState {
    /// The state, each key left out taken from `d`.
    fn or(self, d: StateDeg) -> StateDeg {
        StateDeg {
            h_m: self.h_m.unwrap_or(d.h_m),
            lon_deg: self.lon_deg.unwrap_or(d.lon_deg),
            lat_deg: self.lat_deg.unwrap_or(d.lat_deg),
            v_mps: self.v_mps.unwrap_or(d.v_mps),
            gamma_deg: self.gamma_deg.unwrap_or(d.gamma_deg),
            chi_deg: self.chi_deg.unwrap_or(d.chi_deg),
            m_kg: self.m_kg.unwrap_or(d.m_kg),
        }
    }
}

/// Reads `[initial]`, defaults from [`NOMINAL_INITIAL`].
fn initial_state<'de, D: Deserializer<'de>>(d: D) -> Result<StateDeg, D::Error> {
    Ok(PartialState::deserialize(d)?.or(NOMINAL_INITIAL))
}

/// Reads `[target.reference_state]`, defaults from [`NOMINAL_TARGET`].
fn reference_state<'de, D: Deserializer<'de>>(d: D) -> Result<StateDeg, D::Error> {
    Ok(PartialState::deserialize(d)?.or(NOMINAL_TARGET))
}

/// Reads `[target.target]`, defaults from [`NOMINAL_TARGET`].
fn explicit_target<'de, D: Deserializer<'de>>(d: D) -> Result<Option<StateDeg>, D::Error> {
    Ok(Option::<PartialState>::deserialize(d)?.map(|p| p.or(NOMINAL_TARGET)))
}

/// One key of a tagged table: its name, whether the table holds it, and the kind it
/// belongs to.
type KindKey = (&'static str, bool, &'static str);

/// Checks that every key the table holds belongs to `kind`, naming the first one that does
/// not, with the keys `kind` takes and the kind the key belongs to. `prefix` is the table's
/// dotted path with a trailing `.` (empty when not known); `defaulted`: `kind` was left out.
fn own_keys(prefix: &str, kind: &str, defaulted: bool, keys: &[KindKey]) -> Result<(), String> {
    let Some(&(key, _, owner)) = keys.iter().find(|&&(_, set, owner)| set && owner != kind) else {
        return Ok(());
    };
    let own: Vec<&str> = keys.iter().filter(|k| k.2 == kind).map(|k| k.0).collect();
    let own = if own.is_empty() {
        "takes no key besides kind".to_string()
    } else {
        format!("takes kind, {}", own.join(", "))
    };
    let why = if defaulted {
        ", the default when kind is left out"
    } else {
        ""
    };
    Err(format!(
        "{prefix}{key} does not apply to kind \"{kind}\"{why} (kind \"{kind}\" {own}; \
         {key} belongs to kind \"{owner}\")"
    ))
}

/// The kind of a tagged table, as the file names it.
trait TableKind: Copy {
    /// The name the file gives the kind.
    fn name(self) -> &'static str;
}

/// The kind a tagged table names (`default` when it names none) and its name, once
/// [`own_keys`] has found each of `keys` set only for its own kind.
fn table_kind<K: TableKind>(
    prefix: &str,
    kind: Option<K>,
    default: K,
    keys: &[KindKey],
) -> Result<(K, &'static str), String> {
    let chosen = kind.unwrap_or(default);
    own_keys(prefix, chosen.name(), kind.is_none(), keys)?;
    Ok((chosen, chosen.name()))
}

/// The message for a key that `kind` needs and the table lacks.
fn required(prefix: &str, key: &str, kind: &str) -> String {
    format!("{prefix}{key} is required when kind = \"{kind}\"")
}

/// The kinds of [`ActuatorFault`], as the file names them.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "snake_case")]
enum FaultKind {
    None,
    Loe,
    Float,
    LockInPlace,
    HardOverMax,
    HardOverMin,
}

impl TableKind for FaultKind {
    fn name(self) -> &'static str {
        match self {
            FaultKind::None => "none",
            FaultKind::Loe => "loe",
            FaultKind::Float => "float",
            FaultKind::LockInPlace => "lock_in_place",
            FaultKind::HardOverMax => "hard_over_max",
            FaultKind::HardOverMin => "hard_over_min",
        }
    }
}

/// An actuator-fault table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFault {
    kind: Option<FaultKind>,
    kc: Option<f64>,
}

impl RawFault {
    /// The fault, or why not (`prefix` as in [`own_keys`]).
    fn build(self, prefix: &str) -> Result<ActuatorFault, String> {
        let keys = [("kc", self.kc.is_some(), "loe")];
        let (kind, name) = table_kind(prefix, self.kind, FaultKind::None, &keys)?;
        Ok(match kind {
            FaultKind::None => ActuatorFault::None,
            FaultKind::Loe => ActuatorFault::Loe {
                kc: self.kc.ok_or_else(|| required(prefix, "kc", name))?,
            },
            FaultKind::Float => ActuatorFault::Float,
            FaultKind::LockInPlace => ActuatorFault::LockInPlace,
            FaultKind::HardOverMax => ActuatorFault::HardOverMax,
            FaultKind::HardOverMin => ActuatorFault::HardOverMin,
        })
    }
}

/// The kinds of [`InitialGuess`], as the file names them.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
enum GuessKind {
    Reference,
    Constant,
}

impl TableKind for GuessKind {
    fn name(self) -> &'static str {
        match self {
            GuessKind::Reference => "reference",
            GuessKind::Constant => "constant",
        }
    }
}

/// An initial-guess table as written.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGuess {
    kind: Option<GuessKind>,
    alpha_deg: Option<f64>,
    beta_deg: Option<f64>,
    tf_s: Option<f64>,
}

impl RawGuess {
    /// The guess, or why not (`prefix` as in [`own_keys`]).
    fn build(self, prefix: &str) -> Result<InitialGuess, String> {
        let keys = [
            ("alpha_deg", self.alpha_deg.is_some(), "constant"),
            ("beta_deg", self.beta_deg.is_some(), "constant"),
            ("tf_s", self.tf_s.is_some(), "constant"),
        ];
        let (kind, name) = table_kind(prefix, self.kind, GuessKind::Reference, &keys)?;
        Ok(match kind {
            GuessKind::Reference => InitialGuess::Reference,
            // Zero angles are the paper's Table 8 guess; the burn time has no natural value.
            GuessKind::Constant => InitialGuess::Constant {
                alpha_deg: self.alpha_deg.unwrap_or(0.0),
                beta_deg: self.beta_deg.unwrap_or(0.0),
                tf_s: self.tf_s.ok_or_else(|| required(prefix, "tf_s", name))?,
            },
        })
    }
}

/// A condition list as written: names.
#[derive(Deserialize)]
#[serde(transparent)]
struct RawConditions(Vec<String>);

impl RawConditions {
    /// The conditions, parsed once on load; an unknown name is an error naming `key` and the
    /// allowed names.
    fn build(self, key: &str) -> Result<Vec<Condition>, String> {
        self.0
            .iter()
            .map(|name| {
                Condition::from_name(name).ok_or_else(|| {
                    format!(
                        "{key}: unknown condition `{name}`; allowed names are {}",
                        condition_names()
                    )
                })
            })
            .collect()
    }
}

/// The `Deserialize` of a type read through its table as written (`$raw`, whose `build`
/// checks the keys).
macro_rules! deserialize_through {
    ($($ty:ty = $raw:ty;)+) => {
        $(impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                <$raw>::deserialize(d)?.build("").map_err(de::Error::custom)
            }
        })+
    };
}

deserialize_through! {
    ActuatorFault = RawFault;
    InitialGuess = RawGuess;
}

/// `deserialize_with` readers of the keys whose errors name them by their dotted path: each
/// reads the value as written (`$raw`) and builds it with that path.
macro_rules! keyed_readers {
    ($($(#[$doc:meta])* fn $name:ident -> $ty:ty = $raw:ty, $key:literal;)+) => {
        $($(#[$doc])*
        fn $name<'de, D: Deserializer<'de>>(d: D) -> Result<$ty, D::Error> {
            <$raw>::deserialize(d)?.build($key).map_err(de::Error::custom)
        })+
    };
}

keyed_readers! {
    /// Reads `[perturbation.alpha_fault]`.
    fn alpha_fault -> ActuatorFault = RawFault, "perturbation.alpha_fault.";
    /// Reads `[perturbation.beta_fault]`.
    fn beta_fault -> ActuatorFault = RawFault, "perturbation.beta_fault.";
    /// Reads `[guidance.initial_guess]`.
    fn initial_guess -> InitialGuess = RawGuess, "guidance.initial_guess.";
    /// Reads `target.reference_conditions`.
    fn reference_conditions -> Vec<Condition> = RawConditions, "target.reference_conditions";
    /// Reads `guidance.primary`.
    fn primary_conditions -> Vec<Condition> = RawConditions, "guidance.primary";
    /// Reads `guidance.secondary`.
    fn secondary_conditions -> Vec<Condition> = RawConditions, "guidance.secondary";
}

/// Why a scenario was rejected.
///
/// Every variant names the offending key by its dotted TOML path (`guidance.nodes`,
/// `perturbation.alpha_fault.kc`, ...) and, where a range applies, what is allowed: real
/// ranges are written as intervals (`(0, 1e8]`: above 0, at most 1e8) or as `> 0` / `>= 0`,
/// integer ranges as `integer in [2, 64]`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A value outside its allowed range.
    #[error("{field} = {got} is out of range: allowed {allowed}")]
    OutOfRange {
        /// Dotted TOML path of the key.
        field: String,
        /// The allowed range, human-readable.
        allowed: String,
        /// The value found.
        got: String,
    },
    /// A NaN or infinite number.
    #[error("{field} must be a finite number, not NaN or infinity")]
    NotFinite {
        /// Dotted TOML path of the key.
        field: String,
    },
    /// A lower bound not strictly below its upper bound.
    #[error(
        "inverted bounds at {field}: the lower bound {low} must be less than the upper bound {high}"
    )]
    InvertedBounds {
        /// Dotted TOML path of the lower-bound key (the upper one is its `_max` sibling).
        field: String,
        /// The lower bound found.
        low: f64,
        /// The upper bound found.
        high: f64,
    },
    /// A condition listed twice in one list.
    #[error("{field}: condition `{name}` is listed more than once")]
    DuplicateCondition {
        /// Dotted TOML path of the list.
        field: String,
        /// The repeated name.
        name: String,
    },
    /// A condition list that must not be empty.
    #[error("{field} must list at least one condition out of {allowed}")]
    EmptyConditions {
        /// Dotted TOML path of the list.
        field: String,
        /// The allowed names.
        allowed: String,
    },
    /// A condition that is both primary and secondary.
    #[error(
        "condition `{name}` is listed in both guidance.primary and guidance.secondary; keep it in one"
    )]
    ConditionOverlap {
        /// The name listed in both.
        name: String,
    },
    /// A key that is required by the value of another one.
    #[error("{field} is required {reason}")]
    Missing {
        /// Dotted TOML path of the missing key or table.
        field: String,
        /// Why it is required (e.g. `when target.compute_reference = false`).
        reason: String,
    },
    /// TOML syntax error, unknown key or wrong value type; `message` is toml's own, which
    /// names the key and shows the line.
    #[error("invalid scenario TOML: {message}")]
    Parse {
        /// The parser's message.
        message: String,
    },
    /// The scenario file could not be read.
    #[error("cannot read scenario file {path}: {message}")]
    Io {
        /// The file path.
        path: String,
        /// The operating system's message.
        message: String,
    },
}

impl ConfigError {
    /// The dotted TOML path of the offending key, when the error names one key.
    ///
    /// `None` for [`ConfigError::Parse`] and [`ConfigError::Io`]; `guidance.primary` for
    /// [`ConfigError::ConditionOverlap`].
    pub fn field(&self) -> Option<&str> {
        match self {
            ConfigError::OutOfRange { field, .. }
            | ConfigError::NotFinite { field }
            | ConfigError::InvertedBounds { field, .. }
            | ConfigError::DuplicateCondition { field, .. }
            | ConfigError::EmptyConditions { field, .. }
            | ConfigError::Missing { field, .. } => Some(field),
            ConfigError::ConditionOverlap { .. } => Some("guidance.primary"),
            ConfigError::Parse { .. } | ConfigError::Io { .. } => None,
        }
    }
}

/// The condition names a scenario file accepts, comma-separated.
fn condition_names() -> String {
    Condition::ALL
        .iter()
        .map(|c| c.name())
        .collect::<Vec<_>>()
        .join(", ")
}

/// Checks that `v` is finite.
fn finite(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::NotFinite {
            field: field.to_string(),
        })
    }
}

/// Checks that `v` is finite and within `lo..hi`.
fn real(field: &str, v: f64, lo: Bound<f64>, hi: Bound<f64>) -> Result<(), ConfigError> {
    real_range(field, v, RealRange { lo, hi })
}

/// Checks that `v` is finite and within a range (the shared ones are in [`ranges`]).
fn real_range(field: &str, v: f64, r: RealRange) -> Result<(), ConfigError> {
    finite(field, v)?;
    range_result(field, r.contains(v), || r.describe(), || fmt_num(v))
}

/// `Ok` when the value of `field` is `inside` its range, else [`ConfigError::OutOfRange`] with
/// the range (`allowed`) and the value (`got`) as the message shows them.
fn range_result(
    field: &str,
    inside: bool,
    allowed: impl FnOnce() -> String,
    got: impl FnOnce() -> String,
) -> Result<(), ConfigError> {
    if inside {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field: field.to_string(),
            allowed: allowed(),
            got: got(),
        })
    }
}

/// Checks the integer `v` against a range (the shared ones are in [`ranges`]).
fn int_range(field: &str, v: u64, r: IntRange) -> Result<(), ConfigError> {
    range_result(field, r.contains(v), || r.describe(), || v.to_string())
}

/// Checks `lo < hi`, both finite and within [-90, 90] deg; `stem` is e.g. `actuator.alpha`.
fn angle_bounds(stem: &str, lo: f64, hi: f64) -> Result<(), ConfigError> {
    let lo_field = format!("{stem}_min_deg");
    real_range(&lo_field, lo, QUARTER_TURN)?;
    real_range(&format!("{stem}_max_deg"), hi, QUARTER_TURN)?;
    if lo < hi {
        Ok(())
    } else {
        Err(ConfigError::InvertedBounds {
            field: lo_field,
            low: lo,
            high: hi,
        })
    }
}

/// Checks a condition list: non-empty (if `required`), no duplicates.
fn conditions(field: &str, list: &[Condition], required: bool) -> Result<(), ConfigError> {
    if required && list.is_empty() {
        return Err(ConfigError::EmptyConditions {
            field: field.to_string(),
            allowed: condition_names(),
        });
    }
    for (i, c) in list.iter().enumerate() {
        if list[..i].contains(c) {
            return Err(ConfigError::DuplicateCondition {
                field: field.to_string(),
                name: c.name().to_string(),
            });
        }
    }
    Ok(())
}

/// The ranges of a state table's keys, in declaration order (the mass is [`MASS_RANGE`]).
const STATE_KEYS: [(&str, Condition, RealRange); 6] = [
    (
        "h_m",
        Condition::H,
        RealRange::new(Included(0.0), Included(2e6)),
    ),
    ("lon_deg", Condition::Lon, HALF_TURN),
    (
        "lat_deg",
        Condition::Lat,
        RealRange::new(Excluded(-89.0), Excluded(89.0)),
    ),
    (
        "v_mps",
        Condition::V,
        RealRange::new(Excluded(0.0), Included(2e4)),
    ),
    ("gamma_deg", Condition::Gamma, QUARTER_TURN),
    ("chi_deg", Condition::Chi, HALF_TURN),
];

/// A mass, kg.
const MASS_RANGE: RealRange = RealRange::new(Excluded(0.0), Unbounded);
/// An angle in [-180, 180] deg.
const HALF_TURN: RealRange = RealRange::new(Included(-180.0), Included(180.0));
/// An angle in [-90, 90] deg.
const QUARTER_TURN: RealRange = RealRange::new(Included(-90.0), Included(90.0));

/// Checks a [`StateDeg`] at `prefix`, field by field in declaration order: each must be
/// finite, and those for which `used` holds (`None` is the mass) must be in range.
fn state(
    prefix: &str,
    s: &StateDeg,
    used: impl Fn(Option<Condition>) -> bool,
) -> Result<(), ConfigError> {
    let values = s.terminal_fields().map(|(_, v)| v);
    let keys = STATE_KEYS.iter().map(|&(key, c, r)| (key, Some(c), r));
    let mass = ("m_kg", None, MASS_RANGE);
    for ((key, c, r), v) in keys.chain([mass]).zip(values.into_iter().chain([s.m_kg])) {
        let field = format!("{prefix}.{key}");
        if used(c) {
            real_range(&field, v, r)?;
        } else {
            finite(&field, v)?;
        }
    }
    Ok(())
}

/// Checks an actuator fault at `prefix` (e.g. `perturbation.alpha_fault`).
fn fault(prefix: &str, f: &ActuatorFault) -> Result<(), ConfigError> {
    match *f {
        ActuatorFault::Loe { kc } => real_range(&format!("{prefix}.kc"), kc, ranges::KC),
        ActuatorFault::None
        | ActuatorFault::Float
        | ActuatorFault::LockInPlace
        | ActuatorFault::HardOverMax
        | ActuatorFault::HardOverMin => Ok(()),
    }
}

impl Scenario {
    /// Parses a scenario from TOML text and validates it.
    ///
    /// Missing keys take their defaults (the empty string is [`Scenario::default`]);
    /// unknown keys, syntax errors and wrong types are [`ConfigError::Parse`] with toml's
    /// message, which names the key and the line.
    pub fn from_toml_str(s: &str) -> Result<Scenario, ConfigError> {
        let scenario: Scenario = toml::from_str(s).map_err(|e| ConfigError::Parse {
            message: e.to_string(),
        })?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Reads, parses and validates a scenario file.
    ///
    /// A parse error's message is prefixed with the path.
    pub fn load(path: &Path) -> Result<Scenario, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Scenario::from_toml_str(&text).map_err(|e| match e {
            ConfigError::Parse { message } => ConfigError::Parse {
                message: format!("{}: {message}", path.display()),
            },
            other => other,
        })
    }

    /// Checks every value; returns the first problem in this fixed order: `name`,
    /// `vehicle` (thrust, Isp, burnout mass > 0), `initial` (field order), burnout mass
    /// below `initial.m_kg`, `target` (reference conditions, reference state, explicit
    /// target), `guidance` (field order, with `tolerances` and `initial_guess` in place),
    /// `qp`, `actuator`, `plant`, `perturbation`.
    ///
    /// Of `target.reference_state`, only the fields of the listed reference conditions are
    /// range-checked (the others, mass included, need only be finite); `initial` and an
    /// explicit `target.target` are range-checked in full.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_name()?;
        self.validate_vehicle_and_initial()?;
        self.validate_target()?;
        self.validate_guidance_conditions()?;
        self.validate_guidance_tolerances_and_guess()?;
        self.validate_guidance_steps()?;
        self.validate_qp()?;
        self.validate_actuator()?;
        self.validate_plant()?;
        self.validate_perturbation()
    }

    /// `name`: 1 to 64 characters.
    fn validate_name(&self) -> Result<(), ConfigError> {
        let chars = self.name.chars().count();
        if !(1..=64).contains(&chars) {
            return Err(ConfigError::OutOfRange {
                field: "name".to_string(),
                allowed: "1 to 64 characters".to_string(),
                got: format!("{chars} characters"),
            });
        }
        Ok(())
    }

    /// `vehicle` (thrust, Isp, burnout mass > 0), `initial` (field order), and the burnout
    /// mass below `initial.m_kg`.
    fn validate_vehicle_and_initial(&self) -> Result<(), ConfigError> {
        let v = &self.vehicle;
        real("vehicle.thrust_n", v.thrust_n, Excluded(0.0), Included(1e8))?;
        real("vehicle.isp_s", v.isp_s, Excluded(0.0), Included(1000.0))?;
        real(
            "vehicle.burnout_mass_kg",
            v.burnout_mass_kg,
            Excluded(0.0),
            Unbounded,
        )?;

        state("initial", &self.initial, |_| true)?;
        if v.burnout_mass_kg >= self.initial.m_kg {
            return Err(ConfigError::OutOfRange {
                field: "vehicle.burnout_mass_kg".to_string(),
                allowed: format!("(0, {}) (below initial.m_kg)", fmt_num(self.initial.m_kg)),
                got: fmt_num(v.burnout_mass_kg),
            });
        }
        Ok(())
    }

    /// `target`: reference conditions, reference state (only the listed conditions
    /// range-checked), explicit target (required when no reference is computed).
    fn validate_target(&self) -> Result<(), ConfigError> {
        let t = &self.target;
        let reference = &t.reference_conditions;
        conditions("target.reference_conditions", reference, true)?;
        state("target.reference_state", &t.reference_state, |c| {
            c.is_some_and(|c| reference.contains(&c))
        })?;
        match &t.target {
            Some(target) => state("target.target", target, |_| true)?,
            None if !t.compute_reference => {
                return Err(ConfigError::Missing {
                    field: "target.target".to_string(),
                    reason: "when target.compute_reference = false".to_string(),
                });
            }
            None => {}
        }
        Ok(())
    }

    /// `guidance` from `nodes` to `dtf_weight`: grid, period, the condition sets (no overlap)
    /// and the secondary pursuit.
    fn validate_guidance_conditions(&self) -> Result<(), ConfigError> {
        let g = &self.guidance;
        int_range("guidance.nodes", g.nodes as u64, ranges::NODES)?;
        int_range(
            "guidance.period_ticks",
            g.period_ticks.into(),
            ranges::PERIOD_TICKS,
        )?;
        conditions("guidance.primary", &g.primary, true)?;
        conditions("guidance.secondary", &g.secondary, false)?;
        if let Some(c) = g.primary.iter().find(|c| g.secondary.contains(c)) {
            return Err(ConfigError::ConditionOverlap {
                name: c.name().to_string(),
            });
        }
        real(
            "guidance.secondary_weight",
            g.secondary_weight,
            Included(0.0),
            Unbounded,
        )?;
        real(
            "guidance.secondary_step_deg",
            g.secondary_step_deg,
            Excluded(0.0),
            Included(180.0),
        )?;
        real(
            "guidance.secondary_stop_s",
            g.secondary_stop_s,
            Included(0.0),
            Unbounded,
        )?;
        real(
            "guidance.secondary_drift",
            g.secondary_drift,
            Included(1.0),
            Included(100.0),
        )?;
        real(
            "guidance.dtf_weight",
            g.dtf_weight,
            Excluded(0.0),
            Unbounded,
        )?;
        Ok(())
    }

    /// `guidance.tolerances` (each > 0) and a constant `guidance.initial_guess`.
    fn validate_guidance_tolerances_and_guess(&self) -> Result<(), ConfigError> {
        let g = &self.guidance;
        for (key, value) in g.tolerances.terminal_fields() {
            real(
                &format!("guidance.tolerances.{key}"),
                value,
                Excluded(0.0),
                Unbounded,
            )?;
        }
        if let InitialGuess::Constant {
            alpha_deg,
            beta_deg,
            tf_s,
        } = g.initial_guess
        {
            let p = "guidance.initial_guess";
            real(
                &format!("{p}.alpha_deg"),
                alpha_deg,
                Included(-90.0),
                Included(90.0),
            )?;
            real(
                &format!("{p}.beta_deg"),
                beta_deg,
                Included(-90.0),
                Included(90.0),
            )?;
            real(
                &format!("{p}.tf_s"),
                tf_s,
                Excluded(0.0),
                Included(10_000.0),
            )?;
        }
        Ok(())
    }

    /// `guidance` from `coast_s` on: coast, step caps and corrections per cycle.
    fn validate_guidance_steps(&self) -> Result<(), ConfigError> {
        let g = &self.guidance;
        real("guidance.coast_s", g.coast_s, Included(0.0), Unbounded)?;
        real(
            "guidance.max_step_deg",
            g.max_step_deg,
            Excluded(0.0),
            Included(180.0),
        )?;
        real("guidance.max_dtf_s", g.max_dtf_s, Excluded(0.0), Unbounded)?;
        int_range(
            "guidance.max_corrections_per_cycle",
            g.max_corrections_per_cycle.into(),
            IntRange::new(1, 20),
        )?;
        Ok(())
    }

    /// `qp`: dtf bound, slack weight, time limit, iteration limit.
    fn validate_qp(&self) -> Result<(), ConfigError> {
        let q = &self.qp;
        for (field, v, hi) in [
            ("qp.dtf_max_s", q.dtf_max_s, Unbounded),
            ("qp.slack_weight", q.slack_weight, Unbounded),
            ("qp.time_limit_s", q.time_limit_s, Included(10.0)),
        ] {
            real(field, v, Excluded(0.0), hi)?;
        }
        int_range("qp.max_iter", q.max_iter.into(), IntRange::new(1, 10_000))?;
        Ok(())
    }

    /// `actuator`: angle bounds and rate.
    fn validate_actuator(&self) -> Result<(), ConfigError> {
        let a = &self.actuator;
        angle_bounds("actuator.alpha", a.alpha_min_deg, a.alpha_max_deg)?;
        angle_bounds("actuator.beta", a.beta_min_deg, a.beta_max_deg)?;
        real(
            "actuator.rate_max_dps",
            a.rate_max_dps,
            Excluded(0.0),
            Unbounded,
        )?;
        let initial = [
            (
                "alpha",
                a.initial_alpha_deg,
                a.alpha_min_deg,
                a.alpha_max_deg,
            ),
            ("beta", a.initial_beta_deg, a.beta_min_deg, a.beta_max_deg),
        ];
        for (axis, v, lo, hi) in initial {
            if let Some(v) = v {
                let field = format!("actuator.initial_{axis}_deg");
                finite(&field, v)?;
                if !(lo..=hi).contains(&v) {
                    return Err(ConfigError::OutOfRange {
                        field,
                        allowed: format!(
                            "[{lo}, {hi}] (actuator.{axis}_min_deg to actuator.{axis}_max_deg)"
                        ),
                        got: v.to_string(),
                    });
                }
            }
        }
        if a.initial_alpha_deg.is_some() != a.initial_beta_deg.is_some() {
            let missing = if a.initial_alpha_deg.is_some() {
                "actuator.initial_beta_deg"
            } else {
                "actuator.initial_alpha_deg"
            };
            return Err(ConfigError::Missing {
                field: missing.to_string(),
                reason: "when the other initial deflection is given (both or neither)".to_string(),
            });
        }
        Ok(())
    }

    /// `plant`: rate, and a deadline within the guidance period.
    fn validate_plant(&self) -> Result<(), ConfigError> {
        let g = &self.guidance;
        let p = &self.plant;
        int_range("plant.rate_hz", p.rate_hz.into(), ranges::RATE_HZ)?;
        if !(1..=g.period_ticks).contains(&p.deadline_ticks) {
            return Err(ConfigError::OutOfRange {
                field: "plant.deadline_ticks".to_string(),
                allowed: format!(
                    "integer in [1, {}] (at most guidance.period_ticks)",
                    g.period_ticks
                ),
                got: p.deadline_ticks.to_string(),
            });
        }
        Ok(())
    }

    /// `perturbation`: thrust scale, faults and their start times.
    fn validate_perturbation(&self) -> Result<(), ConfigError> {
        let f = &self.perturbation;
        real_range("perturbation.kT", f.k_t, ranges::K_T)?;
        real_range("perturbation.kT_start_s", f.k_t_start_s, ranges::START_S)?;
        fault("perturbation.alpha_fault", &f.alpha_fault)?;
        fault("perturbation.beta_fault", &f.beta_fault)?;
        real_range(
            "perturbation.fault_start_s",
            f.fault_start_s,
            ranges::START_S,
        )?;
        Ok(())
    }

    /// The scenario as TOML that [`Scenario::from_toml_str`] reads back to an equal value
    /// (an absent `target.target` is left out).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("every scenario value has a TOML form")
    }

    /// The primary conditions, in file order.
    pub fn primary(&self) -> &[Condition] {
        &self.guidance.primary
    }

    /// The secondary conditions, in file order.
    pub fn secondary(&self) -> &[Condition] {
        &self.guidance.secondary
    }

    /// The conditions the nominal reference must meet, in file order.
    pub fn reference_conditions(&self) -> &[Condition] {
        &self.target.reference_conditions
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The variant's name (exhaustive, so a new variant must be named here).
    fn kind(e: &ConfigError) -> &'static str {
        match e {
            ConfigError::OutOfRange { .. } => "OutOfRange",
            ConfigError::NotFinite { .. } => "NotFinite",
            ConfigError::InvertedBounds { .. } => "InvertedBounds",
            ConfigError::DuplicateCondition { .. } => "DuplicateCondition",
            ConfigError::EmptyConditions { .. } => "EmptyConditions",
            ConfigError::ConditionOverlap { .. } => "ConditionOverlap",
            ConfigError::Missing { .. } => "Missing",
            ConfigError::Parse { .. } => "Parse",
            ConfigError::Io { .. } => "Io",
        }
    }

    /// A full `[header]` state table with the initial state's values, `key` set to `value`
    /// (or added, if not a state key).
    fn state_table(header: &str, key: &str, value: &str) -> String {
        let initial = toml::to_string(&Scenario::default().initial).unwrap();
        let mut out = format!("[{header}]\n");
        for line in initial.lines() {
            if line.split(" = ").next() == Some(key) {
                out += &format!("{key} = {value}\n");
            } else {
                out += &format!("{line}\n");
            }
        }
        if !out.contains(&format!("\n{key} = ")) {
            out += &format!("{key} = {value}\n");
        }
        out
    }

    /// Bad scenario texts, one a line: `TOML | expected variant | text the message must
    /// contain` (the dotted field for validation errors, the key for toml's parse errors),
    /// `\n` standing for a line break of the TOML.
    const BAD_INPUTS: &str = r#"
[guidance]\nnodes = 1 | OutOfRange | guidance.nodes
[guidance]\nnodes = 65 | OutOfRange | guidance.nodes
[guidance]\nnodes = -3 | Parse | nodes
[guidance]\nnodes = "ten" | Parse | nodes
[guidance]\nperiod_ticks = 0 | OutOfRange | guidance.period_ticks
[vehicle]\nthrust_n = -1 | OutOfRange | vehicle.thrust_n
[vehicle]\nthrust_n = nan | NotFinite | vehicle.thrust_n
[vehicle]\nisp_s = inf | NotFinite | vehicle.isp_s
[vehicle]\nisp_s = 1001 | OutOfRange | vehicle.isp_s
[vehicle]\nburnout_mass_kg = 20000.0 | OutOfRange | vehicle.burnout_mass_kg
name = "" | OutOfRange | name
[target]\nreference_conditions = [] | EmptyConditions | target.reference_conditions
[target]\nreference_conditions = ["h", "altitude"] | Parse | target.reference_conditions
[target]\ncompute_reference = false | Missing | target.target
[guidance]\nprimary = ["h", "alt"] | Parse | guidance.primary
[guidance]\nprimary = [] | EmptyConditions | guidance.primary
[guidance]\nsecondary = ["lon", "lon"] | DuplicateCondition | guidance.secondary
[guidance]\nprimary = ["h", "lon"] | ConditionOverlap | guidance.secondary
[guidance]\nsecondary_weight = -1.0 | OutOfRange | guidance.secondary_weight
[guidance]\ndtf_weight = 0.0 | OutOfRange | guidance.dtf_weight
[guidance.tolerances]\nv_mps = 0.0 | OutOfRange | guidance.tolerances.v_mps
[guidance.initial_guess]\nkind = "constant"\nalpha_deg = 91.0\nbeta_deg = 0.0\ntf_s = 300.0 | OutOfRange | guidance.initial_guess.alpha_deg
[guidance.initial_guess]\nkind = "constant"\nalpha_deg = 0.0\nbeta_deg = 0.0\ntf_s = 0.0 | OutOfRange | guidance.initial_guess.tf_s
[guidance]\nmax_step_deg = 180.5 | OutOfRange | guidance.max_step_deg
[guidance]\nmax_corrections_per_cycle = 21 | OutOfRange | guidance.max_corrections_per_cycle
[guidance]\nmode = "nonlinear" | Parse | nonlinear
[qp]\ntime_limit_s = 11.0 | OutOfRange | qp.time_limit_s
[qp]\nmax_iter = 0 | OutOfRange | qp.max_iter
[qp]\nslack_weight = 0.0 | OutOfRange | qp.slack_weight
[actuator]\nalpha_min_deg = 30.0\nalpha_max_deg = -30.0 | InvertedBounds | actuator.alpha_min_deg
[actuator]\nbeta_min_deg = 10.0\nbeta_max_deg = 10.0 | InvertedBounds | actuator.beta_min_deg
[actuator]\nbeta_max_deg = 95.0 | OutOfRange | actuator.beta_max_deg
[actuator]\nrate_max_dps = 0.0 | OutOfRange | actuator.rate_max_dps
[actuator]\ninitial_alpha_deg = 60.5\ninitial_beta_deg = 0.0 | OutOfRange | actuator.initial_alpha_deg
[actuator]\nbeta_max_deg = 10.0\ninitial_alpha_deg = 0.0\ninitial_beta_deg = 12.0 | OutOfRange | actuator.initial_beta_deg
[actuator]\ninitial_alpha_deg = 3.0 | Missing | actuator.initial_beta_deg
[actuator]\ninitial_alpha_deg = nan\ninitial_beta_deg = 0.0 | NotFinite | actuator.initial_alpha_deg
[plant]\nrate_hz = 0 | OutOfRange | plant.rate_hz
[plant]\ndeadline_ticks = 11 | OutOfRange | plant.deadline_ticks
[plant]\ndeadline_ticks = 0 | OutOfRange | plant.deadline_ticks
[perturbation]\nkT = 0.0 | OutOfRange | perturbation.kT
[perturbation]\nkT = 3.5 | OutOfRange | perturbation.kT
[perturbation]\nkT_start_s = -1.0 | OutOfRange | perturbation.kT_start_s
[perturbation]\nfault_start_s = -0.5 | OutOfRange | perturbation.fault_start_s
[perturbation.beta_fault]\nkind = "loe"\nkc = 3.5 | OutOfRange | perturbation.beta_fault.kc
[perturbation.alpha_fault]\nkind = "stuck" | Parse | stuck
[perturbation]\nk_t = 0.9 | Parse | k_t
foo = 1 | Parse | foo
[guidance]\nnodez = 10 | Parse | nodez
[guidanse]\nnodes = 10 | Parse | guidanse
[guidance\nnodes = 10 | Parse | line 1
name = "unterminated | Parse | line 1
[vehicle]\nthrust_n = 1.0\nthrust_n = 2.0 | Parse | thrust_n
"#;

    /// Bad values in a full state table, one a line: `table | key | value | expected
    /// variant | text the message must contain`.
    const BAD_STATE_KEYS: &str = r#"
initial | lat_deg | 89.0 | OutOfRange | initial.lat_deg
initial | lat_deg | -89.0 | OutOfRange | initial.lat_deg
initial | v_mps | 0.0 | OutOfRange | initial.v_mps
initial | h_m | -1.0 | OutOfRange | initial.h_m
initial | gamma_deg | 90.5 | OutOfRange | initial.gamma_deg
initial | chi_deg | -180.5 | OutOfRange | initial.chi_deg
initial | m_kg | 0.0 | OutOfRange | initial.m_kg
initial | lon_deg | -nan | NotFinite | initial.lon_deg
initial | bogus | 1.0 | Parse | bogus
target.reference_state | v_mps | 0.0 | OutOfRange | target.reference_state.v_mps
target.reference_state | m_kg | nan | NotFinite | target.reference_state.m_kg
target.target | lat_deg | 95.0 | OutOfRange | target.target.lat_deg
"#;

    /// The non-empty lines of a ` | `-separated table, split into their cells.
    fn table(text: &'static str) -> Vec<Vec<&'static str>> {
        text.lines()
            .filter(|l| !l.trim().is_empty())
            .map(|l| l.split(" | ").collect())
            .collect()
    }

    /// Bad inputs: (TOML, expected variant, text the message must contain: the dotted
    /// field for validation errors, the key for toml's parse errors).
    fn bad_inputs() -> Vec<(String, &'static str, &'static str)> {
        let fixed = table(BAD_INPUTS);
        let mut all: Vec<(String, &str, &str)> = fixed
            .iter()
            .map(|r| (r[0].replace("\\n", "\n"), r[1], r[2]))
            .collect();
        let states = table(BAD_STATE_KEYS);
        for r in &states {
            all.push((state_table(r[0], r[1], r[2]), r[3], r[4]));
        }
        // A key of another kind than the chosen one, or a key the chosen kind needs, named
        // by its dotted path (these are parse errors: toml's message carries the line).
        for (kind, key) in [
            ("none", "kc"),
            ("float", "kc"),
            ("lock_in_place", "kc"),
            ("hard_over_max", "kc"),
            ("hard_over_min", "kc"),
        ] {
            for axis in ["alpha_fault", "beta_fault"] {
                all.push((
                    format!("[perturbation.{axis}]\nkind = \"{kind}\"\n{key} = 0.5"),
                    "Parse",
                    if axis == "alpha_fault" {
                        "perturbation.alpha_fault.kc does not apply"
                    } else {
                        "perturbation.beta_fault.kc does not apply"
                    },
                ));
            }
        }
        for (key, needle) in [
            (
                "alpha_deg",
                "guidance.initial_guess.alpha_deg does not apply",
            ),
            ("beta_deg", "guidance.initial_guess.beta_deg does not apply"),
            ("tf_s", "guidance.initial_guess.tf_s does not apply"),
        ] {
            all.push((
                format!("[guidance.initial_guess]\nkind = \"reference\"\n{key} = 1.0"),
                "Parse",
                needle,
            ));
            // With kind left out, the default kind "reference" applies.
            all.push((
                format!("[guidance.initial_guess]\n{key} = 1.0"),
                "Parse",
                needle,
            ));
        }
        all.push((
            "[perturbation.alpha_fault]\nkc = 0.5".to_string(),
            "Parse",
            "perturbation.alpha_fault.kc does not apply to kind \"none\", the default",
        ));
        all.push((
            "[perturbation.alpha_fault]\nkind = \"loe\"".to_string(),
            "Parse",
            "perturbation.alpha_fault.kc is required when kind = \"loe\"",
        ));
        all.push((
            "[guidance.initial_guess]\nkind = \"constant\"\nalpha_deg = 1.0".to_string(),
            "Parse",
            "guidance.initial_guess.tf_s is required when kind = \"constant\"",
        ));
        all.push((
            "[perturbation.beta_fault]\nkind = \"loe\"\nkcc = 0.5".to_string(),
            "Parse",
            "kcc",
        ));
        all.push((
            "[guidance.initial_guess]\nkind = \"constant\"\ntf_s = 50.0\ngamma_deg = 1.0"
                .to_string(),
            "Parse",
            "gamma_deg",
        ));
        all
    }

    #[test]
    fn scenario_bad_inputs_are_rejected_with_the_field_named() {
        let bad = bad_inputs();
        for (input, want, needle) in &bad {
            let (want, needle) = (*want, *needle);
            let err = match Scenario::from_toml_str(input) {
                Ok(_) => panic!("accepted bad input:\n{input}"),
                Err(e) => e,
            };
            let message = err.to_string();
            assert_eq!(kind(&err), want, "input:\n{input}\nerror: {message}");
            assert!(
                message.contains(needle),
                "message lacks `{needle}`; input:\n{input}\nerror: {message}"
            );
            match &err {
                ConfigError::Parse { .. } | ConfigError::ConditionOverlap { .. } => {}
                _ => assert_eq!(err.field(), Some(needle), "input:\n{input}"),
            }
        }
        assert!(bad.len() >= 15);
    }

    #[test]
    fn scenario_error_messages_name_the_allowed_range() {
        let e = Scenario::from_toml_str("[guidance]\nnodes = 1").unwrap_err();
        assert_eq!(
            e,
            ConfigError::OutOfRange {
                field: "guidance.nodes".into(),
                allowed: "integer in [2, 64]".into(),
                got: "1".into(),
            }
        );
        let e = Scenario::from_toml_str("[vehicle]\nthrust_n = -1").unwrap_err();
        assert_eq!(
            e.to_string(),
            "vehicle.thrust_n = -1 is out of range: allowed (0, 1e8]"
        );
        let e = Scenario::from_toml_str("[guidance]\ncoast_s = -1").unwrap_err();
        assert!(e.to_string().ends_with("allowed >= 0"), "{e}");
        let e = Scenario::from_toml_str("[actuator]\nalpha_min_deg = 30\nalpha_max_deg = -30")
            .unwrap_err();
        assert_eq!(
            e,
            ConfigError::InvertedBounds {
                field: "actuator.alpha_min_deg".into(),
                low: 30.0,
                high: -30.0,
            }
        );
        let e = Scenario::from_toml_str("[guidance]\nprimary = [\"h\", \"lon\"]").unwrap_err();
        assert_eq!(e, ConfigError::ConditionOverlap { name: "lon".into() });
        assert!(e.to_string().contains("guidance.primary"));
        let e = Scenario::from_toml_str("[guidance]\nprimary = [\"x\"]").unwrap_err();
        assert!(e.to_string().contains("h, lon, lat, V, gamma, chi"), "{e}");
        let e = Scenario::from_toml_str("[plant]\ndeadline_ticks = 11").unwrap_err();
        assert!(e.to_string().contains("guidance.period_ticks"), "{e}");
        // A parse error keeps toml's message with the line.
        let e = Scenario::from_toml_str("name = \"x\"\n[guidance]\nnodez = 10").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("line 3") && m.contains("nodez"), "{m}");
    }

    #[test]
    fn scenario_first_problem_in_fixed_order_is_reported() {
        let e = Scenario::from_toml_str("[plant]\nrate_hz = 0\n[guidance]\nnodes = 1").unwrap_err();
        assert_eq!(e.field(), Some("guidance.nodes"));
        let e = Scenario::from_toml_str("name = \"\"\n[vehicle]\nthrust_n = nan").unwrap_err();
        assert_eq!(e.field(), Some("name"));
    }

    #[test]
    fn scenario_empty_string_is_the_default_and_valid() {
        let s = Scenario::from_toml_str("").unwrap();
        assert_eq!(s, Scenario::default());
        Scenario::default().validate().unwrap();
        assert_eq!(
            s.primary(),
            [
                Condition::H,
                Condition::Lat,
                Condition::V,
                Condition::Gamma,
                Condition::Chi
            ]
        );
        assert_eq!(s.secondary(), [Condition::Lon]);
        assert_eq!(s.reference_conditions(), s.primary());
    }

    #[test]
    fn scenario_default_round_trips_through_toml() {
        let d = Scenario::default();
        let text = d.to_toml_string();
        assert_eq!(Scenario::from_toml_str(&text).unwrap(), d, "{text}");
    }

    /// A scenario with every section and non-default values everywhere.
    const FULL: &str = r#"
name = "full"

[vehicle]
thrust_n = 440000.0
isp_s = 310.0
burnout_mass_kg = 6000.0

[initial]
h_m = 120000.0
lon_deg = 0.5
lat_deg = 2.0
v_mps = 5400.0
gamma_deg = 9.0
chi_deg = 0.1
m_kg = 17000.0

[target]
compute_reference = false
reference_conditions = ["h", "V", "gamma"]

[target.reference_state]
h_m = 140000.0
lon_deg = 999.0
lat_deg = 2.0
v_mps = 6700.0
gamma_deg = 3.0
chi_deg = 0.0
m_kg = 11000.0

[target.target]
h_m = 144000.0
lon_deg = 1.9858
lat_deg = 2.0379
v_mps = 6733.0
gamma_deg = 3.3968
chi_deg = -0.107
m_kg = 10900.0

[guidance]
nodes = 16
period_ticks = 20
mode = "qp"
primary = ["h", "V", "gamma"]
secondary = ["lat", "chi"]
secondary_weight = 0.0
free_final_time = false
effort = "correction"
dtf_weight = 1.0
coast_s = 0.0
max_step_deg = 180.0
max_dtf_s = 5.0
max_corrections_per_cycle = 3
estimate_thrust = false
estimate_effectiveness = true

[guidance.tolerances]
h_m = 2.0
lon_deg = 1e-4
lat_deg = 1e-4
v_mps = 0.1
gamma_deg = 1e-3
chi_deg = 1e-3

[guidance.initial_guess]
kind = "constant"
alpha_deg = 0.0
beta_deg = -5.0
tf_s = 250.0

[qp]
dtf_max_s = 3.0
slack_weight = 1e4
time_limit_s = 10.0
max_iter = 10000

[actuator]
alpha_min_deg = -90.0
alpha_max_deg = 90.0
beta_min_deg = -10.0
beta_max_deg = 20.0
rate_max_dps = 5.0
initial_alpha_deg = -30.0
initial_beta_deg = 5.0

[plant]
rate_hz = 10000
deadline_ticks = 20

[perturbation]
kT = 3.0
kT_start_s = 10.0
fault_start_s = 20.0

[perturbation.alpha_fault]
kind = "loe"
kc = 0.0

[perturbation.beta_fault]
kind = "hard_over_min"
"#;

    #[test]
    fn scenario_full_example_parses() {
        let s = Scenario::from_toml_str(FULL).unwrap();
        assert_eq!(s.name, "full");
        assert_eq!(s.vehicle.burnout_mass_kg, 6000.0);
        assert!(!s.target.compute_reference);
        assert_eq!(s.target.target.unwrap().m_kg, 10_900.0);
        // Longitude is not a reference condition here, so its value is not range-checked.
        assert_eq!(s.target.reference_state.lon_deg, 999.0);
        assert_eq!(s.guidance.nodes, 16);
        assert_eq!(s.guidance.mode, GuidanceMode::Qp);
        assert_eq!(s.guidance.effort, Effort::Correction);
        assert_eq!(s.guidance.tolerances.v_mps, 0.1);
        assert_eq!(
            s.guidance.initial_guess,
            InitialGuess::Constant {
                alpha_deg: 0.0,
                beta_deg: -5.0,
                tf_s: 250.0
            }
        );
        assert_eq!(s.qp.max_iter, 10_000);
        assert_eq!(s.actuator.beta_max_deg, 20.0);
        let u0 = s.actuator.initial_deflection().unwrap();
        assert_eq!(u0[0], (-30.0_f64).to_radians());
        assert_eq!(u0[1], 5.0_f64.to_radians());
        assert_eq!(Scenario::default().actuator.initial_deflection(), None);
        assert_eq!(s.plant.deadline_ticks, 20);
        assert_eq!(s.perturbation.k_t, 3.0);
        assert_eq!(s.perturbation.alpha_fault, ActuatorFault::Loe { kc: 0.0 });
        assert_eq!(s.perturbation.beta_fault, ActuatorFault::HardOverMin);
        assert_eq!(s.primary(), [Condition::H, Condition::V, Condition::Gamma]);
        assert_eq!(s.secondary(), [Condition::Lat, Condition::Chi]);
        assert_eq!(
            s.reference_conditions(),
            [Condition::H, Condition::V, Condition::Gamma]
        );
        // It round-trips too, with the explicit target and tagged enums.
        assert_eq!(Scenario::from_toml_str(&s.to_toml_string()).unwrap(), s);
    }

    #[test]
    fn scenario_kt_090_example_file_parses() {
        let s = Scenario::from_toml_str(include_str!("../../scenarios/kT-0.90.toml")).unwrap();
        // The file writes out every default; only the name and kT differ.
        let expected = Scenario {
            name: "kT-0.90".to_string(),
            perturbation: PerturbationConfig {
                k_t: 0.90,
                ..PerturbationConfig::default()
            },
            ..Scenario::default()
        };
        assert_eq!(s, expected);
    }

    #[test]
    fn scenario_load_reads_a_file_and_reports_io_errors() {
        let dir = std::env::temp_dir().join(format!("scenario-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = dir.join("good.toml");
        std::fs::write(&good, "name = \"file\"\n[plant]\nrate_hz = 50\n").unwrap();
        let s = Scenario::load(&good).unwrap();
        assert_eq!(s.name, "file");
        assert_eq!(s.plant.rate_hz, 50);

        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "bogus = 1\n").unwrap();
        let e = Scenario::load(&bad).unwrap_err();
        assert_eq!(kind(&e), "Parse");
        assert!(e.to_string().contains("bad.toml") && e.to_string().contains("bogus"));

        let missing = dir.join("missing.toml");
        let e = Scenario::load(&missing).unwrap_err();
        assert_eq!(kind(&e), "Io");
        assert!(e.to_string().contains("missing.toml"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Reads one key of a state.
    type Read = fn(&StateDeg) -> f64;

    /// The seven keys of a state table, with a way to read each.
    const STATE_KEYS: [(&str, Read); 7] = [
        ("h_m", |s| s.h_m),
        ("lon_deg", |s| s.lon_deg),
        ("lat_deg", |s| s.lat_deg),
        ("v_mps", |s| s.v_mps),
        ("gamma_deg", |s| s.gamma_deg),
        ("chi_deg", |s| s.chi_deg),
        ("m_kg", |s| s.m_kg),
    ];

    /// Writes each key of a state table alone into `[header]` (with `prefix` before it) and
    /// checks, through `pick`, that it has the value written and every other key its
    /// `nominal` value.
    fn check_partial_state(
        prefix: &str,
        header: &str,
        nominal: StateDeg,
        pick: fn(&Scenario) -> StateDeg,
    ) {
        for (i, (key, _)) in STATE_KEYS.iter().enumerate() {
            // A value differing from the nominal one and valid for every key.
            let value = 1.25;
            let text = format!("{prefix}[{header}]\n{key} = {value}\n");
            let s = Scenario::from_toml_str(&text).unwrap_or_else(|e| panic!("{text}\n{e}"));
            let got = pick(&s);
            for (j, (other, read)) in STATE_KEYS.iter().enumerate() {
                let want = if i == j { value } else { read(&nominal) };
                assert_eq!(read(&got), want, "{header}.{other} with only {key} given");
            }
        }
    }

    #[test]
    fn scenario_state_tables_take_each_left_out_key_from_the_nominal_state() {
        // The burnout mass must stay below the initial mass, so give a small one.
        check_partial_state(
            "[vehicle]\nburnout_mass_kg = 1.0\n",
            "initial",
            NOMINAL_INITIAL,
            |s| s.initial,
        );
        check_partial_state("", "target.reference_state", NOMINAL_TARGET, |s| {
            s.target.reference_state
        });
        check_partial_state(
            "[target]\ncompute_reference = false\n",
            "target.target",
            NOMINAL_TARGET,
            |s| s.target.target.expect("explicit target given"),
        );
        // The issue's case: only the altitude.
        let s = Scenario::from_toml_str("[initial]\nh_m = 120000.0").unwrap();
        assert_eq!(
            s.initial,
            StateDeg {
                h_m: 120_000.0,
                ..NOMINAL_INITIAL
            }
        );
        // An empty state table is the nominal state.
        let s = Scenario::from_toml_str("[initial]\n[target.reference_state]\n").unwrap();
        assert_eq!(s, Scenario::default());
        // A value left in is still range-checked.
        let e = Scenario::from_toml_str("[initial]\nlat_deg = 95.0").unwrap_err();
        assert_eq!(e.field(), Some("initial.lat_deg"));
    }

    #[test]
    fn scenario_tagged_tables_take_their_own_keys_with_defaults() {
        let guess = |text: &str| {
            Scenario::from_toml_str(text)
                .unwrap_or_else(|e| panic!("{text}\n{e}"))
                .guidance
                .initial_guess
        };
        assert_eq!(
            guess("[guidance.initial_guess]\nkind = \"constant\"\nalpha_deg = 5.0\ntf_s = 45.0"),
            InitialGuess::Constant {
                alpha_deg: 5.0,
                beta_deg: 0.0,
                tf_s: 45.0
            }
        );
        assert_eq!(
            guess("[guidance.initial_guess]\nkind = \"constant\"\nbeta_deg = -2.0\ntf_s = 45.0"),
            InitialGuess::Constant {
                alpha_deg: 0.0,
                beta_deg: -2.0,
                tf_s: 45.0
            }
        );
        assert_eq!(
            guess("[guidance.initial_guess]\nkind = \"constant\"\ntf_s = 45.0"),
            InitialGuess::Constant {
                alpha_deg: 0.0,
                beta_deg: 0.0,
                tf_s: 45.0
            }
        );
        // kind left out: the default kind.
        assert_eq!(guess("[guidance.initial_guess]\n"), InitialGuess::Reference);
        let faults = |text: &str| {
            let p = Scenario::from_toml_str(text)
                .unwrap_or_else(|e| panic!("{text}\n{e}"))
                .perturbation;
            (p.alpha_fault, p.beta_fault)
        };
        assert_eq!(
            faults("[perturbation.alpha_fault]\n[perturbation.beta_fault]\n"),
            (ActuatorFault::None, ActuatorFault::None)
        );
        assert_eq!(
            faults(
                "[perturbation.alpha_fault]\nkind = \"loe\"\nkc = 0.5\n\
                 [perturbation.beta_fault]\nkind = \"lock_in_place\""
            ),
            (ActuatorFault::Loe { kc: 0.5 }, ActuatorFault::LockInPlace)
        );
    }

    #[test]
    fn scenario_key_of_another_kind_is_named_with_both_kinds() {
        let e = Scenario::from_toml_str("[perturbation.alpha_fault]\nkind = \"none\"\nkc = 0.5")
            .unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains(
                "perturbation.alpha_fault.kc does not apply to kind \"none\" (kind \"none\" \
                 takes no key besides kind; kc belongs to kind \"loe\")"
            ),
            "{m}"
        );
        // toml's position points at the table.
        assert!(m.contains("line 1"), "{m}");
        let e = Scenario::from_toml_str(
            "name = \"x\"\n[guidance.initial_guess]\nkind = \"reference\"\nalpha_deg = 0.0",
        )
        .unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains(
                "guidance.initial_guess.alpha_deg does not apply to kind \"reference\" \
                 (kind \"reference\" takes no key besides kind; alpha_deg belongs to kind \
                 \"constant\")"
            ) && m.contains("line 2"),
            "{m}"
        );
        // The types read on their own (not as a scenario table) name the bare key.
        let e = toml::from_str::<ActuatorFault>("kind = \"float\"\nkc = 1.0").unwrap_err();
        assert!(
            e.message()
                .starts_with("kc does not apply to kind \"float\""),
            "{e}"
        );
        let e = toml::from_str::<InitialGuess>("kind = \"constant\"").unwrap_err();
        assert_eq!(e.message(), "tf_s is required when kind = \"constant\"");
        assert_eq!(
            toml::from_str::<InitialGuess>("kind = \"constant\"\ntf_s = 1.0").unwrap(),
            InitialGuess::Constant {
                alpha_deg: 0.0,
                beta_deg: 0.0,
                tf_s: 1.0
            }
        );
    }

    #[test]
    fn every_guidance_mode_is_a_scenario_mode_and_round_trips() {
        // One mode type: each of its names is a valid `guidance.mode` and is written back.
        for &m in GuidanceMode::ALL {
            let s = Scenario::from_toml_str(&format!("[guidance]\nmode = \"{m}\"")).unwrap();
            assert_eq!(s.guidance.mode, m);
            assert_eq!(Scenario::from_toml_str(&s.to_toml_string()).unwrap(), s);
        }
    }

    #[test]
    fn conditions_are_parsed_on_load_and_written_by_name() {
        let s = Scenario::from_toml_str("[guidance]\nprimary = [\"V\", \"h\"]").unwrap();
        assert_eq!(s.primary(), [Condition::V, Condition::H]);
        assert!(s.to_toml_string().contains("primary = [\"V\", \"h\"]"));
        let e = Scenario::from_toml_str("[guidance]\nsecondary = [\"lon\", \"LON\"]").unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("guidance.secondary: unknown condition `LON`"),
            "{msg}"
        );
        assert!(msg.contains(&condition_names()), "{msg}");
    }
}
