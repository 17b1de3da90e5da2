"""Planning domains: one module per task family, found by the environment name's prefix.

``domain_for("maze2d-large")`` returns the Maze2D domain bound to that map, ``domain_for("hopper-medium")``
the locomotion domain of that robot and dataset. A new family adds
its module and one row to ``FAMILIES``; the planner, evaluation and nodes need no change.
"""
from __future__ import annotations

import importlib

from rgg_ros.domains.base import Domain, PlanningInputError

# env-name prefix -> (module, class)
FAMILIES = {
    "maze2d-": ("rgg_ros.domains.maze2d", "Maze2DDomain"),
    "hopper-": ("rgg_ros.domains.locomotion", "LocomotionDomain"),
    "walker2d-": ("rgg_ros.domains.locomotion", "LocomotionDomain"),
    "halfcheetah-": ("rgg_ros.domains.locomotion", "LocomotionDomain"),
    "kuka-stacking": ("rgg_ros.domains.stacking", "StackingDomain"),
}


def domain_for(env: str) -> Domain:
    for prefix, (module, cls) in FAMILIES.items():
        if env.startswith(prefix):
            return getattr(importlib.import_module(module), cls)(env)
    raise ValueError(f"no planning domain for env {env!r}; known families: {', '.join(p.rstrip('-') for p in FAMILIES)}")


__all__ = ["Domain", "PlanningInputError", "domain_for"]
