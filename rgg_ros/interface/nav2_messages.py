"""Nav2's planner actions as messages: result codes per action, planning_time, error_msg.

Both actions (nav2_msgs/action/ComputePathToPose, ComputePathThroughPoses) name the same errors
and number them apart: ComputePathToPose UNKNOWN 200 ... NO_VALID_PATH 208, ComputePathThroughPoses
UNKNOWN 300 ... NO_VALID_PATH 308 and NO_VIAPOINTS_GIVEN 309; NONE is 0 in both. A result of ours
(``PlanResultCode``) goes out as the action's constant of the same name; ours that Nav2 has no
name for go out as the Nav2 error a Nav2 planner_server reports in that case (below), and
``error_msg`` always says what happened. Imported only where nav2_msgs is.
"""
from __future__ import annotations

from builtin_interfaces.msg import Duration

from rgg_ros.interface.topics import RESULT_NAMES, PlanResultCode

NS_PER_S = 1_000_000_000

# Our results without a Nav2 name -> what Nav2's planner_server answers in that case.
NAV2_NAME_OF = {
    # the current pose comes from TF in Nav2: no pose (none yet, or too old) is a TF failure
    "NO_START": "TF_ERROR",
    "STALE_START": "TF_ERROR",
    # NaN / inf / wrong sizes: no planner error fits; error_msg names the value
    "INVALID_INPUT": "UNKNOWN",
    # superseded by a newer goal, or the node deactivated under the goal: Nav2 aborts the goal
    "BUSY": "UNKNOWN",
    "INACTIVE": "UNKNOWN",
    # the goal's status says CANCELED; its result has no code for it
    "CANCELED": "UNKNOWN",
}


def nav2_code(result_type, code: int) -> int:
    """The code of ``result_type`` (an action's Result class) for our ``code``."""
    name = RESULT_NAMES.get(int(code), "UNKNOWN")
    name = name if hasattr(result_type, name) else NAV2_NAME_OF.get(name, "UNKNOWN")
    return int(getattr(result_type, name))


def nav2_code_name(result_type, code: int) -> str:
    """The name of ``result_type``'s constant ``code`` (for logs and tests)."""
    for name in dir(result_type):
        if name.isupper() and getattr(result_type, name) == code:
            return name
    return str(code)


def duration_msg(seconds: float) -> Duration:
    ns = max(0, round(seconds * NS_PER_S))
    return Duration(sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)


def result_msg(result_type, code: int, error_msg: str = "", path=None, planning_time_s: float = 0.0):
    """An action result: ``path`` (a nav_msgs/Path, or none: an empty one) and our ``code`` as the
    action's number."""
    result = result_type()
    if path is not None:
        result.path = path
    result.planning_time = duration_msg(planning_time_s)
    result.error_code = nav2_code(result_type, code)
    result.error_msg = "" if code == PlanResultCode.NONE else str(error_msg)
    return result
