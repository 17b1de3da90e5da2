"""Cooperative cancellation of a plan in progress, checked between denoising steps.

A thread that may have to abandon a plan (the planner node's planning thread, when the node is
deactivated) runs it inside ``cancellable(event)``; setting the event from any thread makes the
next denoising step raise ``PlanningCancelled``, so the plan stops within one step instead of
running to its end. The token lives in a context variable, so the sampling loop needs no extra
argument and code outside such a block never sees a token.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager
from contextvars import ContextVar

_TOKEN: ContextVar[threading.Event | None] = ContextVar("rgg_ros_planning_cancelled", default=None)


class PlanningCancelled(Exception):
    """The plan in progress was cancelled (between two denoising steps)."""


@contextmanager
def cancellable(event: threading.Event):
    """Plans made inside this block stop with ``PlanningCancelled`` once ``event`` is set."""
    token = _TOKEN.set(event)
    try:
        yield event
    finally:
        _TOKEN.reset(token)


def raise_if_cancelled() -> None:
    """Raise ``PlanningCancelled`` if this thread's plan was cancelled; a no-op outside ``cancellable``."""
    event = _TOKEN.get()
    if event is not None and event.is_set():
        raise PlanningCancelled("cancelled between denoising steps")
