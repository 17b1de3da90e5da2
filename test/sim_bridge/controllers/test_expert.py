import numpy as np
import pytest

from sim_bridge.controllers.expert import ExpertConfig, ShortestPathExpert
from sim_bridge.envs.maze2d import Maze2DEnv


@pytest.mark.parametrize("name", ["maze2d-umaze", "maze2d-medium", "maze2d-large"])
def test_expert_reaches_random_goals_without_touching_walls(name):
    env = Maze2DEnv(name, multi_task=True)
    expert = ShortestPathExpert(env.geometry, ExpertConfig())  # with the data's action noise
    rng = np.random.default_rng(0)
    reached = contacts = 0
    for seed in range(50):
        obs = env.reset(seed=seed)
        for _ in range(env.episode_steps):
            r = env.step(expert.act(obs, env.goal, rng))
            obs = r.observation
            contacts += r.wall_contact
            if expert.arrived(obs, env.goal):
                reached += 1
                break
    env.close()
    assert reached >= 50 * 0.99
    assert contacts == 0
