"""The bridge's simulated time on ``/clock``: a SimClock whose every step goes out as
rosgraph_msgs/Clock, so ``use_sim_time`` nodes follow the simulation."""
from __future__ import annotations

from rosgraph_msgs.msg import Clock

from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import ns_to_stamp
from rgg_ros.interface.qos import qos_profile
from sim_bridge.sim_clock import SimClock


class ClockPublisher:
    """Simulated time of ``node``'s simulator (step ``dt_s``), published at every change."""

    def __init__(self, node, dt_s: float):
        self.clock = SimClock(dt_s)
        self._pub = node.create_publisher(Clock, itf.CLOCK.name, qos_profile(itf.CLOCK))
        self._publish(self.clock.now_ns)

    @property
    def now_ns(self) -> int:
        return self.clock.now_ns

    def advance(self, steps: int = 1) -> int:
        """Step the simulated time on and publish it; the new time (ns)."""
        now = self.clock.advance(steps)
        self._publish(now)
        return now

    def _publish(self, now_ns: int) -> None:
        self._pub.publish(Clock(clock=ns_to_stamp(now_ns)))
