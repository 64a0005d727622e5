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

#[macro_use]
mod validate;
use validate::*;
mod codes;
pub use codes::*;
mod state_sample;
pub use state_sample::*;
mod command;
pub use command::*;
mod tick_report;
pub use tick_report::*;
mod cycle_report;
pub use cycle_report::*;
#[cfg(feature = "ipc")]
mod layout;
#[cfg(feature = "ipc")]
pub use layout::{FieldLayout, WireLayout, wire_layouts};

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
mod tests;
