import numpy as np
import pytest

from rgg_ros.action_bounds import clip_to_bounds


def test_values_outside_are_clipped_and_counted_with_their_excess():
    actions = np.array([[0.5, -1.27, 1.0], [1.1, 0.0, -0.2]])
    held = clip_to_bounds(actions, (-np.ones(3), np.ones(3)))
    assert held.clipped == 2 and held.excess == pytest.approx(0.27)
    np.testing.assert_array_equal(held.actions, [[0.5, -1.0, 1.0], [1.0, 0.0, -0.2]])
    inside = clip_to_bounds(held.actions, (-np.ones(3), np.ones(3)))
    assert inside.clipped == 0 and inside.excess == 0.0


def test_no_bounds_or_no_actions_leave_the_plan_as_it_is():
    actions = np.array([[5.0, -5.0]])
    held = clip_to_bounds(actions, None)
    assert held.clipped == 0 and held.actions is actions
    assert clip_to_bounds(None, (-np.ones(2), np.ones(2))) is None


def test_a_hopper_plan_never_leaves_the_torque_range():
    from rgg_ros.planner_factory import make_planner

    planner = make_planner("hopper-medium")   # the shipped model: its raw torques reach past 1
    low, high = planner.domain.action_bounds()
    start = np.array([1.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    plans = [planner.plan(start, seed=s) for s in range(4)]
    for plan in plans:
        assert np.all(plan.actions >= low) and np.all(plan.actions <= high)
        assert (plan.clipped_actions > 0) == (plan.action_excess > 0)
    # the model's raw actions spill out of [-1, 1]: the clip is exercised, not vacuous
    assert sum(p.clipped_actions for p in plans) > 0


@pytest.mark.parametrize("env", ["maze2d-umaze", "hopper-medium", "walker2d-medium", "kuka-stacking"])
def test_every_domain_names_its_action_bounds(env):
    from rgg_ros.domains import domain_for

    low, high = domain_for(env).action_bounds()
    assert low.shape == high.shape and np.all(low < high)
