"""Episode results to ROS messages, and received plans back as the follower takes them (no node).
A simulator state and goal as Odometry / PoseStamped are the public interface's
(``rgg_ros.interface.messages.odometry_msg``, ``goal_msg``): clients build them the same way."""
from __future__ import annotations

import json

from std_msgs.msg import String

from rgg_ros.interface.messages import diagnostics_msg, path_times_ns, path_xy, stamp_to_ns, trajectory_arrays
from rgg_ros.interface.topics import EPISODE_STATUS_NAME, clip
from sim_bridge.plan_follower import MAX_PLAN_EPISODES, EpisodeResult, InvalidPlan, PlanLimits, TimedPlan, check_plan


def timed_plan(path, limits: PlanLimits | None = None) -> TimedPlan:
    """A nav_msgs/Path as the follower takes it; the header stamp names the plan's start state.
    With ``limits``, a plan the follower must not take raises InvalidPlan (see ``check_plan``)."""
    if limits is not None:
        _check_frame(path.header.frame_id, limits)
        _check_count(len(path.poses), limits)
        foreign = next((p.header.frame_id for p in path.poses if p.header.frame_id not in ("", limits.frame_id)), None)
        if foreign is not None:
            raise InvalidPlan(f"a pose is in frame {clip(repr(foreign))}, not {limits.frame_id!r}")
    plan = TimedPlan(stamp_to_ns(path.header.stamp), path_times_ns(path), path_xy(path))
    if limits is not None:
        check_plan(plan, limits)
    return plan


def timed_trajectory(msg, limits: PlanLimits | None = None) -> TimedPlan:
    """A MultiDOFJointTrajectory (first joint) as the follower takes it, planned velocities included.
    With ``limits``, a plan the follower must not take raises InvalidPlan: every point needs a
    transform and a velocity (the first joint's), then ``check_plan``."""
    if limits is not None:
        _check_frame(msg.header.frame_id, limits)
        _check_count(len(msg.points), limits)
        bare = next((i for i, p in enumerate(msg.points) if not p.transforms or not p.velocities), None)
        if bare is not None:
            raise InvalidPlan(f"point {bare} carries no transform or no velocity")
    times, xy, velocities = trajectory_arrays(msg)
    plan = TimedPlan(stamp_to_ns(msg.header.stamp), times, xy, velocities)
    if limits is not None:
        check_plan(plan, limits)
    return plan


def _check_frame(frame_id: str, limits: PlanLimits) -> None:
    if frame_id != limits.frame_id:
        raise InvalidPlan(f"plan in frame {clip(repr(frame_id))}, not {limits.frame_id!r} (no TF is applied)")


def _check_count(n: int, limits: PlanLimits) -> None:
    # Before any per-point work: a huge plan is refused in constant time.
    if n > limits.max_points:
        raise InvalidPlan(f"{n} points, more than {limits.max_points} ({MAX_PLAN_EPISODES} episodes of steps)")


def episode_msg(result: EpisodeResult) -> String:
    return String(data=json.dumps(result.to_dict()))


def episode_from_msg(msg) -> dict:
    return json.loads(msg.data)


def episode_diagnostics(result: EpisodeResult, stamp_ns: int):
    level = "OK" if result.success else "WARN"
    message = (f"episode {result.episode}: score {result.normalized_score:.1f}, "
               f"{'goal reached' if result.success else 'goal not reached'}")
    values = {k: v for k, v in result.to_dict().items()}
    return diagnostics_msg(EPISODE_STATUS_NAME, result.env, level, message, values, stamp_ns)
