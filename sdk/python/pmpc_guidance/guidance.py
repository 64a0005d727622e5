"""The guidance loop: the protocol of docs/interface.md around a user's law.

A law is a function `law(state) -> Profile` (or `None`: keep the last profile). `Guidance`
opens the run's services, answers every guidance-tick state (lockstep and real time alike:
the newest such state not answered yet), publishes the command, wakes the plant, publishes
an optional `CycleReport`, watches the plant, and stops at the plant's last state.
"""

import dataclasses
import math
import signal
import sys
import time
from typing import Callable, Optional, Sequence

from . import ipc
from .messages import (
    FALLBACK_NONE,
    MODE_UNGUIDED,
    N_MISS,
    NX,
    STATUS_GATE_SKIP,
    CycleReport,
    GuidanceCommand,
    StateSample,
)
from .profile import Profile
from .run import Run, RunError

#: Exit statuses, as the built-in guidance's: the flight ended; bad input; a peer is gone; a
#: signal stopped it.
EXIT_OK, EXIT_BAD_INPUT, EXIT_PEER_GONE, EXIT_STOPPED = 0, 2, 3, 130

#: How long a wait for a state lasts before the plant's liveness is looked at, s.
PLANT_CHECK_S = 0.1


def now_ns() -> int:
    """CLOCK_MONOTONIC, ns: the clock of every stamp on the wire."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


@dataclasses.dataclass
class State:
    """One state sample as the law sees it."""

    tick: int
    t_s: float
    #: r (m), lon, lat (rad), V (m/s), gamma, chi (rad), mass (kg).
    x: Sequence[float]
    #: Sensed acceleration in the velocity frame, m/s^2.
    accel_sensed: Sequence[float]
    #: The measured deflection (alpha, beta), rad.
    u_applied: Sequence[float]
    engine_on: bool
    #: The raw message.
    sample: StateSample

    @classmethod
    def of(cls, s: StateSample) -> "State":
        return cls(
            tick=s.tick,
            t_s=s.t_s,
            x=tuple(s.x),
            accel_sensed=tuple(s.accel_sensed),
            u_applied=tuple(s.u_applied),
            engine_on=bool(s.engine_on),
            sample=s,
        )


@dataclasses.dataclass
class Cycle:
    """What a law may say about its cycle beyond the profile (all optional); it goes into
    the `CycleReport` the monitor records."""

    status: int = STATUS_GATE_SKIP
    corrections: int = 0
    #: Predicted terminal miss before / after the cycle's correction (docs/interface.md).
    predicted_miss: Optional[Sequence[float]] = None
    predicted_miss_after: Optional[Sequence[float]] = None
    kt_est: float = 1.0


class Stopped(Exception):
    """SIGINT or SIGTERM came."""


class PeerGone(Exception):
    """The plant died, left, or sent nothing for the run's timeout."""


class Guidance:
    """A brought guidance process. `law(state)` returns a `Profile`, `None` (fly the last
    profile on) or `(Profile, Cycle)`; `target` (the layout of `StateSample.x`) goes into
    the cycle reports, which give the monitor the terminal errors; without it no report is
    published. `after(state)`, if given, runs once the cycle's command and report are out:
    work there (a correction for the next cycle) does not count against the deadline."""

    def __init__(
        self,
        law: Callable,
        run: Optional[Run] = None,
        mode: int = MODE_UNGUIDED,
        target: Optional[Sequence[float]] = None,
        after: Optional[Callable] = None,
        log=sys.stderr,
    ):
        self.law = law
        self.after = after
        self.run = run if run is not None else Run.from_env()
        self.mode = mode
        self.target = None if target is None else [float(v) for v in target]
        self.log = log
        self.cycles = 0
        self.rejected = 0
        self._seq = 0
        self._rep_seq = 0
        self._newest_seq = 0
        self._last_answered = None
        self._profile = None
        self._stop = None

    # -- the loop --------------------------------------------------------------------------

    def main(self) -> int:
        """Runs the loop and returns the process's exit status (for `sys.exit`), with one
        line on stderr for a failure."""
        try:
            self.fly()
            return EXIT_OK
        except Stopped as e:
            self._say(f"stopped by {e}; {self.cycles} cycles flown")
            return EXIT_STOPPED
        except PeerGone as e:
            self._say(str(e))
            return EXIT_PEER_GONE
        except (ipc.IpcError, ValueError) as e:
            self._say(str(e))
            return EXIT_BAD_INPUT

    def fly(self) -> None:
        """Answers every guidance-tick state until the plant's last one."""
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._on_signal)
        config = ipc.run_config(self.run)
        node = ipc.make_node(self.run, config)
        ports = ipc.GuidancePorts(node)
        period = self.run.period_ticks
        timeout_ns = int(self.run.timeout_s * 1e9)
        plant_seen = False
        finished = False
        wait_start = now_ns()
        while not finished:
            if self._stop is not None:
                raise Stopped(self._stop)
            pick, last_seen, received_ns = self._drain(ports, period)
            if pick is not None:
                plant_seen = True
                self._answer(ports, pick, received_ns)
                wait_start = now_ns()
                finished = last_seen
                continue
            if last_seen:
                return
            before = self._newest_seq
            ports.wait_states(PLANT_CHECK_S)
            if self._newest_seq != before or ports.states.has_samples():
                continue
            if now_ns() - wait_start >= timeout_ns:
                raise PeerGone(
                    f"no state from plant for {self.run.timeout_s:.1f} s (is the plant process alive, with run id {self.run.run_id}?)"
                )
            if now_ns() - wait_start >= PLANT_CHECK_S * 1e9:
                live = ipc.plant_liveness(config)
                plant_seen |= live == "alive"
                if plant_seen and live in ("dead", "absent"):
                    raise PeerGone(
                        f"the plant process {'died' if live == 'dead' else 'left'} before the end of the flight; stopping after {self.cycles} cycles"
                    )
        del ports, node

    def _drain(self, ports, period):
        """Takes every queued state: the newest guidance-tick state not answered yet (or
        None), whether the plant's last state came, and when the pick was received."""
        pick, last_seen, received = None, False, 0
        for st in ports.receive_states():
            t = now_ns()
            if st.run_id != self.run.hash or st.seq <= self._newest_seq or not _finite(st):
                self.rejected += 1
                continue
            self._newest_seq = st.seq
            last_seen |= st.last == 1
            fresh = self._last_answered is None or st.tick > self._last_answered
            if st.last == 0 and st.tick % period == 0 and fresh:
                pick, received = st, t
        return pick, last_seen, received

    def _answer(self, ports, st: StateSample, received_ns: int) -> None:
        """One cycle: the law on `st`, the command out, the plant woken, the report out."""
        solve_start = now_ns()
        out = self.law(State.of(st))
        solve_end = now_ns()
        cycle = Cycle()
        if isinstance(out, tuple):
            out, cycle = out
        if out is not None:
            out.check()
            self._profile = out
        if self._profile is None:
            raise ValueError(f"the law returned no profile for the first state (tick {st.tick})")
        self._seq += 1
        cmd = command(self.run.hash, self._seq, st, self._profile, self.mode, cycle.status)
        cmd.stamp_state_received_ns = received_ns
        cmd.stamp_solve_start_ns = solve_start
        cmd.stamp_solve_end_ns = solve_end
        cmd.solve_ns = solve_end - solve_start
        cmd.stamp_published_ns = now_ns()
        ports.send_command(cmd)
        self._last_answered = st.tick
        self.cycles += 1
        self._report(ports, st, cycle, received_ns, solve_start, solve_end)
        if self.after is not None:
            self.after(State.of(st))

    def _report(self, ports, st, cycle, received_ns, solve_start, solve_end) -> None:
        """The cycle report of the cycle on `st` (when the guidance has a target)."""
        if self.target is not None:
            self._rep_seq += 1
            rep = CycleReport()
            rep.run_id = self.run.hash
            rep.seq = self._rep_seq
            rep.answers_tick = st.tick
            miss = _miss(cycle.predicted_miss)
            rep.predicted_miss[:] = miss
            rep.predicted_miss_after[:] = _miss(cycle.predicted_miss_after, miss)
            rep.target[:] = self.target
            rep.kt_est = cycle.kt_est
            rep.tf_s = self._profile.tf_s
            rep.solve_ns = solve_end - solve_start
            rep.compute_ns = solve_end - received_ns
            rep.rejected_messages = self.rejected
            rep.corrections = cycle.corrections
            rep.status = cycle.status
            rep.fallback_reason = FALLBACK_NONE
            ports.send_report(rep)

    def _on_signal(self, signum, _frame):
        self._stop = signal.Signals(signum).name

    def _say(self, line: str) -> None:
        print(f"guidance: {line}", file=self.log, flush=True)


def command(run_hash: int, seq: int, st: StateSample, p: Profile, mode: int, status: int) -> GuidanceCommand:
    """The command answering `st` with profile `p` (unused nodes zero)."""
    cmd = GuidanceCommand()
    cmd.run_id = run_hash
    cmd.seq = seq
    cmd.answers_tick = st.tick
    cmd.t0_s = float(p.t0_s)
    cmd.tf_s = float(p.tf_s)
    n = len(p.node_t_s)
    cmd.n_nodes = n
    for i in range(n):
        cmd.node_t_s[i] = float(p.node_t_s[i])
        cmd.node_u[i][0] = float(p.node_u[i][0])
        cmd.node_u[i][1] = float(p.node_u[i][1])
    cmd.stamp_state_published_ns = st.stamp_published_ns
    cmd.mode = mode
    cmd.status = status
    return cmd


def _finite(st: StateSample) -> bool:
    vals = [st.t_s, *st.x, *st.accel_sensed, *st.u_applied]
    return all(math.isfinite(v) for v in vals) and st.last in (0, 1) and st.engine_on in (0, 1)


def _miss(m, default=None):
    if m is None:
        return list(default) if default is not None else [0.0] * N_MISS
    m = [float(v) for v in m]
    if len(m) != N_MISS or not all(math.isfinite(v) for v in m):
        raise ValueError(f"a predicted miss has {N_MISS} finite entries (dh, dlon, dlat, dV, dgamma, dchi)")
    return m


def run(law: Callable, **kw) -> None:
    """Flies `law` in the run the environment names and exits with the loop's status (2
    with one line on stderr when the environment does not name a usable run)."""
    try:
        g = Guidance(law, **kw)
    except RunError as e:
        print(f"guidance: {e}", file=sys.stderr, flush=True)
        sys.exit(EXIT_BAD_INPUT)
    sys.exit(g.main())


__all__ = ["Guidance", "State", "Cycle", "run", "command", "now_ns", "NX"]
