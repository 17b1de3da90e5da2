"""`rgg demo --env kuka-stacking` end to end on a tiny random model: two processes over DDS, the
three plans of an episode each executed whole, the bag read back and the filmstrip drawn; the
episode is rgg eval's episode of the same seed."""
import json

import numpy as np

from rgg_ros.bags.stacking_reader import read_stacking_bag
from rgg_ros.cli.main import main
from rgg_ros.interface import topics as itf

STACKING_DEMO_DOMAIN = 154
PLAN_STEPS, KNOTS = 128, 32


def test_the_stacking_demo_runs_an_episode_records_states_and_plans_and_draws_the_filmstrip(
        tiny_stacking_bundle, tmp_path, capsys):
    out = tmp_path / "demo"
    code = main(["demo", "--env", "kuka-stacking", "--bundle", str(tiny_stacking_bundle),
                 "--domain-id", str(STACKING_DEMO_DOMAIN), "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "episode 1/1 (seed 0): score" in printed and "tower height" in printed
    assert "planner time per plan median" in printed and "picture" in printed
    assert (out / "kuka-stacking-demo.png").stat().st_size > 10_000

    bag = read_stacking_bag(out / "bag")
    (episode,) = bag.episodes
    # a random model: its plans may throw a block off the table, and the planner refuses such a
    # state (the episode ends there, as in rgg eval)
    plans = episode["plans_applied"]
    assert plans >= 1 and episode["held_plans"] == 0
    assert episode["steps"] == plans * PLAN_STEPS and episode["planner_refused"] == (plans < 3)
    assert bag.msgtypes[itf.BLOCK_POSES.name] == "geometry_msgs/msg/PoseArray"
    # every state once, and the states a plan was awaited on again while the planner planned them
    assert bag.counts[itf.JOINT_STATES.name] == bag.counts[itf.BLOCK_POSES.name] >= plans * PLAN_STEPS + 1
    assert len(bag.joints) == plans * PLAN_STEPS + 1
    assert bag.plan_steps() == [0, PLAN_STEPS, 2 * PLAN_STEPS][:plans]
    # the plans' two parts (arm, gripper) read back together; the episode's goal is recorded
    assert all(p.positions.shape == (KNOTS, 11) and p.end_effector.shape == (KNOTS, 3) for p in bag.plans)
    assert bag.counts[itf.PLAN_ATTACH.name] == bag.counts[itf.PLAN_JOINT_TRAJECTORY.name]
    assert bag.counts[itf.STACKING_GOAL.name] == 1

    # Over ROS the episode is rgg eval's episode of the same seed: the first plan is the one the
    # evaluation draws there, and the scores agree.
    from rgg_ros.domains.plan_sequence import plan_seed
    from rgg_ros.planner_factory import make_planner
    from rgg_ros.domains import domain_for

    planner = make_planner(str(tiny_stacking_bundle), domain_for("kuka-stacking").planner_defaults())
    first = planner.plan_batch(_first_state(bag)[None], seed=plan_seed(0, 0))[0]
    np.testing.assert_allclose(bag.plans[0].positions[:, :7], first.states[:, :7], atol=1e-4)
    assert main(["eval", "--env", "kuka-stacking", "--bundle", str(tiny_stacking_bundle), "--planner", "diffuser",
                 "--episodes", "1", "--out", str(out / "eval.json"), "--no-progress"]) == 0
    (python_episode,) = json.loads((out / "eval.json").read_text())["per_episode"]
    assert python_episode["steps"] == episode["steps"]
    assert python_episode["return"] == episode["episode_return"]


def _first_state(bag) -> np.ndarray:
    """The episode's first state as the planner saw it (joints, then per block pose and flag)."""
    rows = [bag.joints[0]]
    for b in range(4):
        rows += [bag.block_positions[0, b], bag.block_quaternions[0, b], [0.0]]
    return np.concatenate(rows)
