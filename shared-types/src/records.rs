//! The typed records of a run folder's files, one type per file, used by the process that
//! writes the file and by every reader (the launcher's tables, comparisons and plots), so a
//! renamed or retyped field is a compile error on one side or a read error naming the file
//! and the field on the other, never a silent 0.
//!
//! | file | record | writer |
//! | --- | --- | --- |
//! | `plant.json` | [`PlantRecord`] | the plant (`plant::process::run_plant`) |
//! | `guidance.json` | [`GuidanceRecord`] | the guidance (`guidance::process::run_guidance`) |
//! | `reference.json` | [`ReferenceRecord`] | the guidance (`guidance::report::reference_json`) |
//! | `cosim.json` | [`CosimRecord`] | the launcher |
//! | `trajectory.csv` | [`TrajectoryRow`], header [`TRAJECTORY_HEADER`] | the plant |
//! | `ticks.csv` | [`TickRow`], header [`TICKS_HEADER`] | the plant |
//! | `commands.csv` | [`CommandRow`], header [`COMMANDS_HEADER`] | the guidance |
//!
//! `summary.json` is the monitor's `monitor::summary::Summary` (the monitor library is pure,
//! so its readers depend on it directly). Every JSON record carries `schema`, its version: a
//! change that renames, removes or retypes a field raises it. The CSV writers keep their own
//! allocation-free rows (the plant writes in its tick loop); the headers here are the one
//! definition both sides use, and the tests check that a written row parses back.
//!
//! Pure: serde only (the CSV rows are read with the `csv` crate by the launcher).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::state::{State, StateDeg};

/// Why a run-folder record could not be read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The file is not the record: serde's message names the missing or mistyped field, with
    /// its line and column.
    #[error("{}: {message}", file.display())]
    Json {
        /// The file.
        file: PathBuf,
        /// serde_json's message (field, line, column).
        message: String,
    },
}

impl RecordError {
    /// Whether the file does not exist (a flight that stopped before writing it).
    pub fn is_not_found(&self) -> bool {
        matches!(self, RecordError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }
}

/// Writes `contents` to `path` atomically: a temporary file beside it (`<name>.tmp`), then a
/// rename, so a reader never sees a half-written record (every JSON record of a run folder
/// is written this way).
pub fn write_atomic(path: &Path, contents: &str) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    std::fs::write(&tmp, contents)?;
    std::fs::rename(&tmp, path)
}

/// Reads a JSON record from `path`; the error names the file and, for a bad record, the field.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, RecordError> {
    let text = std::fs::read_to_string(path).map_err(|source| RecordError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    from_json(path, &text)
}

/// Parses a JSON record read from `path` (named in the error).
pub fn from_json<T: DeserializeOwned>(path: &Path, text: &str) -> Result<T, RecordError> {
    serde_json::from_str(text).map_err(|e| RecordError::Json {
        file: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The schema version and the reader ([`read_json`]) of the JSON record type `$record`,
/// stored in a run folder as `$file`: `json_record!(PlantRecord, "plant.json", schema 1);`.
#[macro_export]
macro_rules! json_record {
    ($record:ident, $file:literal, schema $schema:literal) => {
        impl $record {
            #[doc = concat!("Schema version of `", $file, "`.")]
            pub const SCHEMA: u32 = $schema;

            #[doc = concat!(
                "Reads `", $file, "`; the error names the file and a missing or mistyped field."
            )]
            pub fn read(
                path: &::std::path::Path,
            ) -> ::std::result::Result<$record, $crate::records::RecordError> {
                $crate::records::read_json(path)
            }
        }
    };
}

/// `plant.json`: what the plant reports at the end of its flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlantRecord {
    /// Schema version ([`PlantRecord::SCHEMA`]).
    pub schema: u32,
    /// Ticks flown.
    pub ticks: u64,
    /// Deadline misses counted by the plant (the authority on misses).
    pub deadline_misses: u64,
    /// Messages rejected.
    pub rejected_messages: u64,
    /// Ticks with a saturated actuator.
    pub saturated_ticks: u64,
    /// Engine cut-off time, s.
    pub cutoff_s: f64,
    /// Final state.
    pub final_state: StateDeg,
    /// Whether the flight reached cut-off.
    pub complete: bool,
    /// Why the flight stopped before cut-off (a signal, a lost peer, an error); `None` when
    /// complete.
    pub stop_reason: Option<String>,
    /// Real-time options the OS refused.
    pub refused_options: Vec<String>,
    /// Lockstep only: due ticks flown on the previous profile without waiting because no
    /// live guidance node was left (the guidance process died); 0 in real time, where a dead
    /// guidance shows as deadline misses only.
    pub guidance_gone_ticks: u64,
    /// Lockstep only: the first tick at which the plant found the guidance gone.
    pub guidance_gone_at_tick: Option<u64>,
    /// Lockstep only: times a guidance node came back (a restarted guidance) after the plant
    /// had found it gone.
    pub guidance_rejoined: u64,
}

json_record!(PlantRecord, "plant.json", schema 1);

/// `guidance.json`: what the guidance saw in one run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GuidanceRecord {
    /// Schema version ([`GuidanceRecord::SCHEMA`]).
    pub schema: u32,
    /// Whether this guidance saw the flight to its last state.
    pub complete: bool,
    /// Why it stopped before the last state (a signal, the plant gone, an error).
    pub stop_reason: Option<String>,
    /// The tick of the first state this guidance received (> 0: it joined a flight under
    /// way, e.g. restarted by the launcher).
    pub first_state_tick: Option<u64>,
    /// The tick its first command answered.
    pub first_answered_tick: Option<u64>,
    /// Cycles run.
    pub cycles: u64,
    /// Corrections accepted.
    pub corrections: u64,
    /// Cycles that fell back.
    pub fallbacks: u64,
    /// States rejected.
    pub rejected: u64,
    /// Actuator faults the guidance detected, in the order it detected them (absent in a
    /// file written before fault detection was recorded: none).
    #[serde(default)]
    pub actuator_faults: Vec<DetectedFaultRecord>,
}

/// `best.json`: the offline best-achievable solve of a flight or a scenario (`guidance
/// best`): the best terminal miss any guidance could still reach from the start (the fault,
/// a thrust change during the burn, the later of the two, else t = 0) with perfect knowledge
/// of the perturbation and the actuator's bounds, ranked as the gate ranks misses (every
/// primary condition met first, then the secondary miss; else the primary miss).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestRecord {
    /// Schema version ([`BestRecord::SCHEMA`]).
    pub schema: u32,
    /// Time the solve starts from, s.
    pub from_s: f64,
    /// What it starts after, for a sentence: `a float of alpha at t = 20.0 s`, or
    /// `t = 0` when it starts at the beginning.
    pub after: String,
    /// The best terminal errors, `achieved - target`, report units (`dm_kg`: the cut-off mass
    /// against the target's).
    pub errors: crate::state::TerminalErrors,
    /// The primary miss in gate tolerances (2-norm).
    pub primary_miss: f64,
    /// The same for the reference flown open loop from `from_s`.
    pub open_loop_miss: f64,
    /// Corrections the solve made.
    pub corrections: u32,
    /// The best cut-off, s.
    pub tf_s: f64,
    /// The state it starts from: `this flight's state` (the flight's own state and actuator
    /// positions at `from_s`) or `the reference flown open loop` (the scenario alone).
    #[serde(default)]
    pub start: String,
    /// Which candidate won: a start and how it was corrected, or `the flight itself: no
    /// better profile found`.
    #[serde(default)]
    pub candidate: String,
    /// Every primary condition within its tolerance.
    #[serde(default)]
    pub primary_met: bool,
    /// The secondary miss in gate tolerances (the largest; 0 without one).
    #[serde(default)]
    pub secondary_miss: f64,
    /// The solve's convergence tolerance, gate tolerances: it stops when no correction gains
    /// more than this (or `convergence_relative` of the quantity) in the quantity it lowers;
    /// the flight is a candidate, so it beats its best by no more than this.
    #[serde(default)]
    pub convergence_tolerance: f64,
    /// The solve's relative convergence tolerance (a fraction of the quantity it lowers).
    #[serde(default)]
    pub convergence_relative: f64,
    /// The winning start stopped on that tolerance (not at its correction limit).
    #[serde(default)]
    pub converged: bool,
    /// What the flight could have reached had it flown the reference open loop until
    /// `from_s` (the solve from the reference state; absent when the start is t = 0, where
    /// the two are the same).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub had_it_flown_the_reference: Option<ReferenceBest>,
}

/// The solve from the state reached by flying the reference open loop until the start
/// (`best.json` `had_it_flown_the_reference`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceBest {
    /// Time the solve starts from, s.
    pub from_s: f64,
    /// What it starts after.
    pub after: String,
    /// The best terminal errors, `achieved - target`, report units.
    pub errors: crate::state::TerminalErrors,
    /// The primary miss in gate tolerances (2-norm).
    pub primary_miss: f64,
    /// The secondary miss in gate tolerances.
    pub secondary_miss: f64,
    /// Every primary condition within its tolerance.
    pub primary_met: bool,
    /// The primary miss of the reference flown on from there.
    pub open_loop_miss: f64,
    /// The best cut-off, s.
    pub tf_s: f64,
    /// Which candidate won.
    pub candidate: String,
}

json_record!(BestRecord, "best.json", schema 2);

/// One actuator fault the guidance detected, and the model it flew the axis with
/// from then on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectedFaultRecord {
    /// `alpha` or `beta`.
    pub axis: String,
    /// Time of the state at which it was detected, s.
    pub detected_at_s: f64,
    /// `held` (lock in place), `float` or `hard-over`.
    pub model: String,
    /// The angle the model holds or drives the axis to, deg.
    pub angle_deg: f64,
}

json_record!(GuidanceRecord, "guidance.json", schema 1);

impl GuidanceRecord {
    /// The record of a guidance that has seen nothing yet (this schema, every count 0).
    pub fn new() -> GuidanceRecord {
        GuidanceRecord {
            schema: GuidanceRecord::SCHEMA,
            ..GuidanceRecord::default()
        }
    }
}

/// `reference.json`'s target (the reference's end state) in report units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct ReferenceTarget {
    /// Altitude, m.
    pub h_m: f64,
    /// Longitude, deg.
    pub lon_deg: f64,
    /// Latitude, deg.
    pub lat_deg: f64,
    /// Speed, m/s.
    pub V_mps: f64,
    /// Flight-path angle, deg.
    pub gamma_deg: f64,
    /// Heading, deg.
    pub chi_deg: f64,
    /// Planned cut-off mass, kg.
    pub m_kg: f64,
}

impl ReferenceTarget {
    /// The target state `d` in report units.
    pub fn from_deg(d: &StateDeg) -> ReferenceTarget {
        ReferenceTarget {
            h_m: d.h_m,
            lon_deg: d.lon_deg,
            lat_deg: d.lat_deg,
            V_mps: d.v_mps,
            gamma_deg: d.gamma_deg,
            chi_deg: d.chi_deg,
            m_kg: d.m_kg,
        }
    }

    /// The target as the SI/radian state vector (what a guidance steers to).
    pub fn to_state(&self) -> State {
        StateDeg {
            h_m: self.h_m,
            lon_deg: self.lon_deg,
            lat_deg: self.lat_deg,
            v_mps: self.V_mps,
            gamma_deg: self.gamma_deg,
            chi_deg: self.chi_deg,
            m_kg: self.m_kg,
        }
        .to_state()
    }
}

/// A node of a control profile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceNode {
    /// Node time, s.
    pub t_s: f64,
    /// Alpha, deg.
    pub alpha_deg: f64,
    /// Beta, deg.
    pub beta_deg: f64,
    /// Alpha, rad: the value the guidance holds (its degrees are rounded, so a profile
    /// flown from them would not be bit-identical). 0 in files written without it.
    #[serde(default)]
    pub alpha_rad: f64,
    /// Beta, rad (as `alpha_rad`).
    #[serde(default)]
    pub beta_rad: f64,
}

terminal_struct! {
    /// One convergence row: signed errors `achieved - target` after a correction.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    pub struct ConvergenceRow {
        /// Correction index (0 = the initial guess).
        pub correction: usize,
        ..terminal_errors,
        /// Cut-off of the profile, s.
        pub tf_s: f64,
    }
}

/// One sample of an iterate's predicted trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceSample {
    /// Time, s.
    pub t_s: f64,
    /// Altitude, m.
    pub h_m: f64,
    /// Alpha, deg.
    pub alpha_deg: f64,
    /// Beta, deg.
    pub beta_deg: f64,
}

/// A profile of the reference generator's iteration (the guess, then each correction).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Iterate {
    /// Correction index (0 = the initial guess).
    pub correction: usize,
    /// Cut-off, s.
    pub tf_s: f64,
    /// Node values.
    pub nodes: Vec<ReferenceNode>,
    /// The trajectory it flies from the initial state (nominal thrust), every 0.5 s; empty
    /// when it could not be flown.
    #[serde(default)]
    pub samples: Vec<ReferenceSample>,
}

/// `reference.json`: the nominal reference, its convergence and its iterates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceRecord {
    /// Schema version ([`ReferenceRecord::SCHEMA`]).
    pub schema: u32,
    /// The nominal target (the reference's end state).
    pub target: ReferenceTarget,
    /// Reference cut-off, s.
    pub tf_s: f64,
    /// The reference profile's nodes.
    pub nodes: Vec<ReferenceNode>,
    /// Convergence from the initial guess (paper Table 8 form).
    pub convergence: Vec<ConvergenceRow>,
    /// The profiles of the iteration (paper Figs. 9-10); the plots only, so optional.
    #[serde(default)]
    pub iterates: Vec<Iterate>,
    /// Why the reference is computed, not taken from the paper (for people; optional).
    #[serde(default)]
    pub note: String,
}

json_record!(ReferenceRecord, "reference.json", schema 1);

/// How one process of a `cosim run` ended (`cosim.json` `processes`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessEnding {
    // Fields in alphabetical order: the file was first written from a sorted JSON map.
    /// How its earlier instances died (a restarted process).
    pub earlier_deaths: Vec<String>,
    /// How its last instance ended, in words.
    pub ended: String,
    /// `plant`, `guidance` or `monitor`.
    pub name: String,
}

/// `cosim.json`: the launcher's record of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CosimRecord {
    // Fields in alphabetical order: the file was first written from a sorted JSON map.
    /// `cosim run`'s exit status.
    pub exit_status: u8,
    /// What the exit status means.
    pub meaning: String,
    /// A lone `cosim run`'s wall time in each of its phases (absent from a campaign
    /// worker's flights, which share their processes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phases_s: Option<RunPhases>,
    /// How each process ended.
    pub processes: Vec<ProcessEnding>,
    /// Restarts of each restartable process (guidance, monitor).
    pub restarts: BTreeMap<String, u32>,
    /// Schema version ([`CosimRecord::SCHEMA`]).
    pub schema: u32,
}

json_record!(CosimRecord, "cosim.json", schema 1);

/// Where a lone `cosim run`'s wall time went (`cosim.json` `phases_s`): seconds on the
/// monotonic clock, one after the other, so that they add up to `total` (less the few
/// microseconds between two phases). A phase that did not happen is 0.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RunPhases {
    // Fields in the order the phases happen (`prepare` has a part on each side of the
    // reference check: the run id's owner is checked before it, the folder emptied after).
    /// The scenario resolved, the run id drawn and its owner checked, the stale files of a
    /// dead run with the same id removed, the run folder emptied, `scenario.toml` written.
    pub prepare: f64,
    /// `guidance reference` run on the scenario: a reference that cannot be computed is
    /// bad input, found before anything is started or written.
    pub reference_check: f64,
    /// The monitor started, until its subscriptions are open (`monitor.ready`).
    pub monitor_start: f64,
    /// The guidance started, until its ports are open and its reference is computed and
    /// written (`reference.json`).
    pub guidance_start: f64,
    /// The plant started, until the launcher saw it exit: the flight.
    pub flight: f64,
    /// After the plant's exit, until every process has exited (the monitor drained and
    /// wrote its files) and their output is relayed.
    pub finish: f64,
    /// The run's iceoryx2 files removed.
    pub cleanup: f64,
    /// `guidance best` after a guided flight that missed a condition, and the verdict's
    /// reasons read from the records.
    pub best: f64,
    /// The SVG plots (0 with `--no-plots`).
    pub plots: f64,
    /// The whole `cosim run`, from its start until `cosim.json` is written.
    pub total: f64,
}

/// Header of `trajectory.csv` (deterministic columns only: two lockstep runs give identical
/// files); the columns of [`TrajectoryRow`].
pub const TRAJECTORY_HEADER: &str = "tick,t_s,h_m,lon_deg,lat_deg,v_mps,gamma_deg,chi_deg,m_kg,alpha_deg,beta_deg,cmd_seq,cmd_answers_tick,last";

/// Header of `ticks.csv` (wall-clock timing of each tick; not deterministic); the columns of
/// [`TickRow`].
pub const TICKS_HEADER: &str =
    "tick,wake_lateness_ns,overrun_ns,deadline,deadline_slack_ns,cmd_seq,saturated";

/// Header of `commands.csv`; the columns of [`CommandRow`].
pub const COMMANDS_HEADER: &str = "seq,answers_tick,t_s,status,fallback_reason,corrections,tf_s,kt_est,miss_h_m,miss_lon_deg,miss_lat_deg,miss_V_mps,miss_gamma_deg,miss_chi_deg,after_h_m,after_lon_deg,after_V_mps,predict_ns,linearize_ns,solve_ns,qp_iterations,max_node_deg,nodes_beyond_bounds,nodes_at_bounds,qp_active_rows,secondary_pins,alpha_model,alpha_model_deg,beta_model,beta_model_deg";

terminal_struct! {
    /// A row of `trajectory.csv`: one state sample the plant published.
    #[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
    pub struct TrajectoryRow {
        /// Plant tick.
        pub tick: u64,
        /// Time, s.
        pub t_s: f64,
        ..terminal,
        /// Mass, kg.
        pub m_kg: f64,
        /// Applied pitch control angle alpha, deg.
        pub alpha_deg: f64,
        /// Applied yaw control angle beta, deg.
        pub beta_deg: f64,
        /// Sequence number of the command applied.
        pub cmd_seq: u64,
        /// The tick that command answers (0 before the first).
        pub cmd_answers_tick: u64,
        /// 1 on the final sample.
        pub last: u8,
    }
}

/// A row of `ticks.csv`: the timing of one plant tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TickRow {
    /// Plant tick.
    pub tick: u64,
    /// How late the plant woke for the tick, ns.
    pub wake_lateness_ns: i64,
    /// How far the tick's work ran past its period, ns.
    pub overrun_ns: i64,
    /// 0: no deadline due; 1: met; 2: missed.
    pub deadline: u8,
    /// Slack of the due command, ns (negative: late).
    pub deadline_slack_ns: i64,
    /// Sequence number of the command applied.
    pub cmd_seq: u64,
    /// 1 when an actuator was saturated.
    pub saturated: u8,
}

/// A row of `commands.csv`: one guidance cycle. The last eight columns came later; a file
/// without them reads as `None`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct CommandRow {
    /// Command sequence number.
    pub seq: u64,
    /// The plant tick it answers.
    pub answers_tick: u64,
    /// Time of the state it answers, s.
    pub t_s: f64,
    /// Cycle status (messages' `CycleReport::status`).
    pub status: u8,
    /// Fallback reason code.
    pub fallback_reason: u8,
    /// Corrections accepted in the cycle.
    pub corrections: u32,
    /// Predicted cut-off, s.
    pub tf_s: f64,
    /// Thrust factor estimate.
    pub kt_est: f64,
    /// Predicted altitude miss, m.
    pub miss_h_m: f64,
    /// Predicted longitude miss, deg.
    pub miss_lon_deg: f64,
    /// Predicted latitude miss, deg.
    pub miss_lat_deg: f64,
    /// Predicted speed miss, m/s.
    pub miss_V_mps: f64,
    /// Predicted flight-path angle miss, deg.
    pub miss_gamma_deg: f64,
    /// Predicted heading miss, deg.
    pub miss_chi_deg: f64,
    /// Altitude miss after the correction, m.
    pub after_h_m: f64,
    /// Longitude miss after the correction, deg.
    pub after_lon_deg: f64,
    /// Speed miss after the correction, m/s.
    pub after_V_mps: f64,
    /// Prediction time, ns.
    pub predict_ns: u64,
    /// Linearisation time, ns.
    pub linearize_ns: u64,
    /// Solve time, ns.
    pub solve_ns: u64,
    /// QP iterations.
    pub qp_iterations: u32,
    /// Largest commanded node angle |alpha| or |beta|, deg.
    pub max_node_deg: f64,
    /// Node values beyond the bounds.
    #[serde(default)]
    pub nodes_beyond_bounds: Option<u64>,
    /// Node values on a bound.
    #[serde(default)]
    pub nodes_at_bounds: Option<u64>,
    /// Active QP rows.
    #[serde(default)]
    pub qp_active_rows: Option<u32>,
    /// Command values the secondary step pinned at a bound, and changes at the rate limit.
    #[serde(default)]
    pub secondary_pins: Option<u32>,
    /// How the guidance predicts alpha to fly in this cycle: `follows` (the command, with the
    /// effectiveness estimate), or after a detected fault `held`, `float` or `hard-over`.
    #[serde(default)]
    pub alpha_model: Option<String>,
    /// The angle alpha's fault model holds or drives it to, deg (empty for `follows`).
    #[serde(default)]
    pub alpha_model_deg: Option<f64>,
    /// Beta's model, as `alpha_model`.
    #[serde(default)]
    pub beta_model: Option<String>,
    /// Beta's model angle, deg, as `alpha_model_deg`.
    #[serde(default)]
    pub beta_model_deg: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> PlantRecord {
        PlantRecord {
            schema: PlantRecord::SCHEMA,
            ticks: 4600,
            deadline_misses: 0,
            rejected_messages: 0,
            saturated_ticks: 12,
            cutoff_s: 46.0,
            final_state: StateDeg {
                h_m: 144_000.0,
                lon_deg: 2.4,
                lat_deg: 2.04,
                v_mps: 6733.0,
                gamma_deg: 3.4,
                chi_deg: -0.1,
                m_kg: 10_800.0,
            },
            complete: true,
            stop_reason: None,
            refused_options: vec![],
            guidance_gone_ticks: 0,
            guidance_gone_at_tick: None,
            guidance_rejoined: 0,
        }
    }

    #[test]
    fn a_reference_target_gives_back_its_state() {
        let x = crate::scenario::NOMINAL_INITIAL.to_state();
        let back = ReferenceTarget::from_deg(&StateDeg::from_state(&x)).to_state();
        for (a, b) in x.iter().zip(back.iter()) {
            assert!(
                (a - b).abs() <= 1e-9 * a.abs().max(1.0),
                "{x} against {back}"
            );
        }
    }

    #[test]
    fn records_round_trip() {
        let p = plant();
        let text = serde_json::to_string_pretty(&p).unwrap();
        assert!(text.contains("\"schema\": 1"), "{text}");
        assert_eq!(
            from_json::<PlantRecord>(Path::new("plant.json"), &text).unwrap(),
            p
        );
        let c = CosimRecord {
            exit_status: 4,
            meaning: "m".into(),
            phases_s: Some(RunPhases {
                flight: 0.25,
                total: 0.5,
                ..RunPhases::default()
            }),
            processes: vec![ProcessEnding {
                earlier_deaths: vec!["killed".into()],
                ended: "exit 0".into(),
                name: "guidance".into(),
            }],
            restarts: BTreeMap::from([("guidance".to_string(), 1)]),
            schema: CosimRecord::SCHEMA,
        };
        let text = serde_json::to_string(&c).unwrap();
        assert_eq!(
            from_json::<CosimRecord>(Path::new("cosim.json"), &text).unwrap(),
            c
        );
    }

    #[test]
    fn a_missing_or_mistyped_field_names_the_file_and_the_field() {
        let mut v = serde_json::to_value(plant()).unwrap();
        v.as_object_mut().unwrap().remove("deadline_misses");
        let e = from_json::<PlantRecord>(Path::new("run/plant.json"), &v.to_string()).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("run/plant.json: "), "{msg}");
        assert!(msg.contains("missing field `deadline_misses`"), "{msg}");

        let mut v = serde_json::to_value(plant()).unwrap();
        v["ticks"] = serde_json::json!("many");
        let e = from_json::<PlantRecord>(Path::new("plant.json"), &v.to_string()).unwrap_err();
        assert!(matches!(&e, RecordError::Json { file, .. } if file == Path::new("plant.json")));
        assert!(
            e.to_string().contains("invalid type: string \"many\""),
            "{e}"
        );

        let e = GuidanceRecord::read(Path::new("/nonexistent/guidance.json")).unwrap_err();
        assert!(e.is_not_found(), "{e:?}");
        assert!(e.to_string().contains("/nonexistent/guidance.json"), "{e}");
    }

    #[test]
    fn a_record_without_its_schema_is_refused() {
        let e = from_json::<GuidanceRecord>(
            Path::new("guidance.json"),
            r#"{"complete":true,"stop_reason":null,"first_state_tick":0,"first_answered_tick":0,
                "cycles":1,"corrections":0,"fallbacks":0,"rejected":0}"#,
        )
        .unwrap_err();
        assert!(e.to_string().contains("missing field `schema`"), "{e}");
    }
}
