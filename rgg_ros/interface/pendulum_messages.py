"""The inverted pendulum's planned cart and pole as a nav_msgs/Path (messages only: no node).

One pose per control step at ``stamp_ns + h * dt``: x is the cart's planned position on its rail,
the orientation the pole's planned angle as a rotation about y (0: upright). The joint trajectory
and the markers are locomotion's (``rgg_ros.interface.locomotion_messages``).
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from rgg_ros.interface.messages import NS_PER_S, header

CART, POLE = "slider", "hinge"


def cart_path(states: np.ndarray, observations, dt: float, frame_id: str, stamp_ns: int) -> Path:
    states = np.asarray(states, dtype=np.float64)
    observations = list(observations)
    x = states[:, observations.index(CART)]
    angle = states[:, observations.index(POLE)]
    step_ns = round(dt * NS_PER_S)
    poses = []
    for h, (px, qy, qw) in enumerate(zip(x.tolist(), np.sin(angle / 2).tolist(), np.cos(angle / 2).tolist())):
        pose = PoseStamped(header=header(frame_id, stamp_ns + h * step_ns))
        pose.pose.position.x, pose.pose.orientation.y, pose.pose.orientation.w = px, qy, qw
        poses.append(pose)
    return Path(header=header(frame_id, stamp_ns), poses=poses)
