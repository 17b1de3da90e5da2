"""Methods on block stacking: one model plans both tasks; the conditional one is guided by the
goal-order objective, and a goal order that is not one is refused."""
import numpy as np
import pytest

from rgg_ros.domains import PlanningInputError
from rgg_ros.domains.stacking_goal import GoalPairValue
from rgg_ros.planner_factory import available_methods, make_planner
from rgg_ros.planner_config import PlannerConfig


@pytest.fixture(scope="module")
def start():
    from rgg_ros.domains import domain_for

    return domain_for("kuka-stacking").episode_tasks(0, 1)[0].start


def test_the_conditional_task_plans_with_the_unconditional_model_and_its_objective(tiny_stacking_bundle, start):
    planner = make_planner(tiny_stacking_bundle, PlannerConfig(method="diffuser"), gap_bundle=None,
                           env="kuka-stacking-conditional")
    assert planner.domain.env == "kuka-stacking-conditional"
    assert isinstance(planner.value_function, GoalPairValue)
    plans = planner.plan_batch(np.stack([start, start]), np.array([[0, 1, 2, 3], [3, 2, 1, 0]]), seed=0)
    assert all(p.value is not None and p.value <= 0 for p in plans)
    with pytest.raises(PlanningInputError, match="permutation"):
        planner.plan(start, [0, 1, 1, 3])
    assert "diffuser" in available_methods(tiny_stacking_bundle)


def test_the_unconditional_task_takes_no_goal_and_no_objective(tiny_stacking_bundle, start):
    planner = make_planner(tiny_stacking_bundle, PlannerConfig(method="diffuser"), gap_bundle=None)
    assert planner.value_function is None
    assert planner.plan(start, seed=0).states.shape == (32, 39)
    with pytest.raises(PlanningInputError, match="take no goal"):
        planner.plan(start, [0, 1, 2, 3])


def test_a_model_is_refused_for_a_task_of_another_dataset(tiny_stacking_bundle):
    with pytest.raises(ValueError, match="cannot plan maze2d-umaze"):
        make_planner(tiny_stacking_bundle, PlannerConfig(method="diffuser"), gap_bundle=None, env="maze2d-umaze")
