"""Which states of a plan-then-execute task start a plan (pure Python: no ROS graph).

Block stacking executes each plan whole (128 control steps) before it plans again, and a robot
driver's joint_states arrive at every control step. Read from joint_states, a task's states are
planned at its start and then once per executed plan: the state within half a control step of
``start + k * period`` (k = 0 .. plans_per_task - 1), each k once. k is also which plan of the task
it is, so the planner draws it with the seed ``rgg eval`` uses for that plan.
"""
from __future__ import annotations


class PlanSchedule:
    def __init__(self, period_ns: int, plans_per_task: int, tolerance_ns: int):
        if period_ns <= 0 or plans_per_task < 1 or not 0 <= tolerance_ns < period_ns / 2:
            raise ValueError(f"plan schedule: period {period_ns} ns, {plans_per_task} plans, tolerance "
                             f"{tolerance_ns} ns; need a positive period, a plan, a tolerance under half the period")
        self.period_ns, self.plans_per_task, self.tolerance_ns = int(period_ns), int(plans_per_task), int(tolerance_ns)
        self._start_ns: int | None = None
        self._waiting_for_start = True      # the next state starts the task
        self._planned: set[int] = set()

    @property
    def start_ns(self) -> int | None:
        return self._start_ns

    def start_task(self, stamp_ns: int | None) -> None:
        """A new task starts at ``stamp_ns`` (its first state's stamp), or at the next state (None)."""
        self._start_ns = None if stamp_ns is None else int(stamp_ns)
        self._waiting_for_start = stamp_ns is None
        self._planned = set()

    def plan_index(self, stamp_ns: int) -> int | None:
        """Which plan of the task the state stamped ``stamp_ns`` starts (0 = the first), or None
        where it starts none (between plans, already planned, before the task, after its last plan)."""
        if self._waiting_for_start:
            self.start_task(stamp_ns)
        offset = int(stamp_ns) - self._start_ns
        k, rest = divmod(offset + self.tolerance_ns, self.period_ns)
        if offset < -self.tolerance_ns or rest > 2 * self.tolerance_ns or k >= self.plans_per_task or k in self._planned:
            return None
        self._planned.add(k)
        return int(k)
