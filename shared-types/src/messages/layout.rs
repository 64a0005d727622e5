//! The wire messages' layouts as the Rust compiler lays them out: type name, size,
//! alignment and every field's offset and size, in declaration order. The interface
//! document and the Python SDK's ctypes structures are checked against this one table.

use core::mem::{align_of, offset_of, size_of, size_of_val};

use iceoryx2::prelude::ZeroCopySend;

use super::{CycleReport, GuidanceCommand, StateSample, TickReport};

/// One field of a wire message as the compiler lays it out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldLayout {
    /// The field's name in the Rust struct.
    pub name: &'static str,
    /// Its offset from the start of the message, in bytes.
    pub offset: usize,
    /// Its size, in bytes.
    pub size: usize,
}

/// One wire message as the compiler lays it out.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireLayout {
    /// The short name of the Rust struct (`StateSample`, ...).
    pub name: &'static str,
    /// The pinned iceoryx2 type name (`pmpc_cosim::<Name>::v1`).
    pub type_name: &'static str,
    /// `size_of` the struct.
    pub size: usize,
    /// `align_of` the struct.
    pub align: usize,
    /// Every field, in declaration order (which is memory order: the structs are `repr(C)`).
    pub fields: Vec<FieldLayout>,
}

/// The layout of `$t` with its fields `$f` (each field's size from a zeroed value).
macro_rules! layout {
    ($t:ident; $($f:ident),+ $(,)?) => {{
        let z = <$t>::zeroed();
        WireLayout {
            name: stringify!($t),
            // SAFETY: `type_name` only returns the pinned name.
            type_name: unsafe { <$t as ZeroCopySend>::type_name() },
            size: size_of::<$t>(),
            align: align_of::<$t>(),
            fields: vec![$(FieldLayout {
                name: stringify!($f),
                offset: offset_of!($t, $f),
                size: size_of_val(&z.$f),
            }),+],
        }
    }};
}

/// The four wire messages' layouts, in the order the interface document lists them.
///
/// The field lists are written out here (Rust cannot enumerate a struct's fields); a field
/// added to a message and not here is caught by the interface document's test, whose tables
/// must cover each struct without gaps.
pub fn wire_layouts() -> Vec<WireLayout> {
    vec![
        layout!(StateSample; run_id, seq, tick, t_s, x, accel_sensed, u_applied,
            applied_cmd_seq, stamp_tick_start_ns, stamp_published_ns, engine_on, last,
            _reserved),
        layout!(GuidanceCommand; run_id, seq, answers_tick, t0_s, tf_s, node_t_s, node_u,
            stamp_state_published_ns, stamp_state_received_ns, stamp_solve_start_ns,
            stamp_solve_end_ns, stamp_published_ns, predict_ns, linearize_ns, solve_ns,
            n_nodes, mode, status, _reserved),
        layout!(TickReport; run_id, seq, tick, wake_lateness_ns, overrun_ns,
            applied_cmd_seq, applied_answers_tick, deadline_slack_ns, cmd_received_ns,
            cmd_published_ns, state_published_ns, rejected_messages, misses, deadline,
            saturated, last, _reserved),
        layout!(CycleReport; run_id, seq, answers_tick, predicted_miss,
            predicted_miss_after, target, kt_est, tf_s, predict_ns, linearize_ns,
            solve_ns, compute_ns, rejected_messages, corrections, qp_iterations,
            qp_active_rows, status, fallback_reason, last, secondary_pins),
    ]
}
