import numpy as np
import pytest

from rgg_ros.tasks.waypoint_tracking import diffuser_action, interpolate_waypoints, waypoint_at
from sim_bridge.plan_follower import (EpisodeResult, EpisodeScore, PlanFollower, TimedPlan, episode_start_goal,
                                      waypoints_from_timed_poses)

DT = 0.01
STEP_NS = 10_000_000


def timed(xy, start_ns=1_000, step_ns=STEP_NS):
    xy = np.asarray(xy, dtype=float)
    return TimedPlan(start_ns, start_ns + np.arange(len(xy), dtype=np.int64) * step_ns, xy)


KNOTS = np.array([[0.0, 0.0, 0.0, 0.0], [0.4, 0.0, 10.0, 0.0], [0.8, 0.4, 0.0, 10.0], [0.8, 0.8, 0.0, 0.0]])
WAYPOINTS = interpolate_waypoints(KNOTS, 4)


def test_poses_one_step_apart_become_the_same_positions_with_velocities_from_their_stamps():
    plan = timed(WAYPOINTS[:, :2])
    w = waypoints_from_timed_poses(plan.times_ns, plan.xy, DT)
    np.testing.assert_allclose(w[:, :2], WAYPOINTS[:, :2])
    np.testing.assert_allclose(w[1, 2:], (WAYPOINTS[2, :2] - WAYPOINTS[0, :2]) / (2 * DT))   # central difference
    np.testing.assert_allclose(w[-1, 2:], 0.0)                                              # ends at rest


def test_planned_velocities_are_kept_when_the_plan_carries_them():
    plan = timed(WAYPOINTS[:, :2])
    w = waypoints_from_timed_poses(plan.times_ns, plan.xy, DT, velocities=WAYPOINTS[:, 2:])
    np.testing.assert_allclose(w, WAYPOINTS)   # exactly the waypoints rgg eval follows


def test_poses_at_another_spacing_are_resampled_onto_simulator_steps():
    coarse = timed(WAYPOINTS[::2, :2], step_ns=2 * STEP_NS)
    w = waypoints_from_timed_poses(coarse.times_ns, coarse.xy, DT)
    np.testing.assert_allclose(w[:, :2], WAYPOINTS[:, :2], atol=1e-12)   # the plan is piecewise linear
    with pytest.raises(ValueError, match="increase"):
        waypoints_from_timed_poses(np.array([0, 0]), np.zeros((2, 2)), DT)


def test_the_plan_is_tracked_from_the_step_whose_state_it_started_from():
    follower = PlanFollower(DT)
    state = np.array([0.0, 0.0, 0.1, 0.0])
    follower.new_episode(state)
    for step in range(6):
        follower.record_state(1_000 + step, step, state)
    plan = timed(WAYPOINTS[:, :2], start_ns=1_003)       # planned from the state of step 3
    assert follower.offer(plan).startswith("adopted") and follower.following
    w = waypoints_from_timed_poses(plan.times_ns, plan.xy, DT)
    for step in (3, 5, 40):                                # 40: past the end of the plan
        np.testing.assert_allclose(follower.action(state, step), diffuser_action(state, waypoint_at(w, step - 3)))


def test_a_plan_from_another_episode_is_ignored_and_an_empty_plan_holds_position():
    follower = PlanFollower(DT)
    follower.new_episode(np.array([1.0, 1.0, 0.0, 0.0]))
    follower.record_state(7, 0, np.array([1.0, 1.0, 0.0, 0.0]))
    assert follower.offer(timed(WAYPOINTS[:, :2], start_ns=6)).startswith("ignored")
    assert not follower.following and not follower.wait_decision(0.0)
    moving = np.array([1.2, 1.0, 0.5, 0.0])
    follower.record_state(8, 1, moving)
    assert follower.offer(timed(np.zeros((0, 2)))) == "empty plan: holding position"
    assert follower.wait_decision(0.0) and not follower.following
    # held where the last state was, at rest: Diffuser's controller brakes towards it
    np.testing.assert_allclose(follower.action(moving, 2), diffuser_action(moving, [1.2, 1.0, 0.0, 0.0]))


def test_episode_score_counts_return_contacts_and_success():
    score = EpisodeScore(EpisodeResult(0, 5, "maze2d-umaze", [0, 0, 0, 0], [1, 1]), lambda r: 2 * r)
    for reward, contact in [(0.0, False), (0.0, True), (1.0, False), (1.0, True)]:
        score.add(reward, contact)
    r = score.finish(plans_adopted=1)
    assert (r.steps, r.episode_return, r.normalized_score, r.success) == (4, 2.0, 4.0, True)
    assert r.wall_contact and r.first_contact_step == 1 and r.plans_adopted == 1
    assert r.to_dict()["seed"] == 5


def test_following_a_plan_in_the_simulator_matches_the_paper_protocol():
    """Closed loop without ROS: the follower fed the plan as timed poses returns what the paper's
    open-loop protocol (waypoint_at(t) with Diffuser's controller from t = 0) returns."""
    from sim_bridge.envs.maze2d import Maze2DEnv

    def paper_protocol(env, start, goal, waypoints):
        obs, ret = env.reset(start=start, goal=goal), 0.0
        for t in range(env.episode_steps):
            r = env.step(diffuser_action(obs, waypoint_at(waypoints, t)))
            obs, ret = r.observation, ret + r.reward
        return ret

    env = Maze2DEnv("maze2d-umaze")
    start, goal = episode_start_goal(env.sample_start_goal, seed=0, episode=0)
    g = env.geometry
    knots = np.array([[*start[:2], 0, 0], [*g.cell_to_world((3, 3)), 0, 0], [*g.cell_to_world((1, 3)), 0, 0],
                      [*goal, 0, 0]])
    poses = interpolate_waypoints(knots, 60)[:, :2]
    plan = timed(poses, start_ns=1)
    expected = paper_protocol(env, start, goal, waypoints_from_timed_poses(plan.times_ns, plan.xy, env.dt))

    follower, obs = PlanFollower(env.dt), env.reset(start=start, goal=goal)
    follower.new_episode(obs)
    follower.record_state(1, 0, obs)
    follower.offer(plan)
    ret = 0.0
    for t in range(env.episode_steps):
        r = env.step(follower.action(obs, t))
        obs, ret = r.observation, ret + r.reward
    env.close()
    assert ret == expected and ret > 0
