"""The simulation bridge's settings as one typed, validated config (the node's parameters)."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

from sim_bridge.envs.maze_maps import MAZE_SPECS

# How long an episode waits for the planner's first plan before it runs holding still: the
# planner may still be starting (loading torch and its bundle takes seconds on a busy CPU).
DEFAULT_PLAN_TIMEOUT_S = 60.0


FOLLOW_TOPICS = ("plan_trajectory", "plan")


@dataclass(frozen=True)
class BridgeConfig:
    env: str = "maze2d-umaze"
    multi_task: bool = False       # Multi2D: a random goal cell per episode
    seed: int = 0                  # episode i draws its start and goal from seed + i
    rate: float = 0.0              # simulator steps per second; 0: as fast as possible
    episodes: int = 0              # episodes to run; 0: until stopped
    frame_id: str = "map"
    child_frame_id: str = "base_link"
    follow: str = "plan_trajectory"   # or "plan": a Path, velocities from its timing
    wait_for_plan: bool = True     # pause the simulated clock at each episode start until a plan arrives
    min_subscribers: int = 0       # each episode starts once every topic has this many matched readers
    plan_timeout: float = DEFAULT_PLAN_TIMEOUT_S

    def __post_init__(self):
        if self.env not in MAZE_SPECS:
            raise ValueError(f"env must be one of {', '.join(MAZE_SPECS)}, got {self.env!r}")
        if self.seed < 0:
            raise ValueError(f"seed must be >= 0, got {self.seed}")
        if not (math.isfinite(self.rate) and self.rate >= 0):
            raise ValueError(f"rate must be a finite number of Hz >= 0 (0: as fast as possible), got {self.rate}")
        if self.episodes < 0:
            raise ValueError(f"episodes must be >= 0 (0: until stopped), got {self.episodes}")
        if not self.frame_id or not self.child_frame_id:
            raise ValueError("frame_id and child_frame_id must be non-empty")
        if self.follow not in FOLLOW_TOPICS:
            raise ValueError(f"follow must be one of {', '.join(FOLLOW_TOPICS)}, got {self.follow!r}")
        if self.min_subscribers < 0:
            raise ValueError(f"min_subscribers must be >= 0, got {self.min_subscribers}")
        if not (math.isfinite(self.plan_timeout) and self.plan_timeout > 0):
            raise ValueError(f"plan_timeout must be a number of seconds > 0, got {self.plan_timeout}")


DESCRIPTIONS = {
    "env": f"Maze2D task: {', '.join(MAZE_SPECS)}",
    "multi_task": "Multi2D: a random goal cell each episode (default: the maze's fixed goal)",
    "seed": "episode i draws its start and goal from seed + i (the same episodes as rgg eval)",
    "rate": "simulator steps per second; 0 runs as fast as possible",
    "episodes": "episodes to run; 0 runs until stopped",
    "frame_id": "frame of odom and goal_pose",
    "child_frame_id": "child frame of odom",
    "follow": "plan_trajectory (planned positions and velocities, as Diffuser's controller uses) or plan "
              "(nav_msgs/Path: velocities from the poses' timing)",
    "wait_for_plan": "hold the simulated clock at each episode start until a plan (or an empty one) arrives",
    "plan_timeout": "seconds an episode start waits for a plan before it runs without one",
    "min_subscribers": "start each episode only once odom, goal_pose, episode and /diagnostics each have this many "
                       "matched subscribers (a planner, a recorder; 0: do not wait)",
}


def config_fields():
    return [(f.name, getattr(BridgeConfig(), f.name)) for f in fields(BridgeConfig)]
