"""Bring your own guidance to pmpc-cosim.

Write a function `law(state) -> Profile` and hand it to `run`; the package speaks the wire
protocol of docs/interface.md (iceoryx2 publish-subscribe, lockstep and real time):

    from pmpc_guidance import Reference, run
    ref = Reference.load(Run.from_env().out)
    run(lambda state: ref.profile, target=ref.target)
"""

from .guidance import Cycle, Guidance, State, command, now_ns, run
from .messages import (
    MAX_NODES,
    MESSAGES,
    MODE_LINEAR,
    MODE_QP,
    MODE_UNGUIDED,
    STATUS_CORRECTED,
    STATUS_GATE_SKIP,
    CycleReport,
    GuidanceCommand,
    StateSample,
    TickReport,
    layout,
)
from .profile import R_EARTH_M, Profile, Reference, radians_exact, state_deg
from .run import Run, RunError, fnv1a64

__all__ = [
    "Cycle", "Guidance", "State", "command", "now_ns", "run",
    "MAX_NODES", "MESSAGES", "MODE_LINEAR", "MODE_QP", "MODE_UNGUIDED",
    "STATUS_CORRECTED", "STATUS_GATE_SKIP",
    "CycleReport", "GuidanceCommand", "StateSample", "TickReport", "layout",
    "R_EARTH_M", "Profile", "Reference", "radians_exact", "state_deg",
    "Run", "RunError", "fnv1a64",
]
