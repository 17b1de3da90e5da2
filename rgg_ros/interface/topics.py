"""The ROS interface both nodes, the recorder and the tests agree on: names, types and QoS.

Plain data (no rclpy), so the bag reader and the reports can use the same names without a ROS
graph; ``rgg_ros.interface.qos`` turns a QosSpec into an rclpy QoSProfile.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class QosSpec:
    depth: int
    transient_local: bool = False   # late subscribers get the last ``depth`` messages
    reliable: bool = True


@dataclass(frozen=True)
class Topic:
    name: str
    msgtype: str                    # ROS 2 type name, as rosbag2 records it
    qos: QosSpec


# Depths. Latched topics keep only the newest message: a late subscriber wants the current plan or
# goal, not a history. /diagnostics keeps a few so bursts (bad requests) are not lost.
LATCHED_DEPTH = 1
DIAGNOSTICS_DEPTH = 10
# Odometry is latched too so that a planner which comes up after the simulator still learns the
# start state; 100 steps (1 s of simulation) of buffer lets a busy subscriber catch up.
ODOM_DEPTH = 100
# Episode results are latched with room for a whole demo run, so a late listener sees them all.
EPISODE_DEPTH = 100
GOAL_DEPTH = LATCHED_DEPTH

ODOM = Topic("odom", "nav_msgs/msg/Odometry", QosSpec(ODOM_DEPTH, transient_local=True))
GOAL_POSE = Topic("goal_pose", "geometry_msgs/msg/PoseStamped", QosSpec(GOAL_DEPTH, transient_local=True))
OBSERVATION = Topic("observation", "std_msgs/msg/Float32MultiArray", QosSpec(LATCHED_DEPTH, transient_local=True))
PLAN = Topic("plan", "nav_msgs/msg/Path", QosSpec(LATCHED_DEPTH, transient_local=True))
# The same plan with its planned velocities: a Path has none, and Diffuser's controller tracks
# planned positions and velocities. Velocities derived from the poses' timing instead cost the
# shipped Maze2D-Large model 6.5 +- 3.2 points (paired, 60 episodes of rgg eval's protocol, DDIM-8).
PLAN_TRAJECTORY = Topic("plan_trajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory",
                        QosSpec(LATCHED_DEPTH, transient_local=True))
PLAN_TRAJECTORY_JOINT = "base"     # the one "joint" of a planned body moving in the plane
PLAN_ATTRIBUTION = Topic("plan_attribution", "std_msgs/msg/Float32MultiArray",
                         QosSpec(LATCHED_DEPTH, transient_local=True))
PLAN_MARKERS = Topic("plan_markers", "visualization_msgs/msg/MarkerArray",
                     QosSpec(LATCHED_DEPTH, transient_local=True))
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", QosSpec(DIAGNOSTICS_DEPTH))
# Episode results as JSON in a std_msgs/String: no standard message carries return, normalized
# score and success, and a custom message would need a compiled interface package.
EPISODE = Topic("episode", "std_msgs/msg/String", QosSpec(EPISODE_DEPTH, transient_local=True))

GET_PLAN_SERVICE = "get_plan"      # nav_msgs/srv/GetPlan
RESET_SERVICE = "reset"            # std_srvs/srv/Trigger

PLANNER_NODE_NAME = "planner_node"
SIM_BRIDGE_NODE_NAME = "sim_bridge_node"

# DiagnosticStatus levels by name (the message's constants are bytes in rclpy, ints in rosbags).
LEVEL_NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def level_name(level) -> str:
    if isinstance(level, (bytes, bytearray)):
        level = level[0]
    return LEVEL_NAMES.get(int(level), str(level))


# DiagnosticStatus names, so readers can tell the planner's statuses from the simulator's.
PLAN_STATUS_NAME = "planner_node: plan"
PLANNER_STATUS_NAME = "planner_node: lifecycle"
EPISODE_STATUS_NAME = "sim_bridge_node: episode"

# What `rgg demo` records, and how often: odometry arrives every simulator step (800 per
# Maze2D-Large episode), so only every ODOM_RECORD_EVERY-th message goes into the bag.
RECORDED_TOPICS = (PLAN, PLAN_ATTRIBUTION, ODOM, GOAL_POSE, DIAGNOSTICS, EPISODE)
ODOM_RECORD_EVERY = 10
# The recorder's own queue depth: the simulator may publish a whole episode of odometry faster
# than Python consumes it, and a keep-last reader would drop what it has not taken yet.
RECORDER_DEPTH = 2000

# Keys of the planner's per-plan DiagnosticStatus values (bag-report reads them back).
class PlanKeys:
    METHOD = "method"
    BUNDLE = "bundle"
    BUNDLE_HASH = "bundle_hash"
    SOURCE = "source"                  # goal_pose | get_plan
    PLAN_ID = "plan_id"
    SAMPLER = "sampler"
    N_SAMPLES = "n_samples"
    PREDICTED_GAP = "predicted_gap"
    GAP_THRESHOLD = "gap_threshold"
    ARTIFACT_FLAG = "artifact_flag"    # predicted gap > gap_threshold
    ATTRIBUTION = "attribution"
    LATENCY_MS = "latency_ms"          # the planner's own time for this plan
    REQUEST_LATENCY_MS = "request_latency_ms"  # receipt of the request to publication, queueing included
    MAP_WALL_CROSSINGS = "map_wall_crossings"  # knot segments through a wall of the known map
    START = "start"
    GOAL = "goal"
    REASON = "reason"                  # why no plan was made
