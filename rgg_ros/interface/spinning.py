"""Spinning a node so that one failing callback never ends it (both nodes use this)."""
from __future__ import annotations

from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException

from rgg_ros.interface.topics import MAX_ECHO_CHARS, clip


def spin_containing_errors(executor, node, report: Callable[[str], None] | None = None) -> None:
    """Spin until shutdown. rclpy's executor re-raises a callback's exception from spin (an invalid
    lifecycle transition, a failed response, a malformed message): log it, pass it to ``report``
    (e.g. a /diagnostics publisher) and go on."""
    while rclpy.ok():
        try:
            executor.spin()
            return
        except (KeyboardInterrupt, ExternalShutdownException):
            raise
        except Exception as e:
            reason = clip(f"{type(e).__name__}: {e}", MAX_ECHO_CHARS * 4)
            node.get_logger().error(f"a callback failed (the node keeps running): {reason}")
            if report is not None:
                report(f"callback failed: {reason}")
