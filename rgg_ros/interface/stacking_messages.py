"""Kuka block stacking states and plans to ROS messages and back (messages only: no node, no init).

- joint_states: sensor_msgs/JointState of the 7 iiwa joints (``lbr_iiwa_joint_1`` .. ``_7``),
  positions and velocities.
- block_poses: geometry_msgs/PoseArray, one pose per block (block 0 first), in the world frame.
- observation: the labelled Float32MultiArray of ``locomotion_messages`` with the 39 state names
  (``joint_1`` .. ``joint_7``, then per block ``block<i>_x, _y, _z, _qx, _qy, _qz, _qw, _attached``).
- plan_joint_trajectory: trajectory_msgs/JointTrajectory of the 7 arm joints only (what a
  joint_trajectory_controller takes), one point per planned knot at ``knot * stride * control_dt``:
  the planned angles and velocities (central differences of the angles; 0 at the last point,
  where the arm comes to rest).
- plan_attach: trajectory_msgs/JointTrajectory over ``block0_attach`` .. ``block3_attach`` with
  the same stamp and times: the planned attach value of each block per knot (above 0.5 the end
  effector holds that block: the gripper command).
- plan: nav_msgs/Path of the planned end-effector poses (forward kinematics of the planned joints),
  one per knot; plan_markers: a line strip through them, coloured by attribution.
Readers accept rclpy messages and the ones rosbags deserializes (same field names).
"""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseArray, PoseStamped
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from rgg_ros.interface.locomotion_messages import TrajectoryArrays, joint_trajectory_arrays
from rgg_ros.interface.messages import (MARKER_NAMESPACE, NS_PER_S, attribution_colors, header, stamp_to_ns)

N_ARM_JOINTS = 7
N_BLOCKS = 4
ARM_JOINTS = tuple(f"lbr_iiwa_joint_{j + 1}" for j in range(N_ARM_JOINTS))
ATTACH_JOINTS = tuple(f"block{b}_attach" for b in range(N_BLOCKS))
# Where a planned state (39 values) keeps the joints and each block's attached flag
BLOCK_FIELDS = 8
ATTACHED_COLUMNS = tuple(N_ARM_JOINTS + b * BLOCK_FIELDS + 7 for b in range(N_BLOCKS))
EE_MARKER_WIDTH = 0.01     # m: a line strip through the planned end effector


def _duration_fields(ns: int) -> tuple[int, int]:
    return divmod(int(ns), NS_PER_S)


# ------------------------------------------------------------------ states
def block_poses_msg(positions, quaternions, frame_id: str, stamp_ns: int) -> PoseArray:
    """(4, 3) positions and (4, 4) quaternions (x y z w) as a PoseArray."""
    msg = PoseArray(header=header(frame_id, stamp_ns))
    for p, q in zip(np.asarray(positions, np.float64).tolist(), np.asarray(quaternions, np.float64).tolist()):
        pose = Pose()
        pose.position.x, pose.position.y, pose.position.z = p
        pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w = q
        msg.poses.append(pose)
    return msg


def block_poses_arrays(msg) -> tuple[np.ndarray, np.ndarray, int]:
    """(positions (B, 3), quaternions (B, 4), stamp_ns) of a PoseArray."""
    pos = [[p.position.x, p.position.y, p.position.z] for p in msg.poses]
    quat = [[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w] for p in msg.poses]
    return (np.array(pos, np.float64).reshape(-1, 3), np.array(quat, np.float64).reshape(-1, 4),
            stamp_to_ns(msg.header.stamp))


# ------------------------------------------------------------------ plans
def _knot_points(rows: np.ndarray, step_ns: int, velocities: np.ndarray | None = None) -> list:
    points = []
    for k, row in enumerate(rows.tolist()):
        point = JointTrajectoryPoint(positions=row)
        if velocities is not None:
            point.velocities = velocities[k].tolist()
        point.time_from_start.sec, point.time_from_start.nanosec = _duration_fields(k * step_ns)
        points.append(point)
    return points


def plan_joint_trajectory(states: np.ndarray, stride: int, dt: float, frame_id: str, stamp_ns: int) -> JointTrajectory:
    """The arm's part of a plan: point k holds knot k's 7 joint angles and velocities, at ``k * stride * dt``."""
    states = np.asarray(states, dtype=np.float64)
    angles = states[:, :N_ARM_JOINTS]
    step_ns = round(stride * dt * NS_PER_S)
    velocities = (np.gradient(angles, stride * dt, axis=0) if len(angles) > 1 else np.zeros_like(angles))
    velocities[-1] = 0.0      # past its last point the arm holds the last target
    return JointTrajectory(header=header(frame_id, stamp_ns), joint_names=list(ARM_JOINTS),
                           points=_knot_points(angles, step_ns, velocities))


def attach_trajectory(states: np.ndarray, stride: int, dt: float, frame_id: str, stamp_ns: int) -> JointTrajectory:
    """The gripper's part of a plan: point k holds knot k's planned attach value of each block."""
    states = np.asarray(states, dtype=np.float64)
    return JointTrajectory(header=header(frame_id, stamp_ns), joint_names=list(ATTACH_JOINTS),
                           points=_knot_points(states[:, list(ATTACHED_COLUMNS)], round(stride * dt * NS_PER_S)))


def empty_joint_trajectory(frame_id: str, stamp_ns: int) -> JointTrajectory:
    """What a state that cannot be planned gets: no points, stamped with that state."""
    return JointTrajectory(header=header(frame_id, stamp_ns), joint_names=list(ARM_JOINTS))


def empty_attach_trajectory(frame_id: str, stamp_ns: int) -> JointTrajectory:
    return JointTrajectory(header=header(frame_id, stamp_ns), joint_names=list(ATTACH_JOINTS))


def end_effector_path(positions: np.ndarray, quaternions: np.ndarray, step_s: float, frame_id: str,
                      stamp_ns: int) -> Path:
    """(K, 3) planned end-effector positions and (K, 4) quaternions, pose k at ``stamp + k * step_s``."""
    step_ns = round(step_s * NS_PER_S)
    poses = []
    for k, (p, q) in enumerate(zip(np.asarray(positions, np.float64).tolist(),
                                   np.asarray(quaternions, np.float64).tolist())):
        pose = PoseStamped(header=header(frame_id, stamp_ns + k * step_ns))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = p
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = q
        poses.append(pose)
    return Path(header=header(frame_id, stamp_ns), poses=poses)


def path_positions(path) -> np.ndarray:
    """(N, 3) positions of a Path's poses."""
    return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses],
                    dtype=np.float64).reshape(-1, 3)


def end_effector_markers(path: Path, values: np.ndarray, available: bool) -> MarkerArray:
    """A LINE_STRIP through the planned end effector, one colour per knot from the attribution."""
    marker = Marker(header=path.header, ns=MARKER_NAMESPACE, id=0, type=Marker.LINE_STRIP, action=Marker.ADD)
    marker.pose.orientation.w = 1.0
    marker.scale.x = EE_MARKER_WIDTH
    marker.points = [Point(x=p.pose.position.x, y=p.pose.position.y, z=p.pose.position.z) for p in path.poses]
    colors = attribution_colors(values, available)
    marker.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in colors[:len(marker.points)]]
    if marker.colors:
        marker.color = marker.colors[0]
    return MarkerArray(markers=[marker])


# A plan's parts are read back as any JointTrajectory is (the attach part's velocities and
# efforts come back empty): the arm's 7 joint targets per point, the 4 attach values per point.
StackingTrajectory = TrajectoryArrays
stacking_trajectory_arrays = joint_trajectory_arrays
