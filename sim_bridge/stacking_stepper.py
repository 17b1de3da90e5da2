"""The stacking simulator as the evaluation and the ROS bridge drive it: reset to an episode's
blocks with the arm at home, then execute per-step joint targets and attach values."""
from __future__ import annotations

import numpy as np

from sim_bridge.controllers.stacking_script import HOME
from rgg_ros.tasks.stacking_spec import N_JOINTS, StackingConfig
from sim_bridge.envs.kuka_stacking import KukaStackingEnv


class StackingStepper:
    def __init__(self, cfg: StackingConfig = StackingConfig()):
        self.env = KukaStackingEnv(cfg)

    def reset_episode(self, seed: int) -> np.ndarray:
        """Episode ``seed``'s blocks (and goal order), the arm at home; the first state."""
        return self.env.reset(seed, HOME).astype(np.float64)

    def execute(self, action: np.ndarray) -> np.ndarray:
        """One control step of a (7 + 4,) action: joint targets, then attach values."""
        a = np.asarray(action, np.float64)
        return self.env.step(a[:N_JOINTS], a[N_JOINTS:]).astype(np.float64)

    def reward(self, goal_order=None) -> int:
        return self.env.reward(goal_order)

    def close(self) -> None:
        self.env.close()
