"""The stacking task: placement, scoring (with the lower block's flag tested), scripted towers."""
import numpy as np
import pytest

from rgg_ros.tasks.stacking_spec import N_BLOCKS, STATE_DIM, block_positions, block_slice, order_reward, stacking_score, tower_height
from sim_bridge.envs.kuka_stacking import KukaStackingEnv


def state_with(positions, attached=(0, 0, 0, 0)):
    s = np.zeros(STATE_DIM)
    for b, (p, a) in enumerate(zip(positions, attached)):
        s[block_slice(b, "pos")] = p
        s[block_slice(b, "quat")] = (0, 0, 0, 1)
        s[block_slice(b, "attached")] = a
    return s


SPREAD = [(0.6, 0, 0.03), (0, 0.6, 0.03), (-0.6, 0, 0.03), (0, -0.6, 0.03)]
TOWER = [(0.6, 0, 0.03), (0.6, 0.01, 0.09), (0.61, 0, 0.15), (0.6, 0, 0.21)]


def test_tower_height_counts_the_tallest_chain():
    assert tower_height(state_with(SPREAD)) == 0
    assert tower_height(state_with(TOWER)) == 3
    two = [TOWER[0], TOWER[1], SPREAD[2], SPREAD[3]]
    assert tower_height(state_with(two)) == 1


def test_an_attached_block_stacks_nothing_upper_or_lower():
    # the reference checks the upper block's flag twice; a held lower block must break the chain too
    assert tower_height(state_with(TOWER, attached=(0, 0, 0, 1))) == 2
    assert tower_height(state_with(TOWER, attached=(1, 0, 0, 0))) == 2


def test_order_reward_counts_pairs_of_the_goal_order():
    s = state_with(TOWER)      # 0 at the bottom, then 1, 2, 3
    assert order_reward(s, [0, 1, 2, 3]) == 3
    assert order_reward(s, [3, 2, 1, 0]) == 0
    # "on" is the reference's test: higher and within 0.2 in xy, not necessarily touching
    assert order_reward(s, [0, 1, 3, 2]) == 2
    assert order_reward(s, [1, 0, 2, 3]) == 2
    assert stacking_score(3) == pytest.approx(100.0)


@pytest.fixture(scope="module")
def env():
    e = KukaStackingEnv()
    yield e
    e.close()


def test_reset_places_blocks_apart_on_the_circle(env):
    for seed in range(5):
        s = env.reset(seed)
        pos = block_positions(s)
        assert s.shape == (STATE_DIM,)
        np.testing.assert_allclose(np.linalg.norm(pos[:, :2], axis=1), 0.6, atol=1e-3)
        d = np.linalg.norm(pos[:, None, :2] - pos[None, :, :2], axis=-1)[~np.eye(N_BLOCKS, dtype=bool)]
        assert d.min() > 0.2 * np.sqrt(2)
        assert sorted(env.goal_order) == [0, 1, 2, 3]


def test_reset_is_reproducible(env):
    np.testing.assert_array_equal(env.reset(7), env.reset(7))
    assert not np.array_equal(env.reset(7), env.reset(8))


def test_the_scripted_demonstrator_builds_the_goal_tower(env):
    from sim_bridge.controllers.stacking_script import HOME, StackingScript, run_tower

    env.reset(3, HOME)
    order = env.goal_order.copy()
    steps = []
    run_tower(env, StackingScript(), order, np.random.default_rng(3), lambda s, q, a: steps.append(a))
    assert len(steps) == 3 * 128
    assert env.reward() == 3 and env.reward(order) == 3


def test_attach_holds_a_block_and_release_lets_it_go(env):
    env.reset(0)
    env.set_attachments(np.array([True, False, False, False]))
    assert env.state()[block_slice(0, "attached")][0] == 1.0
    env.set_attachments(np.zeros(N_BLOCKS, bool))
    assert env.state()[block_slice(0, "attached")][0] == 0.0 and not env.constraints
