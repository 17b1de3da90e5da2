"""The simulator's own time: it moves only when the simulation steps.

Every state the bridge publishes is stamped with this time, and the bridge publishes it on
``/clock``, so nodes run with ``use_sim_time`` (the planner, a bag recorder, RViz) see the time
the robot lives in: it stands still while the simulator waits for a plan, and one control step
is one step of stamps however fast the host runs. Pure Python: no ROS graph needed to test it.
"""
from __future__ import annotations

import threading

NS_PER_S = 1_000_000_000
# Simulated time starts one second after zero: a zero stamp means "no time" to ROS (TF's
# "latest", an unstamped header), and the planner's results name requests by their stamp.
SIM_EPOCH_NS = NS_PER_S


class SimClock:
    """Simulated time in nanoseconds, advanced one simulator step (``dt_s``) at a time.

    A reset advances it one step as well: every state of a run, across episodes, gets its own
    stamp, strictly increasing, so a plan stamped with its start state names exactly one state."""

    def __init__(self, dt_s: float, epoch_ns: int = SIM_EPOCH_NS):
        if not dt_s > 0:
            raise ValueError(f"simulator step {dt_s!r} s: must be positive")
        if epoch_ns < 0:
            raise ValueError(f"clock epoch {epoch_ns} ns: must not be negative")
        self.step_ns = round(dt_s * NS_PER_S)
        if self.step_ns < 1:
            raise ValueError(f"simulator step {dt_s!r} s is below the clock's 1 ns resolution")
        self._now_ns = epoch_ns
        self._lock = threading.Lock()   # stepped by the simulator thread, read by callbacks

    @property
    def now_ns(self) -> int:
        with self._lock:
            return self._now_ns

    def advance(self, steps: int = 1) -> int:
        """Move ``steps`` simulator steps on; the new time."""
        if steps < 0:
            raise ValueError(f"advance by {steps} steps: time does not run backwards")
        with self._lock:
            self._now_ns += steps * self.step_ns
            return self._now_ns
