"""D4RL-style MuJoCo locomotion: gymnasium's Hopper-v5, Walker2d-v5, HalfCheetah-v5, headless, the
simulation of the envs ``rgg_ros.tasks.locomotion_spec`` lists (sizes, reference returns, the
normalized score), and of every other body ``rgg_ros.tasks.mujoco_specs`` names (InvertedPendulum-v5). Hopper and Walker2d terminate when the body falls (gymnasium's healthy checks);
a reset with a seed is deterministic, and the same seed plus the same actions give the same
episode."""
from __future__ import annotations

import os
import warnings
from dataclasses import dataclass

import numpy as np

from rgg_ros.tasks.locomotion_spec import EPISODE_STEPS
from rgg_ros.tasks.mujoco_specs import mujoco_spec


def make_gym_env(name: str):
    """The plain gymnasium env (with its 1,000-step TimeLimit), for learners that want one."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # never opens a window; we never render
    import gymnasium  # heavy import, kept local
    import mujoco

    # HalfCheetah's model uses an attribute MuJoCo now deprecates; MuJoCo's default handler would
    # append that warning to MUJOCO_LOG.TXT in the working directory. Route it to Python's
    # warnings while the model compiles, then restore whatever handler was there.
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda msg: warnings.warn(f"MuJoCo: {msg}", RuntimeWarning, stacklevel=2))
    try:
        return gymnasium.make(mujoco_spec(name).gym_id, max_episode_steps=EPISODE_STEPS)
    finally:
        mujoco.set_mju_user_warning(previous)


@dataclass
class LocomotionStep:
    observation: np.ndarray  # float64, the state after the action
    reward: float
    terminated: bool         # the body fell (Hopper, Walker2d): the episode ends, no bootstrap
    truncated: bool          # the time limit was reached


class LocomotionEnv:
    """One locomotion simulator: ``reset(seed)`` then ``step(action)`` until terminated or truncated."""

    def __init__(self, name: str):
        self.spec = mujoco_spec(name)
        self.name = name
        self._env = make_gym_env(name)
        space = self._env.action_space
        self.action_low = np.asarray(space.low, dtype=np.float64)
        self.action_high = np.asarray(space.high, dtype=np.float64)
        self.t = 0
        self._needs_reset = True

    @property
    def episode_steps(self) -> int:
        return EPISODE_STEPS

    def reset(self, seed: int) -> np.ndarray:
        """Start an episode; the same seed always gives the same initial state."""
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
        obs, _ = self._env.reset(seed=int(seed))
        self.t = 0
        self._needs_reset = False
        return np.asarray(obs, dtype=np.float64)

    def step(self, action) -> LocomotionStep:
        if self._needs_reset:
            raise RuntimeError(f"{self.name}: step() called before reset() or after the episode ended")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (self.spec.action_dim,):
            raise ValueError(f"{self.name}: action must have shape ({self.spec.action_dim},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{self.name}: action holds NaN or inf: {a}")
        obs, reward, terminated, truncated, _ = self._env.step(np.clip(a, self.action_low, self.action_high))
        self.t += 1
        self._needs_reset = bool(terminated or truncated)
        return LocomotionStep(np.asarray(obs, dtype=np.float64), float(reward), bool(terminated), bool(truncated))

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos, qvel) of every joint, the root's x included (the observation leaves it out)."""
        data = self._env.unwrapped.data
        return np.array(data.qpos, dtype=np.float64), np.array(data.qvel, dtype=np.float64)

    def joint_names(self) -> tuple[str, ...]:
        """MuJoCo's names of the joints, in qpos order (each of these models has 1-dof joints only)."""
        import mujoco

        model = self._env.unwrapped.model
        return tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, i) for i in range(model.njnt))

    def actuated_joint_names(self) -> tuple[str, ...]:
        """MuJoCo's names of the joints the actions drive, in action order (the pendulum's one
        actuator drives its first joint, the robots' the joints after the root's)."""
        names = self.joint_names()
        return tuple(names[int(j)] for j in self._env.unwrapped.model.actuator_trnid[:, 0])

    def close(self) -> None:
        self._env.close()
