"""Which lifecycle transition a change_state request asks for, and whether the current state has it.

rclpy raises out of its change_state service for a transition the current state does not have
(activate while active, an unknown id): the caller gets no response and waits for its timeout.
The node checks the request here first and answers such a request ``success=False`` at once.
Plain python: the state machine's transitions come in as (id, label) pairs.
"""
from __future__ import annotations

from rgg_ros.interface.topics import clip


def transition_refusal(transition_id: int, label: str, state: str,
                       available: list[tuple[int, str]]) -> str | None:
    """Why the transition (named by ``label`` when one is given, as rclpy resolves it, else by
    ``transition_id``) cannot be taken from ``state``; None if it can."""
    offered = ", ".join(f"{name} ({tid})" for tid, name in available) or "none"
    if label:
        if any(name == label for _, name in available):
            return None
        return f"transition {clip(repr(label))} is not available in state {state} (available: {offered})"
    if any(tid == transition_id for tid, _ in available):
        return None
    return f"transition id {transition_id} is not available in state {state} (available: {offered})"
