"""The closed loop over real DDS: planner_node and sim_bridge_node as separate processes."""
import numpy as np
import pytest

from rgg_ros.bundle import shipped_bundles
from rgg_ros.harness.closed_loop import ClosedLoopConfig, run_closed_loop
from rgg_ros.tasks.waypoint_tracking import diffuser_action, waypoint_at

CLOSED_LOOP_DOMAIN = 175
SHIPPED = "maze2d-umaze"
SEED = 0


def paper_protocol_return(env, start, goal, waypoints) -> float:
    """The paper's open-loop protocol: Diffuser's controller on waypoint_at(t) from t = 0."""
    obs, ret = env.reset(start=start, goal=goal), 0.0
    for t in range(env.episode_steps):
        r = env.step(diffuser_action(obs, waypoint_at(waypoints, t)))
        obs, ret = r.observation, ret + r.reward
    return ret


@pytest.mark.skipif(SHIPPED not in shipped_bundles(),
                    reason=f"the shipped {SHIPPED} bundle is not trained yet (scripts/train_shipped_bundles.sh)")
def test_the_closed_loop_reaches_the_goal_in_umaze_within_the_episode(tmp_path):
    cfg = ClosedLoopConfig(env="maze2d-umaze", bundle=SHIPPED, method="diffuser", episodes=1, seed=SEED,
                           domain_id=CLOSED_LOOP_DOMAIN, out_dir=tmp_path, record=False)
    result = run_closed_loop(cfg, say=lambda text: None)
    assert result.ok, result.failures
    (episode,) = result.episodes
    assert episode["success"], episode
    assert episode["steps"] == 300 and episode["plans_adopted"] == 1   # the whole episode, one plan at t = 0

    # Over ROS the episode is exactly the paper's protocol on the same plan, computed here.
    from rgg_ros.planner_factory import make_planner
    from rgg_ros.planner_config import PlannerConfig, SamplerConfig
    from sim_bridge.envs.maze2d import Maze2DEnv
    from sim_bridge.plan_follower import episode_start_goal

    planner = make_planner(SHIPPED, PlannerConfig(method="diffuser", sampler=SamplerConfig(cfg.sampler, cfg.n_steps)))
    env = Maze2DEnv("maze2d-umaze")
    start, goal = episode_start_goal(env.sample_start_goal, SEED, episode=0)
    np.testing.assert_allclose(episode["start"], start, atol=1e-6)
    plan = planner.plan(start, goal, seed=SEED)
    assert episode["episode_return"] == paper_protocol_return(env, start, goal, plan.waypoints)
    env.close()
