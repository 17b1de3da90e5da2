import numpy as np
import pytest

from rgg_ros.planner import PlanningInputError, SamplerConfig
from rgg_ros.planner_factory import load_planner


@pytest.fixture(scope="module")
def planner(tiny_bundle):
    return load_planner(tiny_bundle)


START = np.array([-1.0, -1.0, 0.1, -0.2])  # cell (3, 1) of U-Maze
GOAL = np.array([1.0, 1.0])                # cell (1, 3)


@pytest.mark.parametrize("sampler", [SamplerConfig("ddpm"), SamplerConfig("ddim", 3)])
def test_inpainting_is_exact_and_shapes_follow_the_config(tiny_bundle, sampler):
    planner = load_planner(tiny_bundle, sampler)
    plan = planner.plan(START, GOAL, seed=0)
    k = planner.config.knots
    assert plan.states.shape == (k, 4)
    np.testing.assert_allclose(plan.states[0], START, atol=1e-5)
    np.testing.assert_allclose(plan.states[-1], [*GOAL, 0.0, 0.0], atol=1e-5)
    assert plan.waypoints.shape == ((k - 1) * planner.config.stride + 1, 4)
    np.testing.assert_allclose(plan.waypoints[:: planner.config.stride], plan.states)
    assert plan.actions.shape == (len(plan.waypoints) - 1, 2)
    assert plan.infeasible.shape == (k - 1,) and plan.is_finite
    assert plan.timings["total_ms"] > 0


def test_batch_planning_matches_pairs(planner):
    starts = np.stack([START, START + [2.0, 0, 0, 0]])
    goals = np.stack([GOAL, GOAL - [2.0, 0]])
    plans = planner.plan_batch(starts, goals, seed=1)
    for p, s, g in zip(plans, starts, goals):
        np.testing.assert_allclose(p.states[0], s, atol=1e-5)
        np.testing.assert_allclose(p.states[-1, :2], g, atol=1e-5)


@pytest.mark.parametrize("start,goal,message,code", [
    ([np.nan, -1.0, 0.0, 0.0], GOAL, "start contains NaN", "INVALID_INPUT"),
    ([-1.0, -1.0, 0.0], GOAL, "start must have 4 values", "INVALID_INPUT"),
    (START, [1.0, 1.0, 0.0], "goal must have 2 or 4 values", "INVALID_INPUT"),
    (START, [np.inf, 1.0], "goal contains NaN or inf", "INVALID_INPUT"),
    (START, [9.0, 1.0], "goal .* is outside the map", "GOAL_OUTSIDE_MAP"),
    ([9.0, -1.0, 0.0, 0.0], GOAL, "start .* is outside the map", "START_OUTSIDE_MAP"),
    ([0.0, 0.0, 0.0, 0.0], GOAL, r"start .* is inside a wall of maze2d-umaze \(cell \(2, 2\)\)", "START_OCCUPIED"),
    (START, [0.0, 0.0], "goal .* is inside a wall", "GOAL_OCCUPIED"),
    ([-1.0, -1.0, 1e30, 0.0], GOAL, "start vx=1e\\+30 is far outside the range", "INVALID_INPUT"),
    ([-1.0, -1.0, 0.0, 1e6], GOAL, "start vy=1e\\+06 is far outside the range", "INVALID_INPUT"),
])
def test_bad_input_gets_a_clear_error_and_a_code(planner, start, goal, message, code):
    with pytest.raises(PlanningInputError, match=message) as e:
        planner.plan(start, goal)
    assert e.value.code == code


def test_unknown_sampler_is_refused():
    with pytest.raises(ValueError, match="unknown sampler"):
        SamplerConfig("euler")


def test_a_domain_that_plans_once_per_goal_runs_its_networks_eagerly_unless_told(tiny_bundle):
    from rgg_ros.planner_factory import make_planner
    from rgg_ros.planner_config import PlannerConfig

    assert make_planner(tiny_bundle, PlannerConfig(method="diffuser")).inference == "eager"
    assert make_planner(tiny_bundle, PlannerConfig(method="diffuser"), inference="fast").inference == "fast"
