"""`rgg demo --env hopper-medium` end to end on a tiny random model: two processes over DDS,
a few lockstep control steps, the bag read back and the picture drawn."""
import json

from rgg_ros.bags.locomotion_reader import read_locomotion_bag
from rgg_ros.cli.main import main
from rgg_ros.interface import topics as itf

LOCOMOTION_DEMO_DOMAIN = 162
STEPS = 3


def test_the_locomotion_demo_runs_an_episode_records_every_state_and_plan_and_draws_it(
        tiny_hopper_bundle, in_hopper_data_dir, capsys):
    out = in_hopper_data_dir / "demo"
    code = main(["demo", "--env", "hopper-medium", "--bundle", str(tiny_hopper_bundle), "--max-steps", str(STEPS),
                 "--domain-id", str(LOCOMOTION_DEMO_DOMAIN), "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "episode 1/1 (seed 0): return" in printed and "normalized score" in printed
    assert "planner time per plan median" in printed
    assert (out / "hopper-medium-demo.png").stat().st_size > 0

    bag = read_locomotion_bag(out / "bag")
    (episode,) = bag.episodes
    steps = episode["steps"]
    assert 1 <= steps <= STEPS and episode["plans_applied"] == steps
    assert bag.msgtypes[itf.PLAN_JOINT_TRAJECTORY.name] == "trajectory_msgs/msg/JointTrajectory"
    assert bag.counts[itf.JOINT_STATES.name] == steps + 1          # every state, the last one included
    assert len(bag.plans) == steps and all(p.torso is not None for p in bag.plans)
    assert set(p.stamp_ns for p in bag.plans) <= set(bag.state_stamps_ns.tolist())   # plans name their states

    # Over ROS the episode is rgg eval's episode of the same seed: the same states, seeds and plans.
    assert main(["eval", "--env", "hopper-medium", "--bundle", str(tiny_hopper_bundle), "--planner", "diffuser",
                 "--episodes", "1", "--max-steps", str(STEPS), "--out", str(out / "eval.json"), "--no-progress"]) == 0
    (python_episode,) = json.loads((out / "eval.json").read_text())["per_episode"]
    assert python_episode["steps"] == steps and python_episode["fell"] == episode["fell"]
    assert abs(python_episode["return"] - episode["episode_return"]) < 1e-6


def test_the_locomotion_demo_plans_from_the_bridges_joint_states_when_told(tiny_hopper_bundle, in_hopper_data_dir,
                                                                          capsys):
    out = in_hopper_data_dir / "demo-joint-states"
    code = main(["demo", "--env", "hopper-medium", "--bundle", str(tiny_hopper_bundle), "--max-steps", str(STEPS),
                 "--state-input", "joint_states", "--domain-id", str(LOCOMOTION_DEMO_DOMAIN + 1), "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 0 and "a plan per control step from joint_states" in printed, printed
    (episode,) = read_locomotion_bag(out / "bag").episodes
    assert episode["plans_applied"] == episode["steps"] >= 1, episode   # every step planned from its joint_states
    log = (out / f"{itf.PLANNER_NODE_NAME}.log").read_text()
    assert "planning from every state on joint_states" in log, log[-2000:]
