import numpy as np
import pytest

from sim_bridge.envs.maze2d import D4RL_GOAL_RADIUS, Maze2DEnv


@pytest.fixture(scope="module")
def umaze():
    env = Maze2DEnv("maze2d-umaze")
    yield env
    env.close()


def _rollout(env, seed, actions):
    obs = [env.reset(seed=seed)]
    for a in actions:
        obs.append(env.step(a).observation)
    return np.array(obs), env.goal.copy()


def test_seeded_reset_and_steps_are_deterministic(umaze):
    actions = np.random.default_rng(0).uniform(-1, 1, (50, 2))
    a, ga = _rollout(umaze, 7, actions)
    b, gb = _rollout(umaze, 7, actions)
    c, _ = _rollout(umaze, 8, actions)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ga, gb)
    assert not np.allclose(a[0], c[0])


def test_single_task_goal_is_the_d4rl_cell(umaze):
    umaze.reset(seed=1)
    np.testing.assert_allclose(umaze.goal, umaze.geometry.cell_to_world((1, 1)))


def test_multi_task_goal_is_an_open_cell_other_than_the_start():
    env = Maze2DEnv("maze2d-large", multi_task=True)
    goals = []
    for seed in range(20):
        obs = env.reset(seed=seed)
        g = env.geometry
        assert g.is_open_cell(g.world_to_cell(env.goal))
        assert tuple(g.world_to_cell(env.goal)) != tuple(g.world_to_cell(obs[:2]))
        goals.append(env.goal)
    assert len({tuple(np.round(x, 3)) for x in goals}) > 10
    env.close()


def test_observation_action_and_truncation(umaze):
    obs = umaze.reset(seed=0)
    assert obs.shape == (4,)
    r = None
    for _ in range(umaze.episode_steps):
        r = umaze.step([5.0, -5.0])  # clipped to [-1, 1] by PointMaze
    assert r.truncated and umaze.t == 300
    assert np.all(np.abs(r.observation[2:]) <= 5.0 + 1e-9)  # PointMaze's velocity clip


def test_sparse_reward_within_d4rl_radius(umaze):
    goal = umaze.geometry.cell_to_world((1, 1))
    umaze.reset(start=np.array([goal[0] + 0.3, goal[1], 0.0, 0.0]))
    assert umaze.step([0.0, 0.0]).reward == 1.0
    umaze.reset(start=np.array([goal[0] + D4RL_GOAL_RADIUS + 0.2, goal[1], 0.0, 0.0]))
    assert umaze.step([0.0, 0.0]).reward == 0.0


def test_wall_contact_from_mujoco_contacts(umaze):
    centre = umaze.geometry.cell_to_world((1, 1))  # wall (1, 0) on its left, (0, 1) above
    umaze.reset(start=np.array([*centre, 0.0, 0.0]))
    assert not umaze.step([0.0, 0.0]).wall_contact  # resting on the ground is no wall contact
    touched = any(umaze.step([-1.0, 0.0]).wall_contact for _ in range(100))
    assert touched
    assert not umaze.geometry.in_wall(umaze.observation[:2], radius=0.0)  # walls are solid


def test_bad_start_is_rejected(umaze):
    with pytest.raises(ValueError, match="inside a wall"):
        umaze.reset(start=np.array([*umaze.geometry.cell_to_world((0, 0)), 0.0, 0.0]))
    with pytest.raises(ValueError, match="finite"):
        umaze.reset(start=np.array([np.nan, 0.0, 0.0, 0.0]))
