"""Diffuser: unguided samples; it has no criterion to choose among them, so it keeps the first."""
from __future__ import annotations

from rgg_ros.methods.selection import MethodContext, Selection


def build(name: str, ctx: MethodContext) -> Selection:
    return Selection()
