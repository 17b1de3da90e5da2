"""Waiting on other nodes from a program: service calls, lifecycle state, discovery.

The calling node must be spun by an executor on another thread (as in the demo, the node
benchmark and the tests: ``ros_context.SpinningContext``); these helpers only wait.
"""
from __future__ import annotations

import threading
import time
from typing import Callable

from lifecycle_msgs.srv import GetState
from rclpy.node import Node

ACTIVE_LABEL = "active"
POLL_S = 0.1          # between polls while waiting
CALL_TIMEOUT_S = 2.0  # one lifecycle GetState call


def call_service(client, request, timeout_s: float):
    """Call and wait for the response (None on timeout)."""
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _: done.set())
    if not done.wait(timeout_s):
        future.cancel()
        return None
    return future.result()


def lifecycle_state(node: Node, target: str, timeout_s: float = CALL_TIMEOUT_S) -> str | None:
    """The target node's state label ('active', ...), or None if its service did not answer."""
    client = node.create_client(GetState, f"/{target}/get_state")
    try:
        if not client.wait_for_service(timeout_sec=timeout_s):
            return None
        response = call_service(client, GetState.Request(), timeout_s)
        return None if response is None else response.current_state.label
    finally:
        node.destroy_client(client)


def wait_until_active(node: Node, target: str, timeout_s: float,
                      alive: Callable[[], bool] = lambda: True) -> bool:
    """Poll until ``target`` reports active; False on timeout or once ``alive()`` turns False."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and alive():
        if lifecycle_state(node, target) == ACTIVE_LABEL:
            return True
        time.sleep(POLL_S)
    return False


def wait_for_subscribers(publisher, count: int = 1, timeout_s: float = CALL_TIMEOUT_S) -> bool:
    """Until ``count`` subscriptions matched the publisher (a volatile reader gets nothing that was
    published before it matched); False on timeout."""
    deadline = time.monotonic() + timeout_s
    while publisher.get_subscription_count() < count:
        if time.monotonic() > deadline:
            return False
        time.sleep(POLL_S / 10)
    return True
