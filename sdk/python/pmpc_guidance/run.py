"""The identity of a run, as `cosim run --guidance-exec` hands it to a brought guidance.

Every value comes from an environment variable (docs/interface.md, "Starting a brought
guidance"); a guidance started by hand sets them itself. The plant's timing (rate, period,
deadline) defaults to the run's `scenario.toml` when its variable is missing.
"""

import dataclasses
import os
import re

try:  # Python >= 3.11
    import tomllib as _toml
except ImportError:  # pragma: no cover - older Pythons read the timing from the variables
    _toml = None

RUN_ID_RE = re.compile(r"^[a-z0-9][a-z0-9-]{0,31}$")


class RunError(Exception):
    """A missing or malformed run variable: the guidance cannot join the run."""


def fnv1a64(data: bytes) -> int:
    """64-bit FNV-1a hash: a run id's hash is the `run_id` field of every message."""
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def default_root() -> str:
    """The iceoryx2 root of this user's runs: `/tmp/iceoryx2-<effective uid>/`."""
    return f"/tmp/iceoryx2-{os.geteuid()}/"


@dataclasses.dataclass(frozen=True)
class Run:
    """One run's identity and timing."""

    run_id: str
    root: str
    out: str
    scenario: str
    clock: str
    rate_hz: int
    period_ticks: int
    deadline_ticks: int
    timeout_s: float

    @property
    def hash(self) -> int:
        """The `run_id` field every message of this run carries."""
        return fnv1a64(self.run_id.encode())

    @property
    def prefix(self) -> str:
        """iceoryx2's global prefix of the run's resources."""
        return f"pmpc_{self.run_id}_"

    @property
    def dt_s(self) -> float:
        """The plant tick, s."""
        return 1.0 / self.rate_hz

    @classmethod
    def from_env(cls, env=None) -> "Run":
        """Reads the run from the `PMPC_*` variables (see docs/interface.md)."""
        env = os.environ if env is None else env

        def need(name):
            v = env.get(name, "")
            if not v:
                raise RunError(f"{name} is not set (cosim run --guidance-exec sets it)")
            return v

        run_id = need("PMPC_RUN_ID")
        if not RUN_ID_RE.match(run_id):
            raise RunError(
                f"PMPC_RUN_ID {run_id!r}: allowed 1 to 32 characters of [a-z0-9-], not starting with '-'"
            )
        root = env.get("PMPC_ICEORYX2_ROOT") or default_root()
        if not root.startswith("/"):
            raise RunError(f"PMPC_ICEORYX2_ROOT {root!r} is not an absolute path")
        if not root.endswith("/"):
            root += "/"
        out = need("PMPC_OUT")
        scenario = env.get("PMPC_SCENARIO") or os.path.join(out, "scenario.toml")
        clock = env.get("PMPC_CLOCK", "realtime")
        if clock not in ("lockstep", "realtime"):
            raise RunError(f"PMPC_CLOCK {clock!r}: expected lockstep or realtime")
        file_timing = _scenario_timing(scenario)

        def integer(name, key, default):
            v = env.get(name)
            if v is None or v == "":
                return file_timing.get(key, default)
            try:
                n = int(v)
            except ValueError:
                raise RunError(f"{name} {v!r} is not an integer") from None
            if n < 1:
                raise RunError(f"{name} {v!r}: must be at least 1")
            return n

        try:
            timeout_s = float(env.get("PMPC_TIMEOUT_S", "10"))
        except ValueError:
            raise RunError(f"PMPC_TIMEOUT_S {env.get('PMPC_TIMEOUT_S')!r} is not a number") from None
        return cls(
            run_id=run_id,
            root=root,
            out=out,
            scenario=scenario,
            clock=clock,
            rate_hz=integer("PMPC_RATE_HZ", "rate_hz", 100),
            period_ticks=integer("PMPC_PERIOD_TICKS", "period_ticks", 10),
            deadline_ticks=integer("PMPC_DEADLINE_TICKS", "deadline_ticks", 1),
            timeout_s=timeout_s,
        )


def _scenario_timing(path: str) -> dict:
    """`plant.rate_hz`, `guidance.period_ticks` and `plant.deadline_ticks` of a scenario file,
    those it has."""
    if _toml is None or not os.path.isfile(path):
        return {}
    with open(path, "rb") as f:
        s = _toml.load(f)
    plant, guidance = s.get("plant", {}), s.get("guidance", {})
    t = {}
    for key, table in (("rate_hz", plant), ("deadline_ticks", plant), ("period_ticks", guidance)):
        if isinstance(table.get(key), int):
            t[key] = table[key]
    return t
