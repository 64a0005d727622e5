"""The wire messages of pmpc-cosim as ctypes structures (docs/interface.md).

Each class mirrors the `#[repr(C)]` struct of the same name in `shared-types/src/messages/`
field by field, and `type_name()` returns the Rust type's pinned iceoryx2 type name, so
iceoryx2 accepts a Python port on a service the Rust processes opened (it compares the type
name, size and alignment). A layout change on either side fails the layout test instead of a
flight (`tests/tests/python_sdk.rs`).
"""

import ctypes

#: Entries of the state vector `x`: r, lon, lat, V, gamma, chi, mass.
NX = 7
#: Entries of a control: alpha, beta.
NU = 2
#: Most control nodes of one command's profile.
MAX_NODES = 64
#: Terminal conditions of a predicted miss: dh, dlon, dlat, dV, dgamma, dchi.
N_MISS = 6

# GuidanceMode codes (`GuidanceCommand.mode`).
MODE_UNGUIDED = 0
MODE_LINEAR = 1
MODE_QP = 2

# CycleStatus codes (`GuidanceCommand.status`, `CycleReport.status`).
STATUS_CORRECTED = 0
STATUS_GATE_SKIP = 1
STATUS_FALLBACK = 2
STATUS_INITIAL = 3
STATUS_COAST = 4

# FallbackReason codes (`CycleReport.fallback_reason`).
FALLBACK_NONE = 0

# DeadlineOutcome codes (`TickReport.deadline`).
DEADLINE_NOT_DUE = 0
DEADLINE_MET = 1
DEADLINE_MISSED = 2


class _Message(ctypes.Structure):
    """A wire message: `type_name()` is the pinned iceoryx2 type name of its Rust struct,
    the class's `TYPE_NAME`."""

    TYPE_NAME = ""

    @classmethod
    def type_name(cls) -> str:
        return cls.TYPE_NAME


class StateSample(_Message):
    """Plant -> guidance, monitor: the vehicle state at the end of one plant tick."""

    TYPE_NAME = "pmpc_cosim::StateSample::v1"

    _fields_ = [
        ("run_id", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("tick", ctypes.c_uint64),
        ("t_s", ctypes.c_double),
        ("x", ctypes.c_double * NX),
        ("accel_sensed", ctypes.c_double * 3),
        ("u_applied", ctypes.c_double * NU),
        ("applied_cmd_seq", ctypes.c_uint64),
        ("stamp_tick_start_ns", ctypes.c_uint64),
        ("stamp_published_ns", ctypes.c_uint64),
        ("engine_on", ctypes.c_uint8),
        ("last", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8 * 6),
    ]


class GuidanceCommand(_Message):
    """Guidance -> plant, monitor: a control profile, once per guidance cycle."""

    TYPE_NAME = "pmpc_cosim::GuidanceCommand::v1"

    _fields_ = [
        ("run_id", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("answers_tick", ctypes.c_uint64),
        ("t0_s", ctypes.c_double),
        ("tf_s", ctypes.c_double),
        ("node_t_s", ctypes.c_double * MAX_NODES),
        ("node_u", (ctypes.c_double * NU) * MAX_NODES),
        ("stamp_state_published_ns", ctypes.c_uint64),
        ("stamp_state_received_ns", ctypes.c_uint64),
        ("stamp_solve_start_ns", ctypes.c_uint64),
        ("stamp_solve_end_ns", ctypes.c_uint64),
        ("stamp_published_ns", ctypes.c_uint64),
        ("predict_ns", ctypes.c_uint64),
        ("linearize_ns", ctypes.c_uint64),
        ("solve_ns", ctypes.c_uint64),
        ("n_nodes", ctypes.c_uint32),
        ("mode", ctypes.c_uint8),
        ("status", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8 * 2),
    ]


class TickReport(_Message):
    """Plant -> monitor: timing and bookkeeping of one plant tick."""

    TYPE_NAME = "pmpc_cosim::TickReport::v1"

    _fields_ = [
        ("run_id", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("tick", ctypes.c_uint64),
        ("wake_lateness_ns", ctypes.c_int64),
        ("overrun_ns", ctypes.c_int64),
        ("applied_cmd_seq", ctypes.c_uint64),
        ("applied_answers_tick", ctypes.c_uint64),
        ("deadline_slack_ns", ctypes.c_int64),
        ("cmd_received_ns", ctypes.c_uint64),
        ("cmd_published_ns", ctypes.c_uint64),
        ("state_published_ns", ctypes.c_uint64),
        ("rejected_messages", ctypes.c_uint64),
        ("misses", ctypes.c_uint64),
        ("deadline", ctypes.c_uint8),
        ("saturated", ctypes.c_uint8),
        ("last", ctypes.c_uint8),
        ("_reserved", ctypes.c_uint8 * 5),
    ]


class CycleReport(_Message):
    """Guidance -> monitor: what one guidance cycle did (optional for a brought guidance)."""

    TYPE_NAME = "pmpc_cosim::CycleReport::v2"

    _fields_ = [
        ("run_id", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("answers_tick", ctypes.c_uint64),
        ("predicted_miss", ctypes.c_double * N_MISS),
        ("predicted_miss_after", ctypes.c_double * N_MISS),
        ("target", ctypes.c_double * NX),
        ("kt_est", ctypes.c_double),
        ("tf_s", ctypes.c_double),
        ("predict_ns", ctypes.c_uint64),
        ("linearize_ns", ctypes.c_uint64),
        ("solve_ns", ctypes.c_uint64),
        ("compute_ns", ctypes.c_uint64),
        ("rejected_messages", ctypes.c_uint64),
        ("corrections", ctypes.c_uint32),
        ("qp_iterations", ctypes.c_uint32),
        ("qp_active_rows", ctypes.c_uint32),
        ("status", ctypes.c_uint8),
        ("fallback_reason", ctypes.c_uint8),
        ("last", ctypes.c_uint8),
        ("secondary_pins", ctypes.c_uint8),
    ]


#: Every wire message, by its Rust name.
MESSAGES = {
    "StateSample": StateSample,
    "GuidanceCommand": GuidanceCommand,
    "TickReport": TickReport,
    "CycleReport": CycleReport,
}


def layout(cls) -> dict:
    """The layout of a message class: type name, size, alignment and each field's offset and
    size, as the layout test compares it with the Rust structs."""
    return {
        "type_name": cls.type_name(),
        "size": ctypes.sizeof(cls),
        "align": ctypes.alignment(cls),
        "fields": {
            name: {"offset": getattr(cls, name).offset, "size": getattr(cls, name).size}
            for name, _ in cls._fields_
        },
    }
