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
    """``qos`` is what our publishers offer; ``reader_qos`` what our subscriptions ask for (the
    same unless given). A subscription must ask for no more than any publisher it should hear
    offers: a volatile reader matches volatile and transient_local writers, a best-effort reader
    reliable and best-effort ones; the reverse pairs never match (and drop every message)."""

    name: str
    msgtype: str                    # ROS 2 type name, as rosbag2 records it
    qos: QosSpec
    reader: QosSpec | None = None

    @property
    def reader_qos(self) -> QosSpec:
        return self.qos if self.reader is None else self.reader


# Depths. Latched topics keep only the newest message: a late subscriber wants the current plan or
# goal, not a history. /diagnostics keeps a few so bursts (bad requests) are not lost.
LATCHED_DEPTH = 1
DIAGNOSTICS_DEPTH = 10
# Our odometry publisher is latched with 100 steps (1 s of simulation) of buffer, so a reliable
# reader that comes up late or falls behind (the bag recorder) still gets every state.
ODOM_DEPTH = 100
# What the planner's inputs ask for. Only the newest state and the newest goal matter to a planner
# (depth 1: it never works through a backlog), and they must match the publishers ROS users have:
# robot drivers publish odometry reliable or best-effort (sensor data), volatile; RViz's "2D Goal
# Pose", `ros2 topic pub` and rclpy's `create_publisher(..., 10)` publish reliable, volatile.
# So states are read best-effort and volatile (matches every odometry publisher; a lost state is
# replaced by the next one), goals reliable and volatile (as Nav2's bt_navigator reads goal_pose).
STATE_READER = QosSpec(1, reliable=False)
GOAL_READER = QosSpec(1)
# A follower reads plans reliable and volatile: it matches our latched plan as well as a volatile
# planner's (Nav2's planner_server publishes `plan` volatile).
PLAN_READER = QosSpec(1)
# Episode results are latched with room for a whole demo run, so a late listener sees them all.
EPISODE_DEPTH = 100
GOAL_DEPTH = LATCHED_DEPTH

ODOM = Topic("odom", "nav_msgs/msg/Odometry", QosSpec(ODOM_DEPTH, transient_local=True), STATE_READER)
GOAL_POSE = Topic("goal_pose", "geometry_msgs/msg/PoseStamped", QosSpec(GOAL_DEPTH, transient_local=True),
                  GOAL_READER)
OBSERVATION = Topic("observation", "std_msgs/msg/Float32MultiArray", QosSpec(LATCHED_DEPTH, transient_local=True),
                    STATE_READER)
# Outputs are latched (transient_local): a late subscriber still gets the current plan, and a
# volatile subscriber (RViz's default) matches them as well.
PLAN = Topic("plan", "nav_msgs/msg/Path", QosSpec(LATCHED_DEPTH, transient_local=True), PLAN_READER)
# The same plan with its planned velocities: a Path has none, and Diffuser's controller tracks
# planned positions and velocities. Velocities derived from the poses' timing instead cost the
# shipped Maze2D-Large model 6.5 +- 3.2 points (paired, 60 episodes of rgg eval's protocol, DDIM-8).
PLAN_TRAJECTORY = Topic("plan_trajectory", "trajectory_msgs/msg/MultiDOFJointTrajectory",
                        QosSpec(LATCHED_DEPTH, transient_local=True), PLAN_READER)
PLAN_TRAJECTORY_JOINT = "base"     # the one "joint" of a planned body moving in the plane
PLAN_ATTRIBUTION = Topic("plan_attribution", "std_msgs/msg/Float32MultiArray",
                         QosSpec(LATCHED_DEPTH, transient_local=True))
PLAN_MARKERS = Topic("plan_markers", "visualization_msgs/msg/MarkerArray",
                     QosSpec(LATCHED_DEPTH, transient_local=True))
# The result of every request, one DiagnosticStatus each (the per-plan status of /diagnostics, with
# ``code``): a GetPlan caller matches its own by the goal's header stamp (``goal_stamp``), a goal
# sender by the same. Latched with room for a burst, so a caller whose subscription matched just
# after its result went out still gets it.
PLAN_RESULT_DEPTH = 64
PLAN_RESULT = Topic("plan_result", "diagnostic_msgs/msg/DiagnosticStatus",
                    QosSpec(PLAN_RESULT_DEPTH, transient_local=True))
DIAGNOSTICS = Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", QosSpec(DIAGNOSTICS_DEPTH))
# The simulator's time (sim_bridge.sim_clock), one message per simulator step, as Gazebo's bridge
# offers it: reliable and volatile (rclpy's use_sim_time reads it best-effort, depth 1, and
# matches); only the newest time matters.
CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", QosSpec(1), QosSpec(1, reliable=False))
# TF as tf2's TransformListener reads it and its broadcasters offer it: /tf reliable, volatile,
# depth 100; /tf_static reliable and transient_local (a late listener still gets every static
# transform: its broadcaster sends them all in one latched message).
TF = Topic("/tf", "tf2_msgs/msg/TFMessage", QosSpec(100))
TF_STATIC = Topic("/tf_static", "tf2_msgs/msg/TFMessage", QosSpec(1, transient_local=True),
                  QosSpec(100, transient_local=True))
# Episode results as JSON in a std_msgs/String: no standard message carries return, normalized
# score and success, and a custom message would need a compiled interface package.
EPISODE = Topic("episode", "std_msgs/msg/String", QosSpec(EPISODE_DEPTH, transient_local=True))

# ------------------------------------------------------------------ locomotion (closed loop)
# The simulator's state at every control step: ``observation`` (the planner's input, labelled: see
# rgg_ros.interface.locomotion_messages) and ``joint_states`` (every joint's position and velocity,
# the root's included, as robot_state_publisher and RViz read them). Published latched like odom,
# read best-effort and volatile like odom: default-QoS publishers from outside match.
JOINT_STATES = Topic("joint_states", "sensor_msgs/msg/JointState", QosSpec(ODOM_DEPTH, transient_local=True),
                     STATE_READER)
# A locomotion plan: planned joint positions and velocities and the planned torques (effort) per
# control step, stamped with the state it was planned from; a follower executes the first effort.
PLAN_JOINT_TRAJECTORY = Topic("plan_joint_trajectory", "trajectory_msgs/msg/JointTrajectory",
                              QosSpec(LATCHED_DEPTH, transient_local=True), PLAN_READER)
# What `rgg demo --env hopper-medium` records: every state and every plan (at most 1,000 of each).
LOCOMOTION_RECORDED_TOPICS = (JOINT_STATES, PLAN_JOINT_TRAJECTORY, PLAN, PLAN_ATTRIBUTION, DIAGNOSTICS, EPISODE,
                              CLOCK)
# Block stacking: the blocks' poses at every control step (geometry_msgs/PoseArray, block 0 first),
# published latched beside joint_states and read as joint_states is.
BLOCK_POSES = Topic("block_poses", "geometry_msgs/msg/PoseArray", QosSpec(ODOM_DEPTH, transient_local=True),
                    STATE_READER)
# The gripper's part of a stacking plan, beside the arm's on plan_joint_trajectory: a
# JointTrajectory over block0_attach .. block3_attach with the arm trajectory's stamp and times.
PLAN_ATTACH = Topic("plan_attach", "trajectory_msgs/msg/JointTrajectory",
                    QosSpec(LATCHED_DEPTH, transient_local=True), PLAN_READER)
# A stacking task's goal order (std_msgs/Int32MultiArray, bottom block first, stamped in its
# layout), published at each task start; latched and read latched, so a planner that starts late
# still gets the running task's goal.
STACKING_GOAL = Topic("stacking_goal", "std_msgs/msg/Int32MultiArray", QosSpec(LATCHED_DEPTH, transient_local=True))
# What `rgg demo --env kuka-stacking` records: every state (384 per episode) and every plan (3).
STACKING_RECORDED_TOPICS = (OBSERVATION, JOINT_STATES, BLOCK_POSES, STACKING_GOAL, PLAN_JOINT_TRAJECTORY, PLAN_ATTACH,
                            PLAN, PLAN_ATTRIBUTION, PLAN_MARKERS, DIAGNOSTICS, EPISODE, CLOCK)
# One status per control step of a locomotion episode where something went wrong: no plan in
# time (a zero action was applied), a plan refused, an action clipped.
STEP_STATUS_NAME = "sim_bridge_node: step"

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
# One status per plan the simulator received: adopted / holding (OK), ignored (WARN), refused (ERROR).
FOLLOW_STATUS_NAME = "sim_bridge_node: plan"


class FollowKeys:
    """Values of the simulator's per-plan status."""

    TOPIC = "topic"
    PLAN_STAMP = "plan_stamp"          # the plan's header stamp, ns (names the state it starts from)
    POINTS = "points"
    OUTCOME = "outcome"                # what the follower did, or why the plan was refused

# What `rgg demo` records, and how often: odometry and /clock arrive every simulator step (800
# per Maze2D-Large episode), so only every ODOM_RECORD_EVERY-th of each goes into the bag.
RECORDED_TOPICS = (PLAN, PLAN_ATTRIBUTION, ODOM, GOAL_POSE, DIAGNOSTICS, EPISODE, CLOCK)
ODOM_RECORD_EVERY = 10
# The recorder's own queue depth: the simulator may publish a whole episode of odometry faster
# than Python consumes it, and a keep-last reader would drop what it has not taken yet.
RECORDER_DEPTH = 2000

# Result codes of a request (``PlanKeys.CODE``): Nav2's numbers and names where one fits (those of
# nav2_msgs/action/ComputePathThroughPoses: NONE 0, UNKNOWN 300 ... NO_VALID_PATH 308; its
# ComputePathToPose names the same errors 200-208, and the node's actions answer in each action's
# own numbering: rgg_ros.interface.nav2_messages), then ours from 320. PlanningInputError.code of
# the planner names one of them.
class PlanResultCode:
    NONE = 0
    UNKNOWN = 300
    INVALID_PLANNER = 301     # no usable planner configured, or an action's planner_id names none
    TF_ERROR = 302            # start or goal in a frame TF cannot bring into the planner's
    START_OUTSIDE_MAP = 303
    GOAL_OUTSIDE_MAP = 304
    START_OCCUPIED = 305      # inside a wall
    GOAL_OCCUPIED = 306
    TIMEOUT = 307             # no plan within the service's time limit
    NO_VALID_PATH = 308       # refused by rejection (gap above b after every replan), or non-finite
    INVALID_INPUT = 320       # NaN or inf, wrong size, beyond the data's range
    NO_START = 321            # a goal, but no odometry / observation received yet
    STALE_START = 322         # the newest state is older than max_state_age_s
    BUSY = 323                # superseded by a newer request before planning started
    INACTIVE = 324            # the node is not active, or was deactivated before the plan was made
    CANCELED = 325            # an action goal its client canceled


RESULT_CODES = {k: v for k, v in vars(PlanResultCode).items() if not k.startswith("_")}
RESULT_NAMES = {v: k for k, v in RESULT_CODES.items()}


def result_code(name: str) -> int:
    """The code of a result name (UNKNOWN for a name we do not know)."""
    return RESULT_CODES.get(name, PlanResultCode.UNKNOWN)


# Longest text of a request (a frame id, a reason) the node logs or echoes: input is unbounded.
MAX_ECHO_CHARS = 120


def clip(text, limit: int = MAX_ECHO_CHARS) -> str:
    text = str(text)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} chars)"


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
    CLIPPED_ACTIONS = "clipped_actions"  # planned action values outside the bounds, clipped (published in bounds)
    START = "start"
    GOAL = "goal"
    REASON = "reason"                  # why no plan was made
    CODE = "code"                      # PlanResultCode
    RESULT = "result"                  # its name
    GOAL_STAMP = "goal_stamp"          # the request goal's header stamp, ns (to match a result)
    ATTEMPTS = "attempts"              # plans drawn (rejection with replanning)
    START_AGE_S = "start_age_s"        # age of the start state when planning began
    START_STAMP = "start_stamp"        # the start state's stamp, ns (a goal-less request is matched by it)
    REQUESTED_GOAL = "requested_goal"  # the goal as the request sent it, in GOAL_FRAME
    GOAL_FRAME = "goal_frame"          # the frame the request's goal was sent in
    RESPONSE_STAMP = "response_stamp"  # get_plan: the answered Path's header stamp, ns (unique for an empty one)
    GOAL_MOVED_M = "goal_moved_m"      # meters the goal moved to the nearest free goal (tolerance)
    TOLERANCE = "tolerance"            # the tolerance it moved within
