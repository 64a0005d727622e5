//! Wire messages exchanged over iceoryx2 shared memory by the plant, guidance and monitor.
//!
//! Every message is a `#[repr(C)]`, fixed-size, pointer-free plain struct deriving
//! [`ZeroCopySend`] with a pinned, versioned iceoryx2 type name
//! (`pmpc_cosim::<Name>::v1`). iceoryx2 compares the type name, size and alignment when a
//! process opens a service, so a process built with a different layout fails to connect
//! (`IncompatibleTypes`) instead of reading garbage. Any layout change must bump the `v1`
//! suffix; the `const` size assertions at the bottom of this file catch accidental changes.
//! The `ZeroCopySend` derive comes with the crate's `ipc` feature only: the guidance and plant
//! libraries use the messages as plain structs and build without iceoryx2; the processes,
//! which send them, enable the feature.
//!
//! Conventions used by all messages:
//!
//! * `run_id` is [`RunId::hash`](crate::service::RunId::hash), the FNV-1a hash of the run id
//!   string. Receivers drop messages of another run.
//! * `seq` counts messages of one publisher, starting at 0 and incremented by one per message.
//! * All `*_ns` stamps are `CLOCK_MONOTONIC` nanoseconds as `u64`. `CLOCK_MONOTONIC` is
//!   system-wide on Linux, so stamps taken in different processes are comparable. A stamp of
//!   0 means "not available".
//! * Explicit `_reserved` bytes make the layout free of implicit padding; they are always 0.
//! * Booleans are `u8`: 0 = false, 1 = true; any other value is rejected by the validators.

use core::fmt;
use core::str::FromStr;

#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::state::{NU, NX};

/// Maximum number of control nodes in one [`GuidanceCommand`] profile.
pub const MAX_NODES: usize = 64;

/// Number of terminal conditions in a predicted miss: dh, dlon, dlat, dV, dgamma, dchi.
pub const N_MISS: usize = 6;

/// Tolerance (s) used when checking that the node times lie inside `[t0_s, tf_s]`, so a node
/// grid computed as `t0 + i * dt` that overshoots `tf` by rounding is still accepted.
pub const NODE_TIME_TOL_S: f64 = 1e-9;

// The v1 wire layout is pinned to a 7-element state and a 2-element control.
const _: () = assert!(NX == 7 && NU == 2);

/// Why a received message was rejected by a validator.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum RejectReason {
    /// The message belongs to another run.
    #[error("message of another run (run_id {got:#018x}, expected {expected:#018x})")]
    WrongRun {
        /// The run id hash this process runs under.
        expected: u64,
        /// The run id hash carried by the message.
        got: u64,
    },
    /// A used floating point field is NaN or infinite.
    #[error("non-finite value in field `{field}`")]
    NonFinite {
        /// Name of the offending field.
        field: &'static str,
    },
    /// `n_nodes` is outside `2..=MAX_NODES`.
    #[error("node count {n} outside 2..={MAX_NODES}")]
    NodeCount {
        /// The received node count.
        n: u32,
    },
    /// The horizon is empty or reversed: `t0_s >= tf_s`.
    #[error("empty or reversed horizon: t0 {t0_s} s >= tf {tf_s} s")]
    Horizon {
        /// Horizon start, s.
        t0_s: f64,
        /// Commanded cut-off time, s.
        tf_s: f64,
    },
    /// Node times are not strictly increasing at `index` (`node_t_s[index] <= node_t_s[index-1]`).
    #[error("node times not strictly increasing at node {index}")]
    NodeOrder {
        /// Index of the first offending node.
        index: usize,
    },
    /// A node time lies outside `[t0_s, tf_s]`.
    #[error("node {index} at {t_s} s outside the horizon [{t0_s}, {tf_s}] s")]
    NodeOutsideHorizon {
        /// Index of the offending node.
        index: usize,
        /// The node time, s.
        t_s: f64,
        /// Horizon start, s.
        t0_s: f64,
        /// Commanded cut-off time, s.
        tf_s: f64,
    },
    /// An enum-coded `u8` field carries an unknown value.
    #[error("invalid value {value} in field `{field}`")]
    InvalidCode {
        /// Name of the offending field.
        field: &'static str,
        /// The raw value.
        value: u8,
    },
}

/// Defines a wire message: `#[repr(C)]`, `Copy`, the `ZeroCopySend` derive with its pinned
/// iceoryx2 type name (with the `ipc` feature), and `Default` as the all-zero message.
macro_rules! wire_message {
    ($(#[$m:meta])* pub struct $name:ident: $type_name:tt { $($body:tt)* }) => {
        $(#[$m])*
        #[repr(C)]
        #[derive(Debug, Clone, Copy, PartialEq)]
        #[cfg_attr(feature = "ipc", derive(ZeroCopySend), type_name($type_name))]
        pub struct $name { $($body)* }

        impl Default for $name {
            fn default() -> Self {
                Self::zeroed()
            }
        }
    };
}

// ---------------------------------------------------------------------------------------------
// Enums carried as u8
// ---------------------------------------------------------------------------------------------

/// Declares an enum carried as a `u8` on the wire: `#[repr(u8)]`, its wire codes the declaration
/// order from 0, its lower-case names (serde, logs, configuration files), `ALL`, `as_u8`,
/// `from_u8` (rejecting an unknown code as [`RejectReason::InvalidCode`] in field `$field`),
/// `name`, `From<$ty> for u8`, `TryFrom<u8>`, `Display` and `FromStr`.
macro_rules! u8_enum {
    (
        $(#[$m:meta])*
        pub enum $ty:ident: $field:literal {
            $($(#[$vm:meta])* $variant:ident => $name:literal,)+
        }
    ) => {
        $(#[$m])*
        #[repr(u8)]
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum $ty {
            $($(#[$vm])* $variant,)+
        }

        impl $ty {
            /// All variants, in wire-code order.
            pub const ALL: &'static [$ty] = &[$($ty::$variant),+];

            /// The wire code.
            pub const fn as_u8(self) -> u8 {
                self as u8
            }

            /// Decodes a wire code.
            pub fn from_u8(value: u8) -> Result<Self, RejectReason> {
                $(if value == $ty::$variant as u8 {
                    return Ok($ty::$variant);
                })+
                Err(RejectReason::InvalidCode { field: $field, value })
            }

            /// Lower-case name, as used in logs and configuration files.
            pub const fn name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),+
                }
            }
        }

        impl From<$ty> for u8 {
            fn from(value: $ty) -> u8 {
                value as u8
            }
        }

        impl TryFrom<u8> for $ty {
            type Error = RejectReason;
            fn try_from(value: u8) -> Result<Self, RejectReason> {
                $ty::from_u8(value)
            }
        }

        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        impl FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, String> {
                $ty::ALL
                    .iter()
                    .copied()
                    .find(|v| v.name() == s)
                    .ok_or_else(|| {
                        let names: Vec<&str> = $ty::ALL.iter().map(|v| v.name()).collect();
                        format!(
                            "unknown {} `{s}`, expected one of: {}",
                            $field,
                            names.join(", ")
                        )
                    })
            }
        }
    };
}

u8_enum! {
    /// Guidance law that produced a [`GuidanceCommand`] (`GuidanceCommand::mode`).
    pub enum GuidanceMode: "mode" {
        /// Open loop: the nominal profile is flown without corrections.
        Unguided => "unguided",
        /// Linearised correction solved as a linear system.
        Linear => "linear",
        /// Linearised correction solved as a quadratic program.
        Qp => "qp",
        /// Powered explicit guidance (UPFG's linear-tangent steering), the baseline law.
        Peg => "peg",
    }
}

impl GuidanceMode {
    /// Parses a `--mode` flag's value (one parser for every command line).
    pub fn parse_flag(s: &str) -> Result<GuidanceMode, String> {
        s.parse()
            .map_err(|_| "allowed linear, qp, peg or unguided".to_string())
    }
}

u8_enum! {
    /// Outcome of one guidance cycle (`GuidanceCommand::status`, `CycleReport::status`).
    pub enum CycleStatus: "status" {
        /// The profile was corrected in this cycle.
        Corrected => "corrected",
        /// The predicted miss was inside the tolerance gate; the profile was kept.
        GateSkip => "gate_skip",
        /// The solver failed; the previous profile was kept (see [`FallbackReason`]).
        Fallback => "fallback",
        /// The first profile of the run.
        Initial => "initial",
        /// Too close to cut-off to correct; the profile was kept.
        Coast => "coast",
    }
}

u8_enum! {
    /// Why a guidance cycle fell back to the previous profile (`CycleReport::fallback_reason`).
    pub enum FallbackReason: "fallback_reason" {
        /// No fallback happened.
        None => "none",
        /// The linear system / sensitivity matrix was singular.
        Singular => "singular",
        /// The QP solver returned a non-success status.
        SolverStatus => "solver_status",
        /// The solve exceeded its time limit.
        TimeLimit => "time_limit",
        /// The corrected profile predicted a larger miss than the previous one.
        MissGrew => "miss_grew",
        /// A prediction or the solution contained NaN or infinity.
        NonFinite => "non_finite",
    }
}

u8_enum! {
    /// Whether the plant met the deadline of the command due in a tick (`TickReport::deadline`).
    pub enum DeadlineOutcome: "deadline" {
        /// No command was due in this tick.
        NotDue => "not_due",
        /// The due command arrived before its deadline.
        Met => "met",
        /// The due command arrived late or not at all.
        Missed => "missed",
    }
}

// ---------------------------------------------------------------------------------------------
// Validation helpers
// ---------------------------------------------------------------------------------------------

fn check_run(expected: u64, got: u64) -> Result<(), RejectReason> {
    if expected == got {
        Ok(())
    } else {
        Err(RejectReason::WrongRun { expected, got })
    }
}

fn check_finite(field: &'static str, values: &[f64]) -> Result<(), RejectReason> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(RejectReason::NonFinite { field })
    }
}

/// Checks that each `(field, value)` flag is 0 or 1, in order.
fn check_flags(flags: &[(&'static str, u8)]) -> Result<(), RejectReason> {
    match flags.iter().find(|&&(_, value)| value > 1) {
        None => Ok(()),
        Some(&(field, value)) => Err(RejectReason::InvalidCode { field, value }),
    }
}

/// Defines accessors decoding u8-coded fields: `field(&self) -> Result<Enum, RejectReason>`.
macro_rules! decoded_codes {
    ($($field:ident: $ty:ident),+) => {
        $(
            #[doc = concat!("Decoded [`", stringify!($ty), "`].")]
            pub fn $field(&self) -> Result<$ty, RejectReason> {
                $ty::from_u8(self.$field)
            }
        )+
    };
}

// ---------------------------------------------------------------------------------------------
// StateSample
// ---------------------------------------------------------------------------------------------

wire_message! {
    /// Plant → guidance, monitor: the vehicle state at the end of one plant tick (service
    /// [`STATE`](crate::service::STATE)), published every tick (100 Hz by default).
    pub struct StateSample: "pmpc_cosim::StateSample::v1" {
        /// Run id hash ([`RunId::hash`](crate::service::RunId::hash)).
        pub run_id: u64,
        /// Message sequence number of the plant's state publisher, from 0.
        pub seq: u64,
        /// Plant tick index; simulated time is `tick * dt`.
        pub tick: u64,
        /// Simulated time of this state, s (`tick * dt`, stored for convenience).
        pub t_s: f64,
        /// State: `[r_m (m, radius from the Earth's center), lon_rad (rad), lat_rad (rad),
        /// v_mps (m/s), gamma_rad (rad, flight-path angle), chi_rad (rad, heading), mass_kg (kg)]`,
        /// indexed by [`crate::state::R`] .. [`crate::state::MASS`].
        pub x: [f64; NX],
        /// Sensed (non-gravitational) acceleration in the velocity frame
        /// `[e_V, e_gamma, e_chi]`, m/s^2.
        pub accel_sensed: [f64; 3],
        /// The measured deflection `[alpha, beta]` at the end of this tick, rad: what the
        /// actuator chain (`crate::actuator`: faults, bounds, rate limit) flies. At tick 0 the
        /// initial deflection: the scenario's `actuator.initial_*_deg`, or, without them, 0 in
        /// the first send and the start-up command's deflection once the plant has taken it. The
        /// guidance's prediction starts the actuator here.
        pub u_applied: [f64; NU],
        /// `seq` of the [`GuidanceCommand`] whose profile was flown in this tick (0 before the
        /// first command; check `TickReport::applied_answers_tick` to tell them apart).
        pub applied_cmd_seq: u64,
        /// CLOCK_MONOTONIC ns at the start of the tick that produced this state.
        pub stamp_tick_start_ns: u64,
        /// CLOCK_MONOTONIC ns immediately before the sample was sent.
        pub stamp_published_ns: u64,
        /// 1 if the engine was burning during this tick, 0 otherwise.
        pub engine_on: u8,
        /// 1 = final sample at cut-off: the flight is over and no more states follow.
        pub last: u8,
        /// Always 0.
        pub _reserved: [u8; 6],
    }
}

impl StateSample {
    /// An all-zero sample (run id 0, invalid for any real run).
    pub const fn zeroed() -> Self {
        StateSample {
            run_id: 0,
            seq: 0,
            tick: 0,
            t_s: 0.0,
            x: [0.0; NX],
            accel_sensed: [0.0; 3],
            u_applied: [0.0; NU],
            applied_cmd_seq: 0,
            stamp_tick_start_ns: 0,
            stamp_published_ns: 0,
            engine_on: 0,
            last: 0,
            _reserved: [0; 6],
        }
    }

    /// The state as a nalgebra vector.
    pub fn state(&self) -> crate::state::State {
        crate::state::State::from_column_slice(&self.x)
    }

    /// Whether this is the final sample of the flight.
    pub fn is_last(&self) -> bool {
        self.last != 0
    }

    /// Checks that the sample belongs to `run_id`, every float is finite and the flags are
    /// 0 or 1.
    pub fn is_valid(&self, run_id: u64) -> Result<(), RejectReason> {
        check_run(run_id, self.run_id)?;
        check_finite("t_s", &[self.t_s])?;
        check_finite("x", &self.x)?;
        check_finite("accel_sensed", &self.accel_sensed)?;
        check_finite("u_applied", &self.u_applied)?;
        check_flags(&[("engine_on", self.engine_on), ("last", self.last)])?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// GuidanceCommand
// ---------------------------------------------------------------------------------------------

wire_message! {
    /// Guidance → plant, monitor: a control profile (service [`COMMAND`](crate::service::COMMAND)),
    /// published once per guidance cycle.
    ///
    /// The profile is `n_nodes` nodes `(node_t_s[i], node_u[i])`, `t0_s <= node_t_s[0] < ... <
    /// node_t_s[n-1] <= tf_s`; entries at index `>= n_nodes` are unused and should be 0.
    pub struct GuidanceCommand: "pmpc_cosim::GuidanceCommand::v1" {
        /// Run id hash ([`RunId::hash`](crate::service::RunId::hash)).
        pub run_id: u64,
        /// Message sequence number of the guidance's command publisher, from 0.
        pub seq: u64,
        /// `tick` of the [`StateSample`] this command was computed from.
        pub answers_tick: u64,
        /// Horizon start (simulated time), s.
        pub t0_s: f64,
        /// Commanded engine cut-off time (simulated time), s.
        pub tf_s: f64,
        /// Node times (simulated time), s; the first `n_nodes` are used.
        pub node_t_s: [f64; MAX_NODES],
        /// Node controls `[alpha, beta]`, rad; the first `n_nodes` are used.
        pub node_u: [[f64; NU]; MAX_NODES],
        /// `stamp_published_ns` of the answered [`StateSample`] (copied), CLOCK_MONOTONIC ns.
        pub stamp_state_published_ns: u64,
        /// When the guidance received the answered state, CLOCK_MONOTONIC ns.
        pub stamp_state_received_ns: u64,
        /// When the guidance started computing this command, CLOCK_MONOTONIC ns.
        pub stamp_solve_start_ns: u64,
        /// When the guidance finished computing this command, CLOCK_MONOTONIC ns.
        pub stamp_solve_end_ns: u64,
        /// Immediately before this command was sent, CLOCK_MONOTONIC ns.
        pub stamp_published_ns: u64,
        /// Time spent predicting the terminal state, ns.
        pub predict_ns: u64,
        /// Time spent linearising (sensitivities), ns.
        pub linearize_ns: u64,
        /// Time spent in the linear / QP solver, ns.
        pub solve_ns: u64,
        /// Number of used nodes, `2..=MAX_NODES`.
        pub n_nodes: u32,
        /// [`GuidanceMode`] code.
        pub mode: u8,
        /// [`CycleStatus`] code.
        pub status: u8,
        /// Always 0.
        pub _reserved: [u8; 2],
    }
}

impl GuidanceCommand {
    /// An all-zero command (run id 0, no nodes: invalid).
    pub const fn zeroed() -> Self {
        GuidanceCommand {
            run_id: 0,
            seq: 0,
            answers_tick: 0,
            t0_s: 0.0,
            tf_s: 0.0,
            node_t_s: [0.0; MAX_NODES],
            node_u: [[0.0; NU]; MAX_NODES],
            stamp_state_published_ns: 0,
            stamp_state_received_ns: 0,
            stamp_solve_start_ns: 0,
            stamp_solve_end_ns: 0,
            stamp_published_ns: 0,
            predict_ns: 0,
            linearize_ns: 0,
            solve_ns: 0,
            n_nodes: 0,
            mode: 0,
            status: 0,
            _reserved: [0; 2],
        }
    }

    /// Number of used nodes, clamped to `MAX_NODES` (so slicing never panics).
    pub fn used_nodes(&self) -> usize {
        (self.n_nodes as usize).min(MAX_NODES)
    }

    /// The used node times, s.
    pub fn node_times(&self) -> &[f64] {
        &self.node_t_s[..self.used_nodes()]
    }

    /// The used node controls `[alpha, beta]`, rad.
    pub fn node_controls(&self) -> &[[f64; NU]] {
        &self.node_u[..self.used_nodes()]
    }

    /// Stores a profile: sets `t0_s`, `tf_s`, `n_nodes`, the used nodes, and zeroes the unused
    /// ones. Fails (leaving `self` unchanged) when the lengths differ or exceed `MAX_NODES`;
    /// the content itself is checked by [`GuidanceCommand::is_valid`].
    pub fn set_profile(
        &mut self,
        t0_s: f64,
        tf_s: f64,
        node_t_s: &[f64],
        node_u: &[[f64; NU]],
    ) -> Result<(), RejectReason> {
        let n = node_t_s.len();
        if n != node_u.len() || n > MAX_NODES {
            return Err(RejectReason::NodeCount {
                n: u32::try_from(n.max(node_u.len())).unwrap_or(u32::MAX),
            });
        }
        self.t0_s = t0_s;
        self.tf_s = tf_s;
        self.n_nodes = n as u32;
        self.node_t_s = [0.0; MAX_NODES];
        self.node_u = [[0.0; NU]; MAX_NODES];
        self.node_t_s[..n].copy_from_slice(node_t_s);
        self.node_u[..n].copy_from_slice(node_u);
        Ok(())
    }

    decoded_codes!(mode: GuidanceMode, status: CycleStatus);

    /// Checks the command before the plant may fly it: run id, known mode and status codes,
    /// `n_nodes` in `2..=MAX_NODES`, all used values finite, `t0_s < tf_s`, node times
    /// strictly increasing and inside `[t0_s, tf_s]` (with [`NODE_TIME_TOL_S`]).
    pub fn is_valid(&self, run_id: u64) -> Result<(), RejectReason> {
        check_run(run_id, self.run_id)?;
        self.mode()?;
        self.status()?;
        if !(2..=MAX_NODES as u32).contains(&self.n_nodes) {
            return Err(RejectReason::NodeCount { n: self.n_nodes });
        }
        check_finite("t0_s", &[self.t0_s])?;
        check_finite("tf_s", &[self.tf_s])?;
        if self.t0_s >= self.tf_s {
            return Err(RejectReason::Horizon {
                t0_s: self.t0_s,
                tf_s: self.tf_s,
            });
        }
        let times = self.node_times();
        check_finite("node_t_s", times)?;
        check_finite("node_u", self.node_controls().as_flattened())?;
        for (index, &t_s) in times.iter().enumerate() {
            if t_s < self.t0_s - NODE_TIME_TOL_S || t_s > self.tf_s + NODE_TIME_TOL_S {
                return Err(RejectReason::NodeOutsideHorizon {
                    index,
                    t_s,
                    t0_s: self.t0_s,
                    tf_s: self.tf_s,
                });
            }
            if index > 0 && t_s <= times[index - 1] {
                return Err(RejectReason::NodeOrder { index });
            }
        }
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// TickReport
// ---------------------------------------------------------------------------------------------

wire_message! {
    /// Plant → monitor: timing and bookkeeping of one plant tick (service
    /// [`TICK_REPORT`](crate::service::TICK_REPORT)), published every tick.
    pub struct TickReport: "pmpc_cosim::TickReport::v1" {
        /// Run id hash ([`RunId::hash`](crate::service::RunId::hash)).
        pub run_id: u64,
        /// Message sequence number of the plant's tick-report publisher, from 0.
        pub seq: u64,
        /// Plant tick index (same as the `StateSample::tick` of this tick).
        pub tick: u64,
        /// Actual wake-up time minus scheduled tick start, ns (negative = woke early).
        pub wake_lateness_ns: i64,
        /// How far the tick's work ran past its period, ns (0 if it finished in time).
        pub overrun_ns: i64,
        /// `seq` of the command flown in this tick (0 before the first command).
        pub applied_cmd_seq: u64,
        /// `answers_tick` of the command flown in this tick (0 before the first command).
        pub applied_answers_tick: u64,
        /// Deadline slack of the command due in this tick, ns: in real time the tick's instant
        /// less the command's publish stamp (negative exactly when missed; for a command not
        /// held yet, how late it is so far); in lockstep 0 when met, -1 when missed; 0 when
        /// `deadline` is not-due.
        pub deadline_slack_ns: i64,
        /// When the plant took the applied command from its subscriber, CLOCK_MONOTONIC ns
        /// (0 before the first command).
        pub cmd_received_ns: u64,
        /// `stamp_published_ns` of the applied command, CLOCK_MONOTONIC ns.
        pub cmd_published_ns: u64,
        /// `stamp_published_ns` of the state the applied command answered, CLOCK_MONOTONIC ns.
        pub state_published_ns: u64,
        /// Cumulative count of received messages the plant rejected (invalid or another run).
        pub rejected_messages: u64,
        /// Cumulative count of missed command deadlines.
        pub misses: u64,
        /// [`DeadlineOutcome`] code: 0 = no command due this tick, 1 = met, 2 = missed.
        pub deadline: u8,
        /// 1 if a control hit its magnitude or rate limit in this tick, 0 otherwise.
        pub saturated: u8,
        /// 1 = report of the final tick (cut-off), no more reports follow.
        pub last: u8,
        /// Always 0.
        pub _reserved: [u8; 5],
    }
}

impl TickReport {
    /// An all-zero report.
    pub const fn zeroed() -> Self {
        TickReport {
            run_id: 0,
            seq: 0,
            tick: 0,
            wake_lateness_ns: 0,
            overrun_ns: 0,
            applied_cmd_seq: 0,
            applied_answers_tick: 0,
            deadline_slack_ns: 0,
            cmd_received_ns: 0,
            cmd_published_ns: 0,
            state_published_ns: 0,
            rejected_messages: 0,
            misses: 0,
            deadline: 0,
            saturated: 0,
            last: 0,
            _reserved: [0; 5],
        }
    }

    decoded_codes!(deadline: DeadlineOutcome);

    /// Checks the run id and the enum/flag codes.
    pub fn is_valid(&self, run_id: u64) -> Result<(), RejectReason> {
        check_run(run_id, self.run_id)?;
        self.deadline()?;
        check_flags(&[("saturated", self.saturated), ("last", self.last)])?;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// CycleReport
// ---------------------------------------------------------------------------------------------

wire_message! {
    /// Guidance → monitor: what one guidance cycle did (service
    /// [`CYCLE_REPORT`](crate::service::CYCLE_REPORT)), published once per cycle right after the
    /// [`GuidanceCommand`].
    ///
    /// Miss vectors are `[dh_m (m), dlon_rad (rad), dlat_rad (rad), dV_mps (m/s), dgamma_rad (rad),
    /// dchi_rad (rad)]`, predicted terminal state minus target.
    pub struct CycleReport: "pmpc_cosim::CycleReport::v2" {
        /// Run id hash ([`RunId::hash`](crate::service::RunId::hash)).
        pub run_id: u64,
        /// Message sequence number of the guidance's cycle-report publisher, from 0.
        pub seq: u64,
        /// `tick` of the [`StateSample`] this cycle answered.
        pub answers_tick: u64,
        /// Predicted terminal miss before the correction (layout in the type docs).
        pub predicted_miss: [f64; N_MISS],
        /// Predicted terminal miss after the correction (equal to `predicted_miss` when the
        /// profile was kept).
        pub predicted_miss_after: [f64; N_MISS],
        /// The target terminal state, same layout and units as [`StateSample::x`].
        pub target: [f64; NX],
        /// Guidance's current estimate of the thrust scale `kT` (dimensionless, 1 = nominal).
        pub kt_est: f64,
        /// Commanded cut-off time after this cycle (simulated time), s.
        pub tf_s: f64,
        /// Time spent predicting, ns.
        pub predict_ns: u64,
        /// Time spent linearising, ns.
        pub linearize_ns: u64,
        /// Time spent in the solver, ns.
        pub solve_ns: u64,
        /// Total compute time of the cycle (state received to command ready), ns.
        pub compute_ns: u64,
        /// Cumulative count of received messages the guidance rejected.
        pub rejected_messages: u64,
        /// Number of profile corrections computed in this cycle (0 when the profile was kept).
        pub corrections: u32,
        /// QP solver iterations in this cycle (0 when no QP was solved).
        pub qp_iterations: u32,
        /// Inequality rows (bounds, rates, dtf) active in the cycle's last QP (0 in linear mode):
        /// whether the bounds shaped the step.
        pub qp_active_rows: u32,
        /// [`CycleStatus`] code.
        pub status: u8,
        /// [`FallbackReason`] code (0 = none).
        pub fallback_reason: u8,
        /// 1 = final report: the guidance saw the last state and stops.
        pub last: u8,
        /// Linear mode: command values (nodes, horizon ends, midpoints between nodes) that the
        /// cycle's secondary step pinned just inside an actuator bound (0 in QP mode): whether
        /// the bounds shaped the secondary pursuit.
        pub secondary_pins: u8,
    }
}

impl CycleReport {
    /// An all-zero report.
    pub const fn zeroed() -> Self {
        CycleReport {
            run_id: 0,
            seq: 0,
            answers_tick: 0,
            predicted_miss: [0.0; N_MISS],
            predicted_miss_after: [0.0; N_MISS],
            target: [0.0; NX],
            kt_est: 0.0,
            tf_s: 0.0,
            predict_ns: 0,
            linearize_ns: 0,
            solve_ns: 0,
            compute_ns: 0,
            rejected_messages: 0,
            corrections: 0,
            qp_iterations: 0,
            qp_active_rows: 0,
            status: 0,
            fallback_reason: 0,
            last: 0,
            secondary_pins: 0,
        }
    }

    decoded_codes!(status: CycleStatus, fallback_reason: FallbackReason);

    /// Checks the run id, the codes and that every float is finite.
    pub fn is_valid(&self, run_id: u64) -> Result<(), RejectReason> {
        check_run(run_id, self.run_id)?;
        self.status()?;
        self.fallback_reason()?;
        check_flags(&[("last", self.last)])?;
        check_finite("predicted_miss", &self.predicted_miss)?;
        check_finite("predicted_miss_after", &self.predicted_miss_after)?;
        check_finite("target", &self.target)?;
        check_finite("kt_est", &[self.kt_est])?;
        check_finite("tf_s", &[self.tf_s])?;
        Ok(())
    }
}

// Pin the v1 layouts: no implicit padding, sizes as documented. A change here is a wire
// format change and must bump the `::v1` type names.
const _: () = {
    use core::mem::{align_of, size_of};
    assert!(size_of::<StateSample>() == 160 && align_of::<StateSample>() == 8);
    assert!(size_of::<GuidanceCommand>() == 1648 && align_of::<GuidanceCommand>() == 8);
    assert!(size_of::<TickReport>() == 112 && align_of::<TickReport>() == 8);
    assert!(size_of::<CycleReport>() == 248 && align_of::<CycleReport>() == 8);
};

#[cfg(test)]
mod tests {
    use super::*;

    const RUN: u64 = 0x1234_5678_9abc_def0;

    fn valid_state() -> StateSample {
        StateSample {
            run_id: RUN,
            seq: 3,
            tick: 3,
            t_s: 0.03,
            x: [6.378e6, 0.1, 0.2, 300.0, 1.5, 0.3, 30_000.0],
            engine_on: 1,
            ..StateSample::zeroed()
        }
    }

    fn valid_command(n: usize) -> GuidanceCommand {
        let mut c = GuidanceCommand {
            run_id: RUN,
            mode: GuidanceMode::Qp.as_u8(),
            status: CycleStatus::Corrected.as_u8(),
            ..GuidanceCommand::zeroed()
        };
        let (t0, tf) = (10.0, 130.0);
        let dt = (tf - t0) / (n - 1) as f64;
        let t: Vec<f64> = (0..n).map(|i| t0 + i as f64 * dt).collect();
        let u: Vec<[f64; 2]> = (0..n).map(|i| [0.01 * i as f64, -0.001]).collect();
        c.set_profile(t0, tf, &t, &u).unwrap();
        c
    }

    #[test]
    fn state_valid() {
        assert_eq!(valid_state().is_valid(RUN), Ok(()));
    }

    #[test]
    fn state_wrong_run() {
        assert_eq!(
            valid_state().is_valid(RUN + 1),
            Err(RejectReason::WrongRun {
                expected: RUN + 1,
                got: RUN
            })
        );
    }

    #[test]
    fn state_nan_and_inf() {
        let mut s = valid_state();
        s.x[3] = f64::NAN;
        assert_eq!(s.is_valid(RUN), Err(RejectReason::NonFinite { field: "x" }));
        let mut s = valid_state();
        s.accel_sensed[1] = f64::INFINITY;
        assert_eq!(
            s.is_valid(RUN),
            Err(RejectReason::NonFinite {
                field: "accel_sensed"
            })
        );
        let mut s = valid_state();
        s.u_applied[0] = f64::NEG_INFINITY;
        assert!(matches!(
            s.is_valid(RUN),
            Err(RejectReason::NonFinite { field: "u_applied" })
        ));
        let mut s = valid_state();
        s.t_s = f64::NAN;
        assert!(s.is_valid(RUN).is_err());
    }

    #[test]
    fn state_bad_flag() {
        let mut s = valid_state();
        s.last = 2;
        assert_eq!(
            s.is_valid(RUN),
            Err(RejectReason::InvalidCode {
                field: "last",
                value: 2
            })
        );
    }

    #[test]
    fn zeroed_state_rejected_for_real_run() {
        assert!(StateSample::zeroed().is_valid(RUN).is_err());
    }

    #[test]
    fn command_valid_min_and_max_nodes() {
        assert_eq!(valid_command(2).is_valid(RUN), Ok(()));
        assert_eq!(valid_command(MAX_NODES).is_valid(RUN), Ok(()));
        assert_eq!(valid_command(7).node_times().len(), 7);
    }

    #[test]
    fn command_wrong_run() {
        assert!(matches!(
            valid_command(5).is_valid(7),
            Err(RejectReason::WrongRun { expected: 7, .. })
        ));
    }

    #[test]
    fn command_empty_horizon() {
        for n in [0u32, 1] {
            let mut c = valid_command(5);
            c.n_nodes = n;
            assert_eq!(c.is_valid(RUN), Err(RejectReason::NodeCount { n }));
        }
        let mut c = valid_command(5);
        c.n_nodes = MAX_NODES as u32 + 1;
        assert!(matches!(
            c.is_valid(RUN),
            Err(RejectReason::NodeCount { .. })
        ));
        // Garbage node counts never make the accessors panic.
        c.n_nodes = u32::MAX;
        assert_eq!(c.node_times().len(), MAX_NODES);
        // t0 == tf is an empty horizon too.
        let mut c = valid_command(5);
        c.tf_s = c.t0_s;
        assert!(matches!(c.is_valid(RUN), Err(RejectReason::Horizon { .. })));
    }

    #[test]
    fn command_reversed_horizon() {
        let mut c = valid_command(5);
        core::mem::swap(&mut c.t0_s, &mut c.tf_s);
        assert!(matches!(c.is_valid(RUN), Err(RejectReason::Horizon { .. })));
    }

    #[test]
    fn command_nodes_not_increasing() {
        let mut c = valid_command(5);
        c.node_t_s[3] = c.node_t_s[2];
        assert_eq!(c.is_valid(RUN), Err(RejectReason::NodeOrder { index: 3 }));
        let mut c = valid_command(5);
        c.node_t_s.swap(1, 2);
        assert_eq!(c.is_valid(RUN), Err(RejectReason::NodeOrder { index: 2 }));
    }

    #[test]
    fn command_node_outside_horizon() {
        let mut c = valid_command(5);
        c.node_t_s[4] = c.tf_s + 1.0;
        assert!(matches!(
            c.is_valid(RUN),
            Err(RejectReason::NodeOutsideHorizon { index: 4, .. })
        ));
        let mut c = valid_command(5);
        c.node_t_s[0] = c.t0_s - 1.0;
        assert!(matches!(
            c.is_valid(RUN),
            Err(RejectReason::NodeOutsideHorizon { index: 0, .. })
        ));
        // Rounding-size overshoot is tolerated.
        let mut c = valid_command(5);
        c.node_t_s[4] = c.tf_s + 1e-12;
        assert_eq!(c.is_valid(RUN), Ok(()));
    }

    #[test]
    fn command_nan_anywhere_used() {
        let mut c = valid_command(5);
        c.node_u[2][1] = f64::NAN;
        assert_eq!(
            c.is_valid(RUN),
            Err(RejectReason::NonFinite { field: "node_u" })
        );
        let mut c = valid_command(5);
        c.node_t_s[1] = f64::NAN;
        assert_eq!(
            c.is_valid(RUN),
            Err(RejectReason::NonFinite { field: "node_t_s" })
        );
        let mut c = valid_command(5);
        c.tf_s = f64::NAN;
        assert_eq!(
            c.is_valid(RUN),
            Err(RejectReason::NonFinite { field: "tf_s" })
        );
        let mut c = valid_command(5);
        c.t0_s = f64::INFINITY;
        assert_eq!(
            c.is_valid(RUN),
            Err(RejectReason::NonFinite { field: "t0_s" })
        );
        // Unused slots are not inspected.
        let mut c = valid_command(5);
        c.node_u[10][0] = f64::NAN;
        c.node_t_s[10] = f64::NAN;
        assert_eq!(c.is_valid(RUN), Ok(()));
    }

    #[test]
    fn command_bad_codes() {
        let mut c = valid_command(5);
        c.mode = 9;
        assert_eq!(
            c.is_valid(RUN),
            Err(RejectReason::InvalidCode {
                field: "mode",
                value: 9
            })
        );
        let mut c = valid_command(5);
        c.status = 5;
        assert!(matches!(
            c.is_valid(RUN),
            Err(RejectReason::InvalidCode {
                field: "status",
                ..
            })
        ));
    }

    #[test]
    fn set_profile_rejects_bad_lengths() {
        let mut c = valid_command(5);
        let before = c;
        assert!(c.set_profile(0.0, 1.0, &[0.0, 1.0], &[[0.0; 2]]).is_err());
        assert!(
            c.set_profile(0.0, 1.0, &[0.0; MAX_NODES + 1], &[[0.0; 2]; MAX_NODES + 1])
                .is_err()
        );
        assert_eq!(c, before);
    }

    #[test]
    fn reports_validate() {
        let t = TickReport {
            run_id: RUN,
            deadline: DeadlineOutcome::Missed.as_u8(),
            ..TickReport::zeroed()
        };
        assert_eq!(t.is_valid(RUN), Ok(()));
        assert!(TickReport { deadline: 3, ..t }.is_valid(RUN).is_err());
        assert!(t.is_valid(RUN ^ 1).is_err());

        let c = CycleReport {
            run_id: RUN,
            status: CycleStatus::Fallback.as_u8(),
            fallback_reason: FallbackReason::TimeLimit.as_u8(),
            kt_est: 1.0,
            ..CycleReport::zeroed()
        };
        assert_eq!(c.is_valid(RUN), Ok(()));
        let mut bad = c;
        bad.predicted_miss[0] = f64::NAN;
        assert!(bad.is_valid(RUN).is_err());
        assert!(
            CycleReport {
                fallback_reason: 6,
                ..c
            }
            .is_valid(RUN)
            .is_err()
        );
    }

    #[test]
    fn enum_round_trips() {
        for &m in GuidanceMode::ALL {
            assert_eq!(GuidanceMode::try_from(u8::from(m)), Ok(m));
            assert_eq!(m.name().parse::<GuidanceMode>(), Ok(m));
        }
        for &s in CycleStatus::ALL {
            assert_eq!(CycleStatus::from_u8(s.as_u8()), Ok(s));
            assert_eq!(s.to_string().parse::<CycleStatus>(), Ok(s));
        }
        for &r in FallbackReason::ALL {
            assert_eq!(FallbackReason::from_u8(r.as_u8()), Ok(r));
        }
        for &d in DeadlineOutcome::ALL {
            assert_eq!(DeadlineOutcome::from_u8(d.as_u8()), Ok(d));
        }
        assert_eq!(GuidanceMode::Unguided as u8, 0);
        assert_eq!(GuidanceMode::Linear as u8, 1);
        assert_eq!(GuidanceMode::Qp as u8, 2);
        assert_eq!(CycleStatus::Coast as u8, 4);
        assert_eq!(FallbackReason::NonFinite as u8, 5);
        assert_eq!(DeadlineOutcome::Missed as u8, 2);
        assert!("fast".parse::<GuidanceMode>().is_err());
        assert!(GuidanceMode::from_u8(4).is_err());
    }

    #[cfg(feature = "ipc")]
    #[test]
    fn pinned_type_names() {
        use iceoryx2::prelude::ZeroCopySend;
        // SAFETY: `type_name` only returns the pinned name.
        let names = unsafe {
            [
                <StateSample as ZeroCopySend>::type_name(),
                <GuidanceCommand as ZeroCopySend>::type_name(),
                <TickReport as ZeroCopySend>::type_name(),
                <CycleReport as ZeroCopySend>::type_name(),
            ]
        };
        assert_eq!(
            names,
            [
                "pmpc_cosim::StateSample::v1",
                "pmpc_cosim::GuidanceCommand::v1",
                "pmpc_cosim::TickReport::v1",
                "pmpc_cosim::CycleReport::v2",
            ]
        );
    }
}
