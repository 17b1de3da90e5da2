"""Nav2's ``planner_id`` as a method name: a goal names the method that plans it.

Nav2's planner_server holds one planner plugin per id and an empty id means its only (default)
one. Here every method the configured bundle can serve (``available_methods``: diffuser, rgg,
rgg+, gap-rank, ...) is an id; the configured session is the default. A session for another
method shares the loaded networks (``planner_from``), is built on first use and kept until the
node is configured again. No ROS here.
"""
from __future__ import annotations

import threading
from dataclasses import replace

from rgg_ros.planner import PlanningInputError
from rgg_ros.interface.topics import clip
from rgg_ros.nodes.planning_session import PlanningSession


class PlannerIds:
    def __init__(self, default: PlanningSession, available: list[str]):
        self.default = default
        self.available = list(available)
        self._sessions = {default.method: default}
        self._lock = threading.Lock()   # goals of both actions may ask at once

    def session_for(self, planner_id: str) -> PlanningSession:
        """The session of ``planner_id`` ('' the default); PlanningInputError (INVALID_PLANNER)
        naming the ids there are for one this bundle cannot serve."""
        name = planner_id.strip().lower()
        if not name:
            return self.default
        with self._lock:
            if name in self._sessions:
                return self._sessions[name]
            if name not in self.available:
                raise PlanningInputError(
                    f"planner_id {clip(repr(planner_id))} is not a method this planner serves with bundle "
                    f"{self.default.bundle} (planner ids: {', '.join(self.available)}; '' is the configured "
                    f"{self.default.method})", "INVALID_PLANNER")
            from rgg_ros.planner_factory import planner_from

            base = self.default.planner
            try:
                planner = planner_from(base, replace(base.planner_config, method=name))
            except Exception as e:   # a method whose parts this bundle lacks
                raise PlanningInputError(f"planner_id {name!r} cannot be built for bundle {self.default.bundle}: "
                                         f"{type(e).__name__}: {clip(e)}", "INVALID_PLANNER") from None
            session = PlanningSession(planner, self.default.bundle, self.default.fresh_state_timeout_s)
            self._sessions[name] = session
            return session
