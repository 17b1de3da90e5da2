"""Locomotion states and plans to ROS messages and back (messages only: no node, no init).

Names follow the planning domain's layout: observations are ``root_z, root_angle, <joint>...``
then ``root_vx, root_vz, root_vangle, <joint>_vel...``; actions are ``<joint>_torque``.

- observation: std_msgs/Float32MultiArray whose ``layout.dim[0].label`` lists the value names
  (comma-separated) and ``layout.dim[1].label`` is ``stamp_ns=<ns>``, the time the state was
  measured: a Float32MultiArray has no header, and the planner stamps its plan with it. A third,
  ``step=<t>``, says which control step of its episode the state is: the planner then draws the
  plan with the seed ``rgg eval`` uses at that step, so an episode over ROS is the same episode.
- joint_states: sensor_msgs/JointState with every joint of the body (the root's x, z and angle
  first), positions and velocities.
- plan_joint_trajectory: trajectory_msgs/JointTrajectory over the actuated joints; point h holds
  the planned positions, velocities and torques (effort) of control step h, at ``h * dt``.
- plan (torso): nav_msgs/Path of the planned torso in the x-z plane: x integrated from root_vx
  (0 at the start state: the observation has no x), z = root_z, the pitch as a rotation about y;
  plan_markers: a line strip through it, coloured by attribution.
Readers accept rclpy messages and the ones rosbags deserializes (same field names).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import Point, PoseStamped
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, Float32MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from rgg_ros.interface.messages import (MARKER_LINE_WIDTH, MARKER_NAMESPACE, NS_PER_S, attribution_colors, header,
                                       stamp_to_ns)

NAME_SEPARATOR = ","
STAMP_LABEL_PREFIX = "stamp_ns="
STEP_LABEL_PREFIX = "step="
GOAL_LABEL_PREFIX = "goal="       # a task's goal where the state has none (stacking: the goal order)
VELOCITY_SUFFIX = "_vel"
TORQUE_SUFFIX = "_torque"
FORCE_SUFFIX = "_force"           # an action on a slide joint (the inverted pendulum's cart)
ACTION_SUFFIXES = (TORQUE_SUFFIX, FORCE_SUFFIX)
ROOT_Z, ROOT_ANGLE, ROOT_VX = "root_z", "root_angle", "root_vx"


# ------------------------------------------------------------------ observation
def observation_msg(values, names, stamp_ns: int, step: int | None = None, goal=None) -> Float32MultiArray:
    """A labelled observation: the value names, the stamp of the state, its step and the episode's
    goal (when given: comma-separated numbers, e.g. a stacking goal order)."""
    values = np.asarray(values, dtype=np.float32).reshape(-1)
    names = tuple(names)
    if len(names) != len(values):
        raise ValueError(f"{len(values)} values but {len(names)} names")
    msg = Float32MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=NAME_SEPARATOR.join(names), size=len(values), stride=len(values)),
                      MultiArrayDimension(label=f"{STAMP_LABEL_PREFIX}{int(stamp_ns)}", size=1, stride=1)]
    if step is not None:
        msg.layout.dim.append(MultiArrayDimension(label=f"{STEP_LABEL_PREFIX}{int(step)}", size=1, stride=1))
    if goal is not None:
        text = NAME_SEPARATOR.join(str(int(g)) if float(g).is_integer() else repr(float(g))
                                   for g in np.asarray(goal, dtype=np.float64).reshape(-1))
        msg.layout.dim.append(MultiArrayDimension(label=f"{GOAL_LABEL_PREFIX}{text}", size=1, stride=1))
    msg.data = values.tolist()
    return msg


@dataclass(frozen=True)
class LabelledObservation:
    values: np.ndarray              # float64
    names: tuple[str, ...] | None   # None: the message names no values
    stamp_ns: int | None            # None: the message carries no stamp
    step: int | None = None         # the control step of its episode, where the message says it
    goal: np.ndarray | None = None  # the episode's goal, where the message says it (stacking: the goal order)


def observation_from_msg(msg) -> LabelledObservation:
    """The values, names and stamp of an observation. A plain Float32MultiArray (no layout, as
    ``ros2 topic pub`` sends one) has neither names nor stamp; a label that is not ours is ignored."""
    names, stamp, step, goal = None, None, None, None
    for dim in msg.layout.dim:
        label = str(dim.label)
        if label.startswith(GOAL_LABEL_PREFIX):
            goal = _label_numbers(label, GOAL_LABEL_PREFIX)
        elif label.startswith(STAMP_LABEL_PREFIX):
            stamp = _label_integer(label, STAMP_LABEL_PREFIX, "stamp")
        elif label.startswith(STEP_LABEL_PREFIX):
            step = _label_integer(label, STEP_LABEL_PREFIX, "step")
        elif NAME_SEPARATOR in label and names is None:
            names = tuple(n.strip() for n in label.split(NAME_SEPARATOR))
    return LabelledObservation(np.asarray(msg.data, dtype=np.float64), names, stamp, step, goal)


MAX_GOAL_VALUES = 64


def _label_numbers(label: str, prefix: str) -> np.ndarray:
    parts = label[len(prefix):].split(NAME_SEPARATOR)
    if len(parts) > MAX_GOAL_VALUES:
        raise ValueError(f"observation goal label holds {len(parts)} values, more than {MAX_GOAL_VALUES}")
    try:
        return np.array([float(p) for p in parts], dtype=np.float64)
    except ValueError:
        raise ValueError(f"observation goal label {label[:80]!r} is not {prefix}<number>,<number>,...") from None


def _label_integer(label: str, prefix: str, what: str) -> int:
    try:
        value = int(label[len(prefix):])
    except ValueError:
        raise ValueError(f"observation {what} label {label[:80]!r} is not {prefix}<integer>") from None
    if value < 0:
        raise ValueError(f"observation {what} must be >= 0, got {value}")
    return value


# ------------------------------------------------------------------ joint states
def joint_state_msg(names, positions, velocities, stamp_ns: int, frame_id: str = "") -> JointState:
    msg = JointState(header=header(frame_id, stamp_ns), name=list(names))
    msg.position = np.asarray(positions, dtype=np.float64).tolist()
    msg.velocity = np.asarray(velocities, dtype=np.float64).tolist()
    return msg


def joint_state_arrays(msg) -> tuple[tuple[str, ...], np.ndarray, np.ndarray, int]:
    """(names, positions, velocities, stamp_ns) of a JointState."""
    return (tuple(msg.name), np.asarray(msg.position, dtype=np.float64),
            np.asarray(msg.velocity, dtype=np.float64), stamp_to_ns(msg.header.stamp))


# Observation names of velocities whose joint is not ``<name>`` minus VELOCITY_SUFFIX (the root's).
ROOT_VELOCITY_JOINTS = {"root_vx": "root_x", "root_vz": ROOT_Z, "root_vangle": ROOT_ANGLE}


def observed_joint(name: str) -> tuple[str, bool]:
    """(joint, is_velocity) an observation value reads: ``thigh`` -> thigh's position, ``thigh_vel``
    -> its velocity, ``root_vx`` -> root_x's velocity."""
    if name in ROOT_VELOCITY_JOINTS:
        return ROOT_VELOCITY_JOINTS[name], True
    if name.endswith(VELOCITY_SUFFIX):
        return name[:-len(VELOCITY_SUFFIX)], True
    return name, False


def observation_from_joint_state(msg, observation_names, velocity_clip: float | None = None) -> LabelledObservation:
    """The observation a JointState holds, matched by joint name (any order, other joints
    ignored), stamped with its header; velocities clipped to +-``velocity_clip`` as the simulator's
    observation clips them. ValueError names a missing joint or a message whose arrays disagree."""
    names, positions, velocities, stamp = joint_state_arrays(msg)
    if len(positions) != len(names) or len(velocities) != len(names):
        raise ValueError(f"joint_states names {len(names)} joints but carries {len(positions)} positions and "
                         f"{len(velocities)} velocities: the state needs both for each joint")
    index = {n: i for i, n in enumerate(names)}
    values = np.empty(len(observation_names), dtype=np.float64)
    for k, name in enumerate(observation_names):
        joint, is_velocity = observed_joint(name)
        if joint not in index:
            raise ValueError(f"joint_states has no joint {joint!r} (for the state's {name}); it names "
                             f"{', '.join(names)[:200] or 'none'}")
        values[k] = (velocities if is_velocity else positions)[index[joint]]
        if is_velocity and velocity_clip is not None:
            values[k] = np.clip(values[k], -velocity_clip, velocity_clip)
    return LabelledObservation(values, tuple(observation_names), stamp or None)


# ------------------------------------------------------------------ plans
@dataclass(frozen=True)
class JointLayout:
    """Where each actuated joint's position and velocity are in an observation."""

    joints: tuple[str, ...]
    position_index: tuple[int, ...]
    velocity_index: tuple[int, ...]

    @classmethod
    def of(cls, observations, actions) -> "JointLayout":
        """From a domain's layout: action ``<joint>_torque`` (or ``_force``) drives observations
        ``<joint>`` and ``<joint>_vel``. ValueError naming a joint the observations lack."""
        observations = list(observations)
        joints = tuple(_action_joint(a) for a in actions)
        missing = [j for j in joints if j not in observations or j + VELOCITY_SUFFIX not in observations]
        if missing:
            raise ValueError(f"no position or velocity observation for joint(s) {', '.join(missing)}")
        return cls(joints, tuple(observations.index(j) for j in joints),
                   tuple(observations.index(j + VELOCITY_SUFFIX) for j in joints))


def _action_joint(action: str) -> str:
    for suffix in ACTION_SUFFIXES:
        if action.endswith(suffix):
            return action[:-len(suffix)]
    return action


def _duration_fields(ns: int) -> tuple[int, int]:
    return divmod(int(ns), NS_PER_S)


def plan_joint_trajectory(states: np.ndarray, actions: np.ndarray, joints: JointLayout, dt: float,
                          frame_id: str, stamp_ns: int) -> JointTrajectory:
    """Point h: the positions and velocities of knot h, the torque planned there (effort), at h * dt."""
    states = np.asarray(states, dtype=np.float64)
    actions = np.asarray(actions, dtype=np.float64)
    if len(actions) != len(states):
        raise ValueError(f"{len(states)} planned states but {len(actions)} planned actions")
    positions = states[:, list(joints.position_index)].tolist()
    velocities = states[:, list(joints.velocity_index)].tolist()
    step_ns = round(dt * NS_PER_S)
    points = []
    for h, (q, v, a) in enumerate(zip(positions, velocities, actions.tolist())):
        point = JointTrajectoryPoint(positions=q, velocities=v, effort=a)
        point.time_from_start.sec, point.time_from_start.nanosec = _duration_fields(h * step_ns)
        points.append(point)
    return JointTrajectory(header=header(frame_id, stamp_ns), joint_names=list(joints.joints), points=points)


def empty_joint_trajectory(joints: JointLayout, frame_id: str, stamp_ns: int) -> JointTrajectory:
    """What a state that cannot be planned gets: no points, stamped with that state."""
    return JointTrajectory(header=header(frame_id, stamp_ns), joint_names=list(joints.joints))


@dataclass(frozen=True)
class TrajectoryArrays:
    joint_names: tuple[str, ...]
    stamp_ns: int
    times_ns: np.ndarray            # (N,) time_from_start
    positions: list                 # per point, as received (lengths unchecked)
    velocities: list
    efforts: list


def joint_trajectory_arrays(msg) -> TrajectoryArrays:
    """A JointTrajectory's fields as python lists: the caller checks their lengths and values."""
    pts = msg.points
    return TrajectoryArrays(tuple(msg.joint_names), stamp_to_ns(msg.header.stamp),
                            np.array([stamp_to_ns(p.time_from_start) for p in pts], dtype=np.int64),
                            [list(p.positions) for p in pts], [list(p.velocities) for p in pts],
                            [list(p.effort) for p in pts])


def torso_path(states: np.ndarray, observations, dt: float, frame_id: str, stamp_ns: int) -> Path:
    """The planned torso in the x-z plane, one pose per control step at ``stamp_ns + h * dt``."""
    states = np.asarray(states, dtype=np.float64)
    observations = list(observations)
    vx = states[:, observations.index(ROOT_VX)]
    x = np.concatenate([[0.0], np.cumsum(vx[:-1] * dt)])
    z = states[:, observations.index(ROOT_Z)]
    pitch = states[:, observations.index(ROOT_ANGLE)]
    step_ns = round(dt * NS_PER_S)
    poses = []
    for h, (px, pz, qy, qw) in enumerate(zip(x.tolist(), z.tolist(), np.sin(pitch / 2).tolist(),
                                             np.cos(pitch / 2).tolist())):
        pose = PoseStamped(header=header(frame_id, stamp_ns + h * step_ns))
        p, q = pose.pose.position, pose.pose.orientation
        p.x, p.z, q.y, q.w = px, pz, qy, qw
        poses.append(pose)
    return Path(header=header(frame_id, stamp_ns), poses=poses)


def torso_markers(path: Path, values: np.ndarray, available: bool) -> MarkerArray:
    """A LINE_STRIP through the planned torso positions, one colour per knot from the attribution."""
    marker = Marker(header=path.header, ns=MARKER_NAMESPACE, id=0, type=Marker.LINE_STRIP, action=Marker.ADD)
    marker.pose.orientation.w = 1.0
    marker.scale.x = MARKER_LINE_WIDTH
    marker.points = [Point(x=p.pose.position.x, y=0.0, z=p.pose.position.z) for p in path.poses]
    marker.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in attribution_colors(values, available)]
    marker.color = marker.colors[0]
    return MarkerArray(markers=[marker])


def path_xz_pitch(path) -> np.ndarray:
    """(N, 3) x, z and pitch of a torso Path's poses."""
    rows = [[p.pose.position.x, p.pose.position.z, 2.0 * math.atan2(p.pose.orientation.y, p.pose.orientation.w)]
            for p in path.poses]
    return np.array(rows, dtype=np.float64).reshape(-1, 3)
