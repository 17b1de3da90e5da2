"""A block-stacking state from the messages a robot stack publishes (messages only: no node, no init).

- joint_states (sensor_msgs/JointState): the 7 iiwa joints ``lbr_iiwa_joint_1`` .. ``_7`` and the
  gripper's hold on each block, ``block0_attach`` .. ``block3_attach`` (position 1 while the end
  effector holds the block, 0 otherwise), matched by name in any order; other joints are ignored.
- block_poses (geometry_msgs/PoseArray): the four blocks' poses, block 0 first, with the stamp of
  the joint_states they belong to.
- stacking_goal (std_msgs/Int32MultiArray, latched): the goal order of a task, bottom block
  first (empty for the unconditional task); ``layout.dim[0].label`` is ``stamp_ns=<ns>``, the
  stamp of the task's first state (an array has no header). Published at each task start.
Together they are the 39 values the domain plans (``rgg_ros.tasks.stacking_spec.state_names``):
the joints, then per block position, quaternion (x y z w) and attached flag.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from std_msgs.msg import Int32MultiArray, MultiArrayDimension

from rgg_ros.interface.locomotion_messages import STAMP_LABEL_PREFIX, joint_state_arrays
from rgg_ros.interface.messages import stamp_to_ns
from rgg_ros.interface.stacking_messages import ARM_JOINTS, ATTACH_JOINTS, N_BLOCKS
from rgg_ros.tasks.stacking_spec import STATE_DIM, block_slice

STATE_JOINTS = ARM_JOINTS + ATTACH_JOINTS    # what a stacking state reads from joint_states
MAX_GOAL_BLOCKS = 64                         # a longer goal is refused before it is read


def state_from_messages(joint_state, block_poses) -> np.ndarray:
    """The 39-value state of a JointState and a PoseArray. ValueError naming a missing joint, a
    message whose arrays disagree, or another number of blocks."""
    names, positions, _, _ = joint_state_arrays(joint_state)
    if len(positions) != len(names):
        raise ValueError(f"joint_states names {len(names)} joints but carries {len(positions)} positions")
    index = {n: i for i, n in enumerate(names)}
    missing = [j for j in STATE_JOINTS if j not in index]
    if missing:
        raise ValueError(f"joint_states has no joint {missing[0]!r}" + (f" (nor {', '.join(missing[1:])})"
                         if missing[1:] else "") + f": a stacking state needs {', '.join(STATE_JOINTS)} "
                         f"(block<i>_attach: 1 while the gripper holds block i); it names "
                         f"{', '.join(map(str, names))[:200] or 'none'}")
    if len(block_poses.poses) != N_BLOCKS:
        raise ValueError(f"block_poses holds {len(block_poses.poses)} poses; a stacking state needs {N_BLOCKS} "
                         f"(block 0 first)")
    state = np.empty(STATE_DIM, dtype=np.float64)
    state[:len(ARM_JOINTS)] = [positions[index[j]] for j in ARM_JOINTS]
    for b, pose in enumerate(block_poses.poses):
        p, q = pose.position, pose.orientation
        state[block_slice(b, "pos")] = (p.x, p.y, p.z)
        state[block_slice(b, "quat")] = (q.x, q.y, q.z, q.w)
        state[block_slice(b, "attached")] = positions[index[ATTACH_JOINTS[b]]]
    return state


def stamp_of(msg) -> int:
    return stamp_to_ns(msg.header.stamp)


# ------------------------------------------------------------------ the task's goal order
@dataclass(frozen=True)
class TaskGoal:
    order: np.ndarray        # float64, bottom block first; empty: no goal order (any tower)
    stamp_ns: int | None     # the task's first state; None: the message says none


def goal_order_msg(order, stamp_ns: int) -> Int32MultiArray:
    order = [int(b) for b in np.asarray(order).reshape(-1)]
    msg = Int32MultiArray(data=order)
    msg.layout.dim = [MultiArrayDimension(label=f"{STAMP_LABEL_PREFIX}{int(stamp_ns)}", size=len(order),
                                          stride=len(order))]
    return msg


def goal_from_msg(msg) -> TaskGoal:
    """The order and stamp of a stacking_goal; ValueError for a stamp label that is no integer."""
    if len(msg.data) > MAX_GOAL_BLOCKS:
        raise ValueError(f"stacking_goal holds {len(msg.data)} blocks, more than {MAX_GOAL_BLOCKS}")
    stamp = None
    for dim in msg.layout.dim:
        label = str(dim.label)
        if label.startswith(STAMP_LABEL_PREFIX):
            try:
                stamp = int(label[len(STAMP_LABEL_PREFIX):])
            except ValueError:
                raise ValueError(f"stacking_goal stamp label {label[:80]!r} is not "
                                 f"{STAMP_LABEL_PREFIX}<integer>") from None
    return TaskGoal(np.asarray(list(msg.data), dtype=np.float64), stamp)
