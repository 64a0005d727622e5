"""Control profiles: what a guidance law returns, and the run's reference profile."""

import dataclasses
import json
import math
import os
from typing import Sequence

from .messages import MAX_NODES, NX

#: Spherical Earth radius, m (shared-types `constants::R_EARTH_M`): altitude = r - R_EARTH_M.
R_EARTH_M = 6_378_137.0


@dataclasses.dataclass
class Profile:
    """A control profile: `node_u[i] = (alpha, beta)` in rad at `node_t_s[i]` in s, on the
    horizon `[t0_s, tf_s]`; `tf_s` is the commanded engine cut-off. The plant flies it by
    interpolation between the nodes (docs/interface.md, GuidanceCommand)."""

    t0_s: float
    tf_s: float
    node_t_s: Sequence[float]
    node_u: Sequence[Sequence[float]]

    def check(self) -> None:
        """Raises `ValueError` for a profile the plant would reject."""
        n = len(self.node_t_s)
        if n != len(self.node_u) or not 2 <= n <= MAX_NODES:
            raise ValueError(f"a profile needs 2..{MAX_NODES} nodes with one (alpha, beta) each, got {n} times and {len(self.node_u)} controls")
        vals = [self.t0_s, self.tf_s, *self.node_t_s, *(v for u in self.node_u for v in u)]
        if not all(math.isfinite(float(v)) for v in vals):
            raise ValueError("a profile value is NaN or infinite")
        if not self.t0_s < self.tf_s:
            raise ValueError(f"empty or reversed horizon: t0 {self.t0_s} s >= tf {self.tf_s} s")
        t = [float(v) for v in self.node_t_s]
        if any(b <= a for a, b in zip(t, t[1:])):
            raise ValueError("node times are not strictly increasing")


@dataclasses.dataclass
class Reference:
    """The run's `reference.json`: the nominal profile and its target."""

    profile: Profile
    #: The target state, the layout of `StateSample.x` (r in m, angles in rad, mass in kg).
    target: Sequence[float]

    @classmethod
    def load(cls, out_dir: str) -> "Reference":
        """Reads `<out_dir>/reference.json` (written before the guidance starts by `cosim
        run --guidance-exec`, or by `cosim reference --out DIR`)."""
        with open(os.path.join(out_dir, "reference.json")) as f:
            j = json.load(f)
        nodes = j["nodes"]
        # The reference starts with the flight, at t = 0; its node times are written with
        # every digit (they read back to the same f64).
        profile = Profile(
            t0_s=0.0,
            tf_s=float(j["tf_s"]),
            node_t_s=[float(n["t_s"]) for n in nodes],
            node_u=[_node_control(n) for n in nodes],
        )
        t = j["target"]
        target = [
            t["h_m"] + R_EARTH_M,
            radians_exact(t["lon_deg"]),
            radians_exact(t["lat_deg"]),
            t["V_mps"],
            radians_exact(t["gamma_deg"]),
            radians_exact(t["chi_deg"]),
            t["m_kg"],
        ]
        assert len(target) == NX
        return cls(profile=profile, target=target)


def _node_control(n: dict):
    """A node's (alpha, beta) in rad: the exact values (`alpha_rad`, `beta_rad`) when the
    file has them, else from its degrees."""
    if "alpha_rad" in n and "beta_rad" in n:
        return (float(n["alpha_rad"]), float(n["beta_rad"]))
    return (radians_exact(n["alpha_deg"]), radians_exact(n["beta_deg"]))


_TO_DEG = 180.0 / math.pi


def radians_exact(deg: float) -> float:
    """A radian value whose conversion to degrees (`f64::to_degrees`: `x * (180 / pi)`) is
    `deg`, searched a few ulps around `math.radians(deg)`.

    Where two f64s convert to the same degrees the original cannot be told apart: flights
    that must be bit-identical read the exact radians (`reference.json`'s `alpha_rad`,
    `beta_rad`).
    """
    deg = float(deg)
    r = math.radians(deg)
    if r * _TO_DEG == deg or not math.isfinite(r):
        return r
    lo = hi = r
    for _ in range(8):
        lo, hi = math.nextafter(lo, -math.inf), math.nextafter(hi, math.inf)
        for c in (lo, hi):
            if c * _TO_DEG == deg:
                return c
    return r


def state_deg(x: Sequence[float]) -> dict:
    """A state vector in the units of `trajectory.csv` (h in m, angles in degrees)."""
    return {
        "h_m": x[0] - R_EARTH_M,
        "lon_deg": math.degrees(x[1]),
        "lat_deg": math.degrees(x[2]),
        "V_mps": x[3],
        "gamma_deg": math.degrees(x[4]),
        "chi_deg": math.degrees(x[5]),
        "m_kg": x[6],
    }

