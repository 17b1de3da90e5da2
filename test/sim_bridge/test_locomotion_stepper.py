"""The lockstep episode and plan checks of the locomotion bridge (no ROS)."""
import numpy as np
import pytest

from rgg_ros.domains.locomotion import layout_of
from rgg_ros.tasks.locomotion_spec import LOCOMOTION_SPECS
from sim_bridge.envs.locomotion import LocomotionEnv, make_gym_env
from sim_bridge.locomotion_stepper import (LockstepEpisode, check_joint_values, first_action, layout_joint_names,
                                           observation_names)
from sim_bridge.plan_follower import InvalidPlan

LOW, HIGH = -np.ones(3), np.ones(3)


@pytest.mark.parametrize("robot", sorted(LOCOMOTION_SPECS))
def test_the_bridge_names_the_state_as_the_planning_domain_does_and_knows_the_control_step(robot):
    env = LocomotionEnv(robot)
    try:
        joints = layout_joint_names(env.joint_names())
        layout = layout_of(robot)
        assert observation_names(joints) == layout.observations
        assert tuple(f"{j}_torque" for j in joints[3:]) == layout.actions
        qpos, qvel = env.joint_state()
        assert len(qpos) == len(qvel) == len(joints)
    finally:
        env.close()
    gym = make_gym_env(robot)
    assert gym.unwrapped.dt == pytest.approx(LOCOMOTION_SPECS[robot].control_dt)
    gym.close()


def test_the_first_action_is_clipped_and_bad_plans_are_refused_by_name():
    action, clipped = first_action([[0.5, 2.0, -3.0], [0.0, 0.0, 0.0]], 3, LOW, HIGH)
    assert action.tolist() == [0.5, 1.0, -1.0] and clipped
    assert not first_action([[0.1, 0.2, 0.3]], 3, LOW, HIGH)[1]
    for efforts, reason in (([], "no points"), ([[0.1, 0.2]], "2 torques"), ([[0.1, 0.2, 0.3], [np.nan] * 3], "NaN")):
        with pytest.raises(InvalidPlan, match=reason):
            first_action(efforts, 3, LOW, HIGH)


def test_a_plan_with_a_non_finite_joint_position_or_velocity_is_refused():
    check_joint_values([[0.1, 0.2]], [[0.0, 0.0]])
    with pytest.raises(InvalidPlan, match="position is NaN"):
        check_joint_values([[0.1, np.inf]], [[0.0, 0.0]])
    with pytest.raises(InvalidPlan, match="velocity is NaN"):
        check_joint_values([[0.1, 0.2]], [[np.nan, 0.0]])


def test_an_episode_ends_at_max_steps_with_its_score():
    env = LocomotionEnv("hopper")
    try:
        episode = LockstepEpisode(env, "hopper-medium", 0, 0, max_steps=3)
        while not episode.done:
            episode.apply(episode.zero_action())
        record = episode.result()
    finally:
        env.close()
    assert record.steps == 3 and not record.fell and record.episode_return > 0
    assert record.normalized_score == pytest.approx(100 * (record.episode_return + 20.272305) / (3234.3 + 20.272305))
