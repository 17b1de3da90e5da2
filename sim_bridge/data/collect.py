"""Collect a Maze2D offline dataset with the shortest-path expert (D4RL's maze2d recipe).

The expert drives to a random open goal cell; on arrival a new goal is drawn; every
``episode_steps`` the ball is reset to a random open cell (a ``timeouts`` flag marks the cut).
``terminals`` stay False, as in D4RL's maze2d (the task never terminates); ``infos/goal`` records
the goal the expert was pursuing at each step, which is what the training windows are cut on.
Everything is derived from (maze, steps, seed): the same triple gives the same bytes.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np
from tqdm import tqdm

from sim_bridge.controllers.expert import ExpertConfig, ShortestPathExpert
from sim_bridge.envs.maze2d import RESET_JITTER, Maze2DEnv

COLLECTOR_VERSION = 1
# A goal cut off by a reset counts as failed when the expert had chased it this long: the longest
# shortest path (Large) takes the expert under 400 steps.
STUCK_STEPS = 400


@dataclass
class CollectionStats:
    steps: int
    goals_reached: int
    goals_abandoned_at_reset: int
    goals_stuck: int  # abandoned at a reset after pursuing it for more than STUCK_STEPS
    states_in_wall: int
    wall_contact_steps: int
    seconds: float

    @property
    def reach_rate(self) -> float:
        """Reached goals over goals that were reached or pursued long enough to count as failed."""
        return self.goals_reached / max(self.goals_reached + self.goals_stuck, 1)

    @property
    def steps_per_second(self) -> float:
        return self.steps / max(self.seconds, 1e-9)


def collect_maze2d(name: str, steps: int, seed: int, expert: ExpertConfig = ExpertConfig(),
                   progress: bool = True) -> tuple[dict[str, np.ndarray], CollectionStats, dict]:
    """Run the expert for ``steps`` steps; returns (arrays, stats, generation params)."""
    if steps <= 0:
        raise ValueError(f"steps must be positive, got {steps}")
    env = Maze2DEnv(name, multi_task=True)
    ctrl = ShortestPathExpert(env.geometry, expert)
    rng = np.random.default_rng(seed)
    cells = env.geometry.open_cells

    def new_goal(current_xy):
        here = env.geometry.world_to_cell(current_xy)
        others = cells[np.any(cells != here, axis=1)]
        cell = others[rng.integers(len(others))]
        return env.geometry.cell_to_world(cell) + rng.uniform(-RESET_JITTER, RESET_JITTER, 2)

    obs = np.empty((steps, 4), np.float32)
    act = np.empty((steps, 2), np.float32)
    rew = np.empty(steps, np.float32)
    goal_log = np.empty((steps, 2), np.float32)
    timeouts = np.zeros(steps, bool)
    reached = abandoned = stuck = contacts = 0
    since_goal = 0

    t0 = time.perf_counter()
    o = env.reset(seed=int(rng.integers(2**31)))
    goal = new_goal(o[:2])
    env.set_goal(goal)
    bar = tqdm(total=steps, desc=f"collect {name}", unit="step", disable=not progress, mininterval=0.5)
    for i in range(steps):
        a = ctrl.act(o, goal, rng)
        obs[i], act[i], goal_log[i] = o, a, goal
        r = env.step(a)
        rew[i] = r.reward
        contacts += r.wall_contact
        o = r.observation
        since_goal += 1
        if ctrl.arrived(o, goal):
            since_goal = 0
            reached += 1
            goal = new_goal(o[:2])
            env.set_goal(goal)
        if env.t >= env.episode_steps and i + 1 < steps:
            timeouts[i] = True
            abandoned += 1
            stuck += since_goal > STUCK_STEPS
            since_goal = 0
            o = env.reset(seed=int(rng.integers(2**31)))
            goal = new_goal(o[:2])
            env.set_goal(goal)
        if (i + 1) % 2000 == 0:
            bar.update(2000)
    bar.update(steps - bar.n)
    bar.close()
    timeouts[-1] = True
    seconds = time.perf_counter() - t0
    in_wall = int(env.geometry.in_wall(obs[:, :2].astype(np.float64), radius=0.0).sum())
    arrays = {
        "observations": obs, "actions": act, "rewards": rew,
        "terminals": np.zeros(steps, bool), "timeouts": timeouts, "infos/goal": goal_log,
    }
    stats = CollectionStats(steps, reached, abandoned, stuck, in_wall, contacts, seconds)
    params = {"env": name, "steps": steps, "seed": seed, "collector_version": COLLECTOR_VERSION,
              "expert": asdict(expert), "episode_steps": env.episode_steps,
              "goal_radius": env.goal_radius}
    env.close()
    return arrays, stats, params
