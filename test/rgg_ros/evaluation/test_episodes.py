import numpy as np

from rgg_ros.evaluation.expert_planner import ExpertPlanner
from rgg_ros.evaluation.maze2d_eval import EvalConfig, evaluate, run_plan
from sim_bridge.controllers.waypoint_tracking import interpolate_waypoints
from sim_bridge.envs.maze2d import Maze2DEnv


def test_expert_plans_score_and_touch_no_wall():
    planner = ExpertPlanner("maze2d-umaze", horizon=128, stride=4)
    res = evaluate(planner, EvalConfig("maze2d-umaze", episodes=6, seed=0, batch_size=3), progress=False)
    assert res["episodes"] == 6 and len(res["per_episode"]) == 6
    assert res["success_rate"] == 1.0 and res["artifact_rate"] == 0.0
    assert res["score"]["mean"] > 50
    for key in ("env", "planner", "seed", "own_score", "collision_rate", "latency_ms"):
        assert key in res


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
