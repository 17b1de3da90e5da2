import numpy as np
import pytest

from rgg_ros.domains import PlanningInputError, domain_for
from rgg_ros.domains.maze2d import Maze2DDomain, run_plan
from rgg_ros.tasks.waypoint_tracking import interpolate_waypoints
from sim_bridge.envs.maze2d import Maze2DEnv


def test_domains_are_found_by_their_env_prefix():
    d = domain_for("maze2d-umaze")
    assert isinstance(d, Maze2DDomain) and d.env == "maze2d-umaze" and d.layout.observation_dim == 4
    with pytest.raises(ValueError, match="unknown env 'ant-medium': expected a Maze2D map"):
        domain_for("ant-medium")


def test_conditioning_feasibility_and_execution():
    d = domain_for("maze2d-umaze")
    assert d.condition_knots(24) == {"start": 0, "goal": 23}
    np.testing.assert_allclose(d.check_goal([1.0, 1.0]), [1.0, 1.0, 0.0, 0.0])   # at rest
    start, goal = [*d.geometry.cell_to_world((3, 1)), 0.0, 0.0], d.geometry.cell_to_world((1, 1))
    through_wall = np.linspace(np.r_[start[:2], 0, 0], np.r_[goal, 0, 0], 8)
    assert d.infeasible_transitions(through_wall).any()
    ex = d.execution(through_wall, stride=4)
    assert ex.waypoints.shape == (29, 4) and ex.actions.shape == (28, 2)
    with pytest.raises(PlanningInputError, match="inside a wall") as e:
        d.check_start([0.0, 0.0, 0.0, 0.0])
    assert e.value.code == "START_OCCUPIED"


def test_episode_tasks_depend_on_the_seed_only():
    d = domain_for("maze2d-umaze")
    a, b = d.episode_tasks(5, 4, False), d.episode_tasks(5, 6, False)
    assert [t.seed for t in a] == [5, 6, 7, 8]
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.start, y.start)


def test_a_plan_through_a_wall_is_an_artifact_and_strict_walls_stops_at_contact():
    env = Maze2DEnv("maze2d-umaze")
    g = env.geometry
    start = np.array([*g.cell_to_world((3, 1)), 0.0, 0.0])
    goal = g.cell_to_world((1, 1))  # straight up through the wall row 2
    knots = np.linspace(np.r_[start[:2], 0, 0], np.r_[goal, 0, 0], 8)
    crossings = g.segment_hits_wall(knots[:-1, :2], knots[1:, :2])
    assert crossings.any()
    wp = interpolate_waypoints(knots, 4)
    paper = run_plan(env, start, goal, wp, strict_walls=False)
    strict = run_plan(env, start, goal, wp, strict_walls=True)
    assert paper.contact_step >= 0 and strict.contact_step == paper.contact_step
    assert len(strict.xy) < len(paper.xy) == env.episode_steps + 1
    assert strict.episode_return == 0.0 == paper.episode_return  # the wall holds: no goal


def test_strict_return_counts_only_reward_before_the_first_contact():
    env = Maze2DEnv("maze2d-umaze")
    g = env.geometry
    goal = g.cell_to_world((1, 1))
    start = np.array([*goal, 0.0, 0.0])  # at the goal, then pushed into the wall on its left
    knots = np.array([[*goal, 0, 0], [goal[0] - 1.0, goal[1], 0, 0]])
    roll = run_plan(env, start, goal, interpolate_waypoints(knots, 20))
    assert roll.contact_step > 0
    assert 0 < roll.strict_return <= roll.contact_step < roll.episode_return


def test_a_goal_within_tolerance_of_free_space_moves_there_and_one_beyond_is_refused_naming_the_distance():
    d = domain_for("maze2d-large")
    free = d.goal_within_tolerance([-1.5, 3.0], 0.2)
    assert free.moved_m == 0.0 and list(free.goal) == [-1.5, 3.0]
    moved = d.goal_within_tolerance([-0.9, 3.0], 0.2)          # 0.1 m inside wall cell (1, 5)
    assert moved.moved_m == pytest.approx(0.1, abs=1e-5)
    assert moved.goal[0] < -1.0 and moved.goal[1] == 3.0
    np.testing.assert_allclose(d.check_goal(moved.goal), [moved.goal[0], 3.0, 0.0, 0.0])   # planned as it is
    with pytest.raises(PlanningInputError, match=r"goal \[-0.5, 3.0\] is inside a wall of maze2d-large "
                                                 r"\(cell \(1, 5\)\); the nearest free goal is 0.5 m away, "
                                                 r"beyond tolerance 0.2") as e:
        d.goal_within_tolerance([-0.5, 3.0], 0.2)
    assert e.value.code == "GOAL_OCCUPIED"
    with pytest.raises(PlanningInputError, match="outside the map .* the nearest free goal is 1.5 m away") as e:
        d.goal_within_tolerance([-1.5, 5.0], 1.0)
    assert e.value.code == "GOAL_OUTSIDE_MAP"
    assert d.goal_within_tolerance([-1.5, 5.0], 1.6).moved_m == pytest.approx(1.5, abs=1e-5)
