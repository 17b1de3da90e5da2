"""sim_bridge_node's /tf (map -> odom -> base_link) composes to the pose its odometry gives."""
import threading

import numpy as np
import pytest
from nav_msgs.msg import Odometry
from rclpy import create_node

from rgg_ros.harness.launcher import SIM_BRIDGE_MODULE, NodeProcess
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.interface import topics as itf
from rgg_ros.interface.messages import odometry_state, stamp_to_ns
from rgg_ros.interface.qos import reader_profile
from rgg_ros.nodes.frames import in_planning_frame
from rgg_ros.nodes.tf_listener import TfListener
from rgg_ros.interface.tf_buffer import TransformBuffer

STARTUP_S = 60.0
STATES = 40
CHECKED = 10   # odometries checked against the TF of their own stamp
OFFSET = {"odom_x": 0.5, "odom_y": -0.25, "odom_yaw": 0.6}   # odom away from map, turned
SIM = {"env": "maze2d-umaze", "rate": 25.0, "wait_for_plan": False, **OFFSET}


class Odometries:
    def __init__(self, node):
        self.messages, self._cond = [], threading.Condition()
        node.create_subscription(Odometry, itf.ODOM.name, self._on, reader_profile(itf.ODOM))

    def _on(self, msg):
        with self._cond:
            self.messages.append(msg)
            self._cond.notify_all()

    def wait(self, n, timeout_s):
        """The messages once there are ``n`` (fewer after the timeout)."""
        with self._cond:
            self._cond.wait_for(lambda: len(self.messages) >= n, timeout_s)
            return list(self.messages)


@pytest.mark.parametrize("domain_id, odom_frame", [(202, ""), (203, "odom")])
def test_the_bridges_tf_composes_to_its_odometry_pose(tmp_path, domain_id, odom_frame):
    params = {**SIM, **({"odom_frame": odom_frame} if odom_frame else {})}   # '' is the default
    bridge = NodeProcess(itf.SIM_BRIDGE_NODE_NAME, SIM_BRIDGE_MODULE, params, domain_id, tmp_path / "sim.log")
    with spinning_context(domain_id) as ros, bridge:
        listener_node = ros.add(create_node("tf_reader", context=ros.context))
        buffer = TransformBuffer(cache_time_s=600.0)   # every transform of the run stays looked up
        TfListener(listener_node, buffer)
        odometries = Odometries(listener_node)
        messages = odometries.wait(STATES, STARTUP_S)
        assert len(messages) >= STATES, bridge.log_tail()
    map_to_odom = buffer.lookup("map", "odom").transform
    np.testing.assert_allclose(map_to_odom.translation[:2], [0.5, -0.25], atol=1e-12)
    assert map_to_odom.yaw == pytest.approx(0.6)
    checked, tf_stamps = 0, set(buffer.stamps("base_link"))
    for msg in messages:
        stamp = stamp_to_ns(msg.header.stamp)
        if stamp not in tf_stamps:   # a reader under load may miss a transform: never compare an interpolated one
            continue
        assert msg.header.frame_id == (odom_frame or "map") and msg.child_frame_id == "base_link"
        base = buffer.lookup("map", "base_link", stamp).transform   # map -> odom -> base_link at the state's time
        state = in_planning_frame("start", odometry_state(msg), msg.header.frame_id, stamp, "map", 0.0, buffer)
        np.testing.assert_allclose(base.apply_point((0.0, 0.0)), state[:2], atol=1e-9)
        assert base.yaw == pytest.approx(0.0, abs=1e-9)            # the ball is turned as the map
        # the twist is given in base_link, whose axes are the map's: in map it reads the same
        np.testing.assert_allclose(state[2:], [msg.twist.twist.linear.x, msg.twist.twist.linear.y], atol=1e-9)
        checked += 1
    assert checked >= CHECKED, f"{checked} of {len(messages)} odometries had the transform of their stamp"
    if odom_frame:   # the pose in odom is not the map pose: the offset was applied
        last = messages[-1].pose.pose.position
        assert not np.allclose([last.x, last.y], base.apply_point((0.0, 0.0)), atol=1e-3)
