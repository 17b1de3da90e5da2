"""Interface packages a node can run without: nav2_msgs and tf2_msgs are part of a full ROS 2
install, and this package's venv builds them (``scripts/build_interfaces.sh``); where neither is
there, the node serves what it can and says once what it does not."""
from __future__ import annotations

import importlib

BUILT_BY = ("a full ROS 2 install has it; in this package's venv, make setup builds it: "
            "scripts/build_interfaces.sh")


def missing_reason(module: str, names: tuple[str, ...], consequence: str) -> str | None:
    """Why ``names`` cannot be imported from ``module`` ("<module> is not importable (...): <consequence>
    (...)"), or None where they can."""
    try:
        imported = importlib.import_module(module)
        for name in names:
            getattr(imported, name)
    except (ImportError, AttributeError) as e:
        return f"{module.split('.')[0]} is not importable ({e}): {consequence} ({BUILT_BY})"
    return None
