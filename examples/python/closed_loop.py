#!/usr/bin/env python3
"""A closed-loop guidance law in numpy: re-targeting by shooting.

The flown profile is the run's reference profile stretched to a cut-off time `tf` and
corrected by an offset and a slope on each angle:

    alpha(t) = alpha_ref(t tf_ref / tf) + a0 + a1 t / tf
    beta(t)  = beta_ref(t tf_ref / tf)  + b0 + b1 t / tf

Each cycle estimates the thrust scale kT from the sensed acceleration (|a| = kT T / m),
predicts the terminal state from the measured state with RK4 (the vacuum equations of motion
over a spherical Earth, docs/math.md §2), and takes one damped Gauss-Newton step on the five
parameters (a0, a1, b0, b1, tf) against the five primary conditions (altitude, latitude,
speed, flight-path angle, heading); the Jacobian comes from five more predictions, flown
together with the first as numpy columns. A thrust loss (say kT = 0.95) is corrected by a
later cut-off and steeper steering; the longitude is left free.

The correction of a cycle is computed after its command went out (`Guidance(after=...)`),
so the deadline is met by the previous cycle's profile, and the new one flies from the next
cycle on (deterministic in lockstep: it depends on the state only).

    cosim run --clock lockstep --kT 0.95 --guidance-exec "python3 examples/python/closed_loop.py"
"""

import math
import sys
from pathlib import Path

import numpy as np

try:
    import pmpc_guidance  # noqa: F401  (installed: pip install sdk/python)
except ImportError:  # run from a checkout: the SDK beside the examples
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "sdk" / "python"))

from pmpc_guidance import MODE_LINEAR, STATUS_CORRECTED, STATUS_GATE_SKIP, Cycle, Profile, Reference, Run, RunError, run

try:  # Python >= 3.11
    import tomllib
except ImportError:  # pragma: no cover
    tomllib = None

MU = 3.986_004_418e14  # m^3/s^2
G0 = 9.806_65  # m/s^2
#: Scales of the five primary misses: a "unit" miss of each (m, rad, m/s, rad, rad).
SCALE = np.array([100.0, 1e-5, 0.1, 1e-5, 1e-5])
#: Finite-difference steps of (a0, a1, b0, b1, tf) (rad, rad, rad, rad, s).
STEP = np.array([1e-4, 1e-4, 1e-4, 1e-4, 1e-2])
#: Largest change of one step (rad, rad, rad, rad, s).
MAX_STEP = np.array([0.05, 0.05, 0.05, 0.05, 3.0])
#: No correction this close to the cut-off, s (the sensitivities vanish there).
COAST_S = 2.0
#: RK4 step of the prediction, s.
H_S = 0.5


def vehicle(scenario_path: str):
    """Nominal thrust (N) and mass flow (kg/s) of the run's scenario."""
    v = {}
    if tomllib is not None:
        try:
            with open(scenario_path, "rb") as f:
                v = tomllib.load(f).get("vehicle", {})
        except OSError:
            v = {}
    thrust = float(v.get("thrust_n", 445_000.0))
    isp = float(v.get("isp_s", 316.0))
    return thrust, thrust / (G0 * isp)


class Lagrange:
    """The reference profile's polynomial through its nodes (barycentric form, as the
    plant evaluates a command)."""

    def __init__(self, t, u):
        self.t = np.asarray(t, float)
        self.u = np.asarray(u, float)  # (n, 2)
        n = len(self.t)
        self.w = np.array([1.0 / np.prod([self.t[j] - self.t[k] for k in range(n) if k != j]) for j in range(n)])

    def __call__(self, t):
        """(alpha, beta) at the times `t` (an array), each of `t`'s shape."""
        t = np.atleast_1d(np.asarray(t, float))
        d = t[:, None] - self.t[None, :]
        exact = np.isclose(d, 0.0, atol=1e-12)
        d = np.where(exact, 1.0, d)
        q = self.w[None, :] / d
        num = q @ self.u
        den = q.sum(axis=1)
        out = num / den[:, None]
        hit = exact.any(axis=1)
        if hit.any():
            out[hit] = self.u[exact[hit].argmax(axis=1)]
        return out[:, 0], out[:, 1]


class Retarget:
    """The law: its parameters and the profile they give."""

    def __init__(self, ref: Reference, thrust_n: float, mdot_kgps: float):
        self.ref = ref
        self.poly = Lagrange(ref.profile.node_t_s, ref.profile.node_u)
        self.tf_ref = ref.profile.tf_s
        self.tau = np.asarray(ref.profile.node_t_s) / self.tf_ref  # node times on [0, 1]
        self.thrust, self.mdot = thrust_n, mdot_kgps
        self.target = np.asarray(ref.target, float)
        self.p = np.array([0.0, 0.0, 0.0, 0.0, self.tf_ref])
        self.profile = ref.profile
        self.status = STATUS_GATE_SKIP
        self.miss = [0.0] * 6
        self.kt = 1.0

    def law(self, state):
        """The profile to fly now: the one the last correction gave."""
        return self.profile, Cycle(status=self.status, corrections=int(self.status == STATUS_CORRECTED),
                                   predicted_miss=self.miss, kt_est=self.kt)

    def after(self, state):
        """One correction from `state`, for the next cycle's command."""
        x = np.asarray(state.x, float)
        a = math.sqrt(sum(v * v for v in state.accel_sensed))
        if a > 0.0 and state.engine_on:
            self.kt = a * x[6] / self.thrust
        if self.p[4] - state.t_s < COAST_S:
            self.status = STATUS_GATE_SKIP
            return
        ps = np.repeat(self.p[:, None], 6, axis=1)
        ps[np.arange(5), np.arange(1, 6)] += STEP
        ends = self.predict(x, state.t_s, ps)
        f = self.primary_miss(ends)
        jac = (f[:, 1:] - f[:, :1]) / STEP[None, :]
        dp, *_ = np.linalg.lstsq(jac, -f[:, 0], rcond=None)
        scale = max(1.0, float(np.max(np.abs(dp) / MAX_STEP)))
        self.p = self.p + dp / scale
        self.p[4] = max(self.p[4], state.t_s + COAST_S)
        miss = ends[:, 0] - self.target
        self.miss = [miss[0], miss[1], miss[2], miss[3], miss[4], miss[5]]
        self.status = STATUS_CORRECTED
        self.profile = self.profile_of(self.p)

    def profile_of(self, p) -> Profile:
        tf = float(p[4])
        t = self.tau * tf
        alpha, beta = self.poly(self.tau * self.tf_ref)
        u = [(float(alpha[i] + p[0] + p[1] * self.tau[i]), float(beta[i] + p[2] + p[3] * self.tau[i]))
             for i in range(len(t))]
        return Profile(t0_s=0.0, tf_s=tf, node_t_s=[float(v) for v in t], node_u=u)

    def controls(self, t, ps):
        """(alpha, beta) of every parameter column of `ps` at time `t`."""
        tf = ps[4]
        s = t / tf
        alpha, beta = self.poly(s * self.tf_ref)
        return alpha + ps[0] + ps[1] * s, beta + ps[2] + ps[3] * s

    def derivative(self, x, t, ps):
        r, _lon, lat, v, gam, chi, m = x
        alpha, beta = self.controls(t, ps)
        g = MU / (r * r)
        acc = self.kt * self.thrust / m
        sa, ca, sb, cb = np.sin(alpha), np.cos(alpha), np.sin(beta), np.cos(beta)
        sg, cg, sc, cc, sl, cl = np.sin(gam), np.cos(gam), np.sin(chi), np.cos(chi), np.sin(lat), np.cos(lat)
        return np.array([
            v * sg,
            v * cg * cc / (r * cl),
            v * cg * sc / r,
            acc * ca * cb - g * sg,
            acc * sa * cb / v - (g / v - v / r) * cg,
            acc * sb / (v * cg) - (v / r) * cg * cc * sl / cl,
            -self.kt * self.mdot * np.ones_like(r),
        ])

    def predict(self, x0, t0, ps):
        """The state at each column's cut-off, from `x0` at `t0` (RK4, steps of at most
        `H_S`, the last one ending at the cut-off)."""
        k = ps.shape[1]
        x = np.repeat(x0[:, None], k, axis=1)
        span = ps[4] - t0
        steps = int(math.ceil(float(np.max(span)) / H_S))
        h = span / steps  # each column ends exactly at its own cut-off
        t = np.full(k, t0)
        for _ in range(steps):
            k1 = self.derivative(x, t, ps)
            k2 = self.derivative(x + 0.5 * h * k1, t + 0.5 * h, ps)
            k3 = self.derivative(x + 0.5 * h * k2, t + 0.5 * h, ps)
            k4 = self.derivative(x + h * k3, t + h, ps)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            t = t + h
        return x

    def primary_miss(self, ends):
        """Scaled (h, lat, V, gamma, chi) misses of each column."""
        d = ends - self.target[:, None]
        return d[[0, 2, 3, 4, 5]] / SCALE[:, None]


def main():
    try:
        r = Run.from_env()
        ref = Reference.load(r.out)
    except (RunError, OSError, KeyError, ValueError) as e:
        print(f"guidance: cannot read the run: {e}", file=sys.stderr)
        sys.exit(2)
    thrust, mdot = vehicle(r.scenario)
    law = Retarget(ref, thrust, mdot)
    run(law.law, run=r, mode=MODE_LINEAR, target=ref.target, after=law.after)


if __name__ == "__main__":
    main()
