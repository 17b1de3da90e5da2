"""Planning domains: one module per task family, its class named in the family table.

``domain_for("maze2d-large")`` returns the Maze2D domain bound to that map, ``domain_for("hopper-medium")``
the locomotion domain of that robot and dataset. A new family adds its module and its row to
``rgg_ros.families.FAMILIES``; the planner, evaluation and nodes need no change.
"""
from __future__ import annotations

from rgg_ros.domains.base import Domain, PlanningInputError


def domain_for(env: str) -> Domain:
    """The domain of ``env``; ValueError naming the env forms for a name no family plans."""
    from rgg_ros.families import env_part  # the table names this package's classes

    return env_part(str(env), "domain")(env)


__all__ = ["Domain", "PlanningInputError", "domain_for"]
