"""A plan through several poses: one plan per leg, each leg starting where the previous one
ends, stitched into one plan. No ROS here (the action server is ``nav2_actions``).

Leg k plans from the previous leg's last waypoint (position and planned velocity) to pose k; the
first leg starts at the request's start (or the newest odometry). The stitched plan's knots,
waypoints, actions, attribution and wall checks are the legs' in order, each junction once; its
predicted gap is the largest leg's (the plan is as doubtful as its worst leg). A leg that cannot
be planned ends the request with that leg's code and a reason naming the leg.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from rgg_ros.planner import Plan
from rgg_ros.nodes.latest_state import LatestState
from rgg_ros.nodes.planning_session import PlanningSession, PlanOutcome, PlanRequest, RuntimeSettings
from rgg_ros.interface.tf_buffer import TransformBuffer

NS_PER_S = 1_000_000_000


@dataclass(frozen=True)
class LegsRequest:
    """A request through ``legs[i].goal`` in order; ``session``: the planner its planner_id names."""

    legs: tuple[PlanRequest, ...]
    session: PlanningSession

    @property
    def first(self) -> PlanRequest:
        return self.legs[0]

    # what the planning thread's callbacks read of any request
    @property
    def source(self) -> str:
        return self.first.source

    @property
    def plan_id(self) -> int:
        return self.first.plan_id

    @property
    def goal_stamp_ns(self) -> int:
        return self.first.goal_stamp_ns

    @property
    def start_stamp_ns(self) -> int:
        return self.first.start_stamp_ns


def plan_through(request: LegsRequest, settings: RuntimeSettings, states: LatestState | None, now_ns: int,
                 step_s: float, tf: TransformBuffer | None = None) -> PlanOutcome:
    """Plan every leg in turn; the stitched outcome (its request: the first leg's start, the last
    goal), or the first failing leg's outcome with the leg named in its error. ``tf`` brings
    poses of other frames into the planner's."""
    session, outcomes = request.session, []
    leg = request.first
    for k, goal_leg in enumerate(request.legs):
        if k:
            previous = outcomes[-1].plan
            span_ns = round((len(previous.waypoints) - 1) * step_s * NS_PER_S)
            leg = replace(goal_leg, start=np.asarray(previous.waypoints[-1], dtype=np.float64),
                          start_frame=settings.frame_id, start_stamp_ns=outcomes[-1].stamp_ns + span_ns,
                          start_from_topic=False)
        outcome = session.solve(leg, settings, states, now_ns=now_ns if k == 0 else None, tf=tf)
        if not outcome.ok:
            if len(request.legs) > 1:
                outcome.error = f"leg {k + 1} of {len(request.legs)} (to pose {k}): {outcome.error}"
            return outcome
        outcomes.append(outcome)
    if len(outcomes) == 1:
        return outcomes[0]
    first = outcomes[0]
    stitched = PlanOutcome(replace(first.request, goal=outcomes[-1].request.goal), settings,
                           plan=stitch_plans([o.plan for o in outcomes]),
                           attempts=sum(o.attempts for o in outcomes),
                           warnings=[f"leg {k + 1}: {w}" for k, o in enumerate(outcomes) for w in o.warnings],
                           start_age_s=first.start_age_s)
    stitched.request_ms = sum(o.request_ms for o in outcomes)
    return stitched


def stitch_plans(plans: list[Plan]) -> Plan:
    """One plan through the legs' plans in order; each leg's first knot and waypoint (the previous
    leg's last) appear once."""
    if not plans:
        raise ValueError("no plans to stitch")
    if len({p.stride for p in plans}) != 1:
        raise ValueError(f"legs planned with different strides {[p.stride for p in plans]}")

    def joined(parts):
        return np.concatenate([parts[0]] + [p[1:] for p in parts[1:]])

    def per_transition(name):   # (K - 1,) per leg: concatenated they are the stitched plan's transitions
        values = [getattr(p, name) for p in plans]
        return None if any(v is None for v in values) else np.concatenate([np.asarray(v).reshape(-1) for v in values])

    gaps = [p.predicted_gap for p in plans]
    measured = [p.measured_gap for p in plans]
    timings = {key: sum(p.timings.get(key, 0.0) for p in plans) for key in plans[0].timings}
    return Plan(states=joined([p.states for p in plans]), waypoints=joined([p.waypoints for p in plans]),
                actions=np.concatenate([p.actions for p in plans]), stride=plans[0].stride, method=plans[0].method,
                predicted_gap=None if None in gaps else max(gaps),
                measured_gap=None if None in measured else max(measured),
                attribution=per_transition("attribution"), infeasible=per_transition("infeasible"),
                timings=timings, clipped_actions=sum(p.clipped_actions for p in plans),
                action_excess=max(p.action_excess for p in plans))
