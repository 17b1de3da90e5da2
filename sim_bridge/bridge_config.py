"""The simulation bridge's settings as one typed, validated config (the node's parameters)."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from rgg_ros.tasks.families import LOCOMOTION, PENDULUM, STACKING, family_of
from rgg_ros.tasks.locomotion_spec import EPISODE_STEPS, LOCOMOTION_SPECS, robot_of
from rgg_ros.tasks.maze_maps import MAZE_SPECS
from rgg_ros.tasks.mujoco_specs import body_of
from rgg_ros.tasks.stacking_spec import ENVS as STACKING_ENVS

# How long an episode waits for the planner's first plan before it runs holding still: the
# planner may still be starting (loading torch and its bundle takes seconds on a busy CPU).
DEFAULT_PLAN_TIMEOUT_S = 60.0
# Locomotion runs in lockstep: after the first step, how long a control step waits for its plan
# before a zero action is applied (the shipped hopper-medium planner takes about 0.15 s).
DEFAULT_STEP_TIMEOUT_S = 5.0


FOLLOW_TOPICS = ("plan_trajectory", "plan")
DEFAULT_ODOM_FRAME = "odom"
# Kuka iiwa block stacking (PyBullet): three plans of 128 control steps per episode
STACKING_EPISODE_STEPS = 384


@dataclass(frozen=True)
class BridgeConfig:
    env: str = "maze2d-umaze"
    multi_task: bool = False       # Multi2D: a random goal cell per episode
    seed: int = 0                  # episode i draws its start and goal from seed + i
    rate: float = 0.0              # simulator steps per second; 0: as fast as possible
    episodes: int = 0              # episodes to run; 0: until stopped
    wait_after_episodes: bool = False   # after the last episode: stay, idle until reset (else exit)
    frame_id: str = "map"
    child_frame_id: str = "base_link"
    odom_frame: str = ""           # the frame odometry is published in ('': frame_id); TF's middle frame
    odom_x: float = 0.0            # the odom frame's pose in frame_id, on /tf_static
    odom_y: float = 0.0
    odom_yaw: float = 0.0
    follow: str = "plan_trajectory"   # or "plan": a Path, velocities from its timing
    wait_for_plan: bool = True     # pause the simulated clock at each episode start until a plan arrives
    min_subscribers: int = 0       # each episode starts once every topic has this many matched readers
    plan_timeout: float = DEFAULT_PLAN_TIMEOUT_S
    max_steps: int = 0             # locomotion: steps per episode; 0: the time limit (1,000)
    step_timeout: float = DEFAULT_STEP_TIMEOUT_S   # locomotion: a later step's wait for its plan

    @property
    def tf_odom_frame(self) -> str:
        """The middle frame of /tf (map -> odom -> base_link): ``odom_frame``, or 'odom'."""
        return self.odom_frame or DEFAULT_ODOM_FRAME

    @property
    def family(self) -> str:
        """The task family of ``env`` (``rgg_ros.tasks.families``)."""
        return family_of(self.env)

    @property
    def robot(self) -> str | None:
        """The locomotion robot of ``env`` (hopper-medium -> hopper); None for another family."""
        return robot_of(self.env) if self.family == LOCOMOTION else None

    @property
    def body(self) -> str | None:
        """The MuJoCo body stepped in lockstep (a locomotion robot, the inverted pendulum); None for
        another family."""
        return body_of(self.env) if self.family in (LOCOMOTION, PENDULUM) else None

    @property
    def stacking(self) -> bool:
        """Kuka block stacking (lockstep, a plan every 128 control steps)."""
        return self.family == STACKING

    @property
    def lockstep(self) -> bool:
        """The simulator waits for a plan of each state it asks about (locomotion, the pendulum, stacking)."""
        return self.body is not None or self.stacking

    @property
    def episode_steps(self) -> int:
        """Locomotion and stacking: the steps an episode runs at most."""
        return self.max_steps or (STACKING_EPISODE_STEPS if self.stacking else EPISODE_STEPS)

    def __post_init__(self):
        family_of(self.env)   # ValueError naming the env forms
        if self.lockstep and not self.wait_for_plan:
            raise ValueError(f"{self.env} runs in lockstep with the planner: wait_for_plan must be true")
        limit = STACKING_EPISODE_STEPS if self.stacking else EPISODE_STEPS
        if not 0 <= self.max_steps <= limit:
            raise ValueError(f"max_steps must be in [0, {limit}] (0: the {'episode length' if self.stacking else 'time limit'}), "
                             f"got {self.max_steps}")
        if not (math.isfinite(self.step_timeout) and self.step_timeout > 0):
            raise ValueError(f"step_timeout must be a number of seconds > 0, got {self.step_timeout}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        if not (math.isfinite(self.rate) and self.rate >= 0):
            raise ValueError(f"rate must be a finite number of Hz >= 0 (0: as fast as possible), got {self.rate}")
        if self.episodes < 0:
            raise ValueError(f"episodes must be >= 0 (0: until stopped), got {self.episodes}")
        if not self.frame_id or not self.child_frame_id:
            raise ValueError("frame_id and child_frame_id must be non-empty")
        if len({self.frame_id, self.tf_odom_frame, self.child_frame_id}) < 3:
            raise ValueError(f"frame_id {self.frame_id!r}, odom_frame {self.tf_odom_frame!r} and child_frame_id "
                             f"{self.child_frame_id!r} must be three different frames")
        if not all(math.isfinite(v) for v in (self.odom_x, self.odom_y, self.odom_yaw)):
            raise ValueError(f"odom_x, odom_y, odom_yaw must be finite, got {self.odom_x}, {self.odom_y}, "
                             f"{self.odom_yaw}")
        if self.follow not in FOLLOW_TOPICS:
            raise ValueError(f"follow must be one of {', '.join(FOLLOW_TOPICS)}, got {self.follow!r}")
        if self.min_subscribers < 0:
            raise ValueError(f"min_subscribers must be >= 0, got {self.min_subscribers}")
        if not (math.isfinite(self.plan_timeout) and self.plan_timeout > 0):
            raise ValueError(f"plan_timeout must be a number of seconds > 0, got {self.plan_timeout}")


DESCRIPTIONS = {
    "env": f"Maze2D task ({', '.join(MAZE_SPECS)}), locomotion <robot>-<dataset> ({', '.join(LOCOMOTION_SPECS)}; "
           f"e.g. hopper-medium) or block stacking ({', '.join(STACKING_ENVS)})",
    "multi_task": "Multi2D: a random goal cell each episode (default: the maze's fixed goal)",
    "seed": "episode i draws its start and goal from seed + i (the same episodes as rgg eval)",
    "rate": "simulator steps per second; 0 runs as fast as possible",
    "episodes": "episodes to run; 0 runs until stopped",
    "wait_after_episodes": "after the last of episodes: stay up, idle until the reset service runs one more "
                           "(false: the node exits with code 0 once its episodes are done)",
    "frame_id": "frame of odom and goal_pose",
    "child_frame_id": "child frame of odom, and the robot's frame on /tf",
    "odom_frame": "the frame odometry is published in ('': frame_id, as without TF); /tf is always frame_id -> "
                  "odom_frame (or 'odom') -> child_frame_id",
    "odom_x": "x of the odom frame in frame_id (/tf_static)",
    "odom_y": "y of the odom frame in frame_id (/tf_static)",
    "odom_yaw": "heading (rad) of the odom frame in frame_id (/tf_static)",
    "follow": "plan_trajectory (planned positions and velocities, as Diffuser's controller uses) or plan "
              "(nav_msgs/Path: velocities from the poses' timing)",
    "wait_for_plan": "hold the simulated clock at each episode start until a plan (or an empty one) arrives",
    "plan_timeout": "seconds an episode start waits for a plan before it runs without one",
    "max_steps": f"locomotion: steps per episode (0: the time limit, {EPISODE_STEPS}); stacking: control steps "
                 f"(0: the episode, {STACKING_EPISODE_STEPS})",
    "step_timeout": "locomotion: seconds a control step after the first waits for its plan before a zero action is "
                    "applied; stacking: seconds a plan after the first is waited for before the arm holds still",
    "min_subscribers": "start each episode only once odom, goal_pose, episode and /diagnostics each have this many "
                       "matched subscribers (a planner, a recorder; 0: do not wait)",
}


def config_fields():
    return [(f.name, getattr(BridgeConfig(), f.name)) for f in fields(BridgeConfig)]
