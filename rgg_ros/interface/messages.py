"""Plans, attributions and diagnostics to ROS messages and back (messages only: no node, no init).

Plan -> nav_msgs/Path: one stamped pose per simulator step along the interpolated waypoints, the
first at the start state's time, facing along the motion; Plan -> MultiDOFJointTrajectory: the
same points with the planned velocities (which a Path cannot carry). Attribution -> Float32MultiArray with
one value per transition of the planned knots and a labelled layout. Plan -> MarkerArray: one
line strip through the knots, coloured by attribution. Readers here accept both rclpy messages
and the ones rosbags deserializes (same field names; the level is bytes in one, int in the other).
"""
from __future__ import annotations

import math
import struct
from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped, Transform, Twist
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import ColorRGBA, Float32MultiArray, Header, MultiArrayDimension
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

if TYPE_CHECKING:  # the simulator side imports this module too, and must not pay for torch
    from rgg_ros.planner import Plan

SIMULATOR_STEP_S = 0.01      # Maze2D (PointMaze) dt: one waypoint per simulator step
NS_PER_S = 1_000_000_000
MIN_HEADING_MOVE = 1e-9      # moves shorter than this keep the previous heading
MARKER_LINE_WIDTH = 0.05     # world units (a cell is 1.0, the ball's radius 0.1)
MARKER_NAMESPACE = "plan"
# Colour ramp of the markers (matplotlib's coolwarm ends): low attribution blue, high red;
# a plan without attribution is drawn in one neutral grey.
LOW_COLOR = (0.23, 0.30, 0.75, 1.0)
HIGH_COLOR = (0.71, 0.02, 0.15, 1.0)
NO_ATTRIBUTION_COLOR = (0.5, 0.5, 0.5, 1.0)

LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR}


# ------------------------------------------------------------------ time
def ns_to_stamp(ns: int) -> Time:
    return Time(sec=int(ns // NS_PER_S), nanosec=int(ns % NS_PER_S))


def stamp_to_ns(stamp) -> int:
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


class MalformedMessage(ValueError):
    """A serialized message too short or inconsistent to read (a raw message from a faulty peer)."""


def _readable(read):
    """``read(raw, ...)``, with a message it cannot read refused as MalformedMessage."""
    def guarded(raw: bytes, *args):
        try:
            return read(raw, *args)
        except (struct.error, IndexError, TypeError) as e:
            raise MalformedMessage(f"malformed message ({len(raw) if hasattr(raw, '__len__') else '?'} bytes: "
                                   f"{e})") from None
    guarded.__doc__, guarded.__name__ = read.__doc__, read.__name__
    return guarded


def deserialize_plan(raw: bytes, msg_type):
    """``raw`` as a ``msg_type`` message; MalformedMessage where the bytes do not hold one."""
    from rclpy.serialization import deserialize_message

    try:
        return deserialize_message(raw, msg_type)
    except Exception as e:   # rclpy raises its own error types for bytes that are no such message
        raise MalformedMessage(f"malformed {msg_type.__name__} ({len(raw)} bytes): {type(e).__name__}: {e}") from None


@_readable
def cdr_header_stamp_ns(raw: bytes) -> int:
    """The header stamp of a serialized message that starts with a std_msgs/Header, read without
    deserializing the rest (a 381-pose Path takes milliseconds to deserialize in Python).
    CDR: a 4-byte encapsulation (byte 1: 1 little-, 0 big-endian), then int32 sec, uint32 nanosec."""
    order = "<" if raw[1] == 1 else ">"
    sec, nanosec = struct.unpack_from(order + "iI", raw, 4)
    return sec * NS_PER_S + nanosec


def _cdr_order(raw: bytes) -> str:
    return "<" if raw[1] == 1 else ">"


def _cdr_after_string(raw: bytes, offset: int, order: str) -> int:
    """Offset (from the data's start, after the encapsulation) just past the string at ``offset``,
    aligned to 4 for what follows (every field that follows in our messages is 4-aligned)."""
    (length,) = struct.unpack_from(order + "I", raw, 4 + offset)
    return (offset + 4 + length + 3) & ~3


@_readable
def cdr_sequence_length(raw: bytes, strings_before: int = 0) -> int:
    """The length of the first sequence after a std_msgs/Header, read from the serialized message
    (nav_msgs/Path: its poses); ``strings_before``: 1 for MultiDOFJointTrajectory, whose points
    come after the joint_names sequence of strings. A receiver bounds a plan with it before
    deserializing: a plan of a million points takes seconds and gigabytes to turn into Python."""
    order = _cdr_order(raw)
    offset = _cdr_after_string(raw, 8, order)    # sec, nanosec, then the frame id
    for _ in range(strings_before):
        (count,) = struct.unpack_from(order + "I", raw, 4 + offset)
        offset += 4
        for _ in range(count):
            offset = _cdr_after_string(raw, offset, order)
    (length,) = struct.unpack_from(order + "I", raw, 4 + offset)
    return length


def header(frame_id: str, stamp_ns: int) -> Header:
    return Header(frame_id=frame_id, stamp=ns_to_stamp(stamp_ns))


def odometry_msg(state, stamp_ns: int, frame_id: str, child_frame_id: str, yaw: float = 0.0) -> Odometry:
    """(x, y, vx, vy) as Odometry: (x, y) in ``frame_id``, the body turned by ``yaw`` there, and
    (vx, vy) as the twist in ``child_frame_id``'s axes. The ball does not rotate: turned as the
    map (identity orientation in it), the child frame has the map's axes."""
    msg = Odometry(header=header(frame_id, stamp_ns), child_frame_id=child_frame_id)
    msg.pose.pose.position.x, msg.pose.pose.position.y = float(state[0]), float(state[1])
    msg.pose.pose.orientation.z, msg.pose.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(state[2]), float(state[3])
    return msg


def goal_msg(goal_xy, stamp_ns: int, frame_id: str) -> PoseStamped:
    msg = PoseStamped(header=header(frame_id, stamp_ns))
    msg.pose.position.x, msg.pose.position.y = float(goal_xy[0]), float(goal_xy[1])
    msg.pose.orientation.w = 1.0
    return msg


# ------------------------------------------------------------------ poses
def quaternion_yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def headings(xy: np.ndarray) -> np.ndarray:
    """Yaw of the motion at each point: towards the next point; the last keeps the one before.

    Where the path does not move (a rest at the goal), the previous heading is kept, so a pose
    never spins to an arbitrary angle; points before the first move face where the path first
    goes; a path that never moves faces along +x.
    """
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if len(xy) < 2:
        return np.zeros(len(xy))
    steps = np.diff(xy, axis=0)
    moving = np.hypot(steps[:, 0], steps[:, 1]) > MIN_HEADING_MOVE
    if not moving.any():
        return np.zeros(len(xy))
    segment_yaw = np.arctan2(steps[:, 1], steps[:, 0])
    # Index of the last moving segment at or before each segment (the first one for a lead-in).
    last_moving = np.maximum.accumulate(np.where(moving, np.arange(len(steps)), -1))
    last_moving[last_moving < 0] = np.flatnonzero(moving)[0]
    yaw = segment_yaw[last_moving]
    return np.append(yaw, yaw[-1])


def plan_to_path(plan: Plan, frame_id: str, stamp_ns: int, step_s: float = SIMULATOR_STEP_S) -> Path:
    """One pose per simulator step, stamped ``stamp_ns + i * step_s`` (the start state's time first)."""
    xy = plan.waypoints[:, :2]
    yaw = headings(xy)
    stamps = stamp_ns + np.arange(len(xy), dtype=np.int64) * round(step_s * NS_PER_S)
    # Filled in place field by field: about twice as fast as building the nested messages
    # (a Maze2D-Large plan has 381 poses and goes out on every request).
    columns = zip(xy[:, 0].tolist(), xy[:, 1].tolist(), np.sin(yaw / 2).tolist(), np.cos(yaw / 2).tolist(),
                  (stamps // NS_PER_S).tolist(), (stamps % NS_PER_S).tolist())
    poses = []
    for x, y, qz, qw, sec, nanosec in columns:
        pose = PoseStamped()
        h = pose.header
        h.frame_id, h.stamp.sec, h.stamp.nanosec = frame_id, sec, nanosec
        p, q = pose.pose.position, pose.pose.orientation
        p.x, p.y, q.z, q.w = x, y, qz, qw
        poses.append(pose)
    return Path(header=header(frame_id, stamp_ns), poses=poses)


def plan_to_trajectory(plan: Plan, frame_id: str, stamp_ns: int, joint: str,
                       step_s: float = SIMULATOR_STEP_S) -> MultiDOFJointTrajectory:
    """The Path's waypoints with the planned velocities: one point per simulator step, at
    ``i * step_s`` from the header stamp (the start state's time)."""
    w = plan.waypoints
    yaw = headings(w[:, :2])
    step_ns = round(step_s * NS_PER_S)
    msg = MultiDOFJointTrajectory(header=header(frame_id, stamp_ns), joint_names=[joint])
    points = []
    for i, (x, y, vx, vy, qz, qw) in enumerate(zip(*w[:, :4].T.tolist(), np.sin(yaw / 2).tolist(),
                                                   np.cos(yaw / 2).tolist())):
        point = MultiDOFJointTrajectoryPoint(transforms=[Transform()], velocities=[Twist()])
        t, v = point.transforms[0], point.velocities[0]
        t.translation.x, t.translation.y, t.rotation.z, t.rotation.w = x, y, qz, qw
        v.linear.x, v.linear.y = vx, vy
        point.time_from_start.sec, point.time_from_start.nanosec = divmod(i * step_ns, NS_PER_S)
        points.append(point)
    msg.points = points
    return msg


def empty_trajectory(frame_id: str, stamp_ns: int, joint: str) -> MultiDOFJointTrajectory:
    return MultiDOFJointTrajectory(header=header(frame_id, stamp_ns), joint_names=[joint])


def trajectory_arrays(msg) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times_ns (N,), xy (N, 2), velocities (N, 2)) of a MultiDOFJointTrajectory's first joint."""
    base = stamp_to_ns(msg.header.stamp)
    times = np.array([base + stamp_to_ns(p.time_from_start) for p in msg.points], dtype=np.int64)
    xy = np.array([[p.transforms[0].translation.x, p.transforms[0].translation.y] for p in msg.points]).reshape(-1, 2)
    v = np.array([[p.velocities[0].linear.x, p.velocities[0].linear.y] for p in msg.points]).reshape(-1, 2)
    return times, xy, v


def empty_path(frame_id: str, stamp_ns: int) -> Path:
    """What a request that cannot be planned gets: a Path without poses."""
    return Path(header=header(frame_id, stamp_ns))


def path_xy(path) -> np.ndarray:
    """(N, 2) positions of a Path's poses."""
    return np.array([[p.pose.position.x, p.pose.position.y] for p in path.poses], dtype=np.float64).reshape(-1, 2)


def path_times_ns(path) -> np.ndarray:
    return np.array([stamp_to_ns(p.header.stamp) for p in path.poses], dtype=np.int64)


def pose_xy(pose_stamped) -> np.ndarray:
    p = pose_stamped.pose.position
    return np.array([p.x, p.y], dtype=np.float64)


def is_unset_pose(pose_stamped) -> bool:
    """Every field its default (no frame, stamp 0, the origin, no or the identity rotation): what
    a GetPlan caller sends for "no start"."""
    h, p, q = pose_stamped.header, pose_stamped.pose.position, pose_stamped.pose.orientation
    return (h.frame_id == "" and stamp_to_ns(h.stamp) == 0 and p.x == p.y == p.z == 0.0
            and q.x == q.y == q.z == 0.0 and q.w in (0.0, 1.0))


def odometry_state(odom) -> np.ndarray:
    """(x, y, vx, vy) from nav_msgs/Odometry, all in its header frame: the pose is in
    ``header.frame_id``, the twist in ``child_frame_id`` (the body's axes), so the twist is turned
    by the pose's heading into the header frame's axes."""
    p, q, v = odom.pose.pose.position, odom.pose.pose.orientation, odom.twist.twist.linear
    yaw = quaternion_yaw(q)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([p.x, p.y, c * v.x - s * v.y, s * v.x + c * v.y], dtype=np.float64)


# ------------------------------------------------------------------ attribution
def attribution_label(method: str, attribution: str, stride: int, available: bool) -> str:
    if not available:
        return f"unavailable (method {method})"
    return f"{attribution} attribution per transition knot h -> h+1 ({stride} steps each, method {method})"


def plan_attribution(plan: Plan) -> tuple[np.ndarray, bool]:
    """(one value per knot transition, whether the method produced them); zeros when it did not."""
    n = len(plan.states) - 1
    if plan.attribution is None:
        return np.zeros(n, dtype=np.float32), False
    values = np.asarray(plan.attribution, dtype=np.float32).reshape(-1)
    if values.shape != (n,):
        raise ValueError(f"attribution has {values.size} values for {n} transitions")
    return values, True


def attribution_to_msg(values: np.ndarray, label: str) -> Float32MultiArray:
    values = np.asarray(values, dtype=np.float32).reshape(-1)
    msg = Float32MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(values), stride=len(values))]
    msg.layout.data_offset = 0
    msg.data = values.tolist()
    return msg


def attribution_colors(values: np.ndarray, available: bool) -> list[tuple[float, float, float, float]]:
    """One RGBA per knot: knot h takes the colour of transition h (the last knot, the last one's)."""
    values = np.asarray(values, dtype=np.float64).reshape(-1)
    if not available or values.size == 0:
        return [NO_ATTRIBUTION_COLOR] * (values.size + 1)
    span = float(values.max() - values.min())
    u = (values - values.min()) / span if span > 0 else np.zeros_like(values)
    u = np.append(u, u[-1])
    low, high = np.array(LOW_COLOR), np.array(HIGH_COLOR)
    return [tuple(float(c) for c in low + (high - low) * w) for w in u]


def plan_markers(plan: Plan, values: np.ndarray, available: bool, frame_id: str, stamp_ns: int) -> MarkerArray:
    """A LINE_STRIP through the knots, one colour per knot from the attribution."""
    marker = Marker(header=header(frame_id, stamp_ns), ns=MARKER_NAMESPACE, id=0,
                    type=Marker.LINE_STRIP, action=Marker.ADD)
    marker.pose.orientation.w = 1.0
    marker.scale.x = MARKER_LINE_WIDTH
    marker.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in plan.states[:, :2]]
    marker.colors = [ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in attribution_colors(values, available)]
    marker.color = marker.colors[0]
    return MarkerArray(markers=[marker])


def clear_markers(frame_id: str, stamp_ns: int) -> MarkerArray:
    """Remove the previous plan's markers (for a request that produced no plan)."""
    return MarkerArray(markers=[Marker(header=header(frame_id, stamp_ns), ns=MARKER_NAMESPACE,
                                       action=Marker.DELETEALL)])


# ------------------------------------------------------------------ diagnostics
def diagnostics_msg(name: str, hardware_id: str, level: str, message: str, values: dict,
                    stamp_ns: int) -> DiagnosticArray:
    status = DiagnosticStatus(level=LEVELS[level], name=name, message=message, hardware_id=hardware_id)
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    return DiagnosticArray(header=Header(stamp=ns_to_stamp(stamp_ns)), status=[status])


def status_values(status) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}
