"""A stacking plan as received over ROS (the arm's part and the gripper's) turns into the planning
domain's own per-step actions."""
import numpy as np
import pytest

from rgg_ros.interface import locomotion_messages as lm
from rgg_ros.interface import stacking_messages as sm
from sim_bridge.plan_follower import InvalidPlan
from sim_bridge.stacking_lockstep import PLAN_STEPS, control_dt, hold_actions, plan_actions

LOWER, UPPER = np.full(7, -2.9), np.full(7, 2.9)


def planned_states(rng, knots=32):
    states = np.zeros((knots, 39))
    states[:, :7] = np.cumsum(rng.normal(0, 0.05, (knots, 7)), axis=0)
    states[9:20, 7 + 7] = 0.9           # block 0 held from knot 9 to 19
    states[25:, 7 + 8 + 7] = 0.7        # block 1 from knot 25
    return states


def test_the_actions_are_the_domains_execution_padded_by_holding_the_last():
    from rgg_ros.domains import domain_for

    states = planned_states(np.random.default_rng(0))
    arm = sm.stacking_trajectory_arrays(sm.plan_joint_trajectory(states, 4, control_dt(), "map", 5))
    attach = sm.stacking_trajectory_arrays(sm.attach_trajectory(states, 4, control_dt(), "map", 5))
    actions, clipped = plan_actions(arm, attach, control_dt(), PLAN_STEPS, LOWER, UPPER)
    expected = domain_for("kuka-stacking").execution(states, 4).actions           # (124, 11)
    padded = expected[np.minimum(np.arange(PLAN_STEPS), len(expected) - 1)]       # as rgg eval pads a plan
    assert actions.shape == (PLAN_STEPS, 11) and clipped == 0
    np.testing.assert_allclose(actions, padded, atol=1e-6)


def test_bad_plans_name_their_problem_and_targets_beyond_the_limits_are_clipped():
    states = planned_states(np.random.default_rng(1))
    dt = control_dt()

    attach = sm.stacking_trajectory_arrays(sm.attach_trajectory(states, 4, dt, "map", 5))

    def arrays(**change):
        msg = sm.plan_joint_trajectory(states, 4, dt, "map", 5)
        for key, value in change.items():
            setattr(msg, key, value)
        return sm.stacking_trajectory_arrays(msg)

    # the arm's part names the robot's 7 joints only: the old 11 names (attach values mixed in) are refused
    with pytest.raises(InvalidPlan, match="arm trajectory joint_names"):
        plan_actions(arrays(joint_names=list(sm.ARM_JOINTS + sm.ATTACH_JOINTS)), attach, dt, 8, LOWER, UPPER)
    with pytest.raises(InvalidPlan, match="attach trajectory joint_names"):
        plan_actions(arrays(), arrays(), dt, 8, LOWER, UPPER)
    with pytest.raises(InvalidPlan, match="no points"):
        plan_actions(arrays(points=[]), attach, dt, 8, LOWER, UPPER)
    backwards = sm.plan_joint_trajectory(states, 4, dt, "map", 5)
    backwards.points[3].time_from_start.sec = 0
    backwards.points[3].time_from_start.nanosec = 1
    with pytest.raises(InvalidPlan, match="strictly increase"):
        plan_actions(sm.stacking_trajectory_arrays(backwards), attach, dt, 8, LOWER, UPPER)
    short = sm.plan_joint_trajectory(states, 4, dt, "map", 5)
    short.points[2].positions = [0.0] * 6
    with pytest.raises(InvalidPlan, match="point 2 carries 6 positions"):
        plan_actions(sm.stacking_trajectory_arrays(short), attach, dt, 8, LOWER, UPPER)
    far = states.copy()
    far[:, 1] = 5.0
    actions, clipped = plan_actions(sm.stacking_trajectory_arrays(sm.plan_joint_trajectory(far, 4, dt, "map", 5)),
                                    attach, dt, 8, LOWER, UPPER)
    assert clipped == 8 and np.all(actions[:, 1] == 2.9)


def test_holding_keeps_the_joints_and_the_held_blocks():
    state = np.zeros(39)
    state[:7] = np.arange(7)
    state[7 + 2 * 8 + 7] = 1.0
    held = hold_actions(state, 3)
    assert held.shape == (3, 11) and np.all(held[:, :7] == np.arange(7)) and held[0, 7:].tolist() == [0, 0, 1, 0]


def test_an_observation_carries_the_goal_order_in_its_layout():
    msg = lm.observation_msg(np.zeros(39), [f"v{i}" for i in range(39)], 17, step=128, goal=[2, 0, 3, 1])
    assert msg.layout.dim[-1].label == "goal=2,0,3,1"
    obs = lm.observation_from_msg(msg)
    assert obs.stamp_ns == 17 and obs.step == 128 and obs.goal.tolist() == [2, 0, 3, 1]
    assert obs.names == tuple(f"v{i}" for i in range(39))
    assert lm.observation_from_msg(lm.observation_msg(np.zeros(2), ["a", "b"], 1)).goal is None
    msg.layout.dim[-1].label = "goal=two,zero"
    with pytest.raises(ValueError, match="goal label"):
        lm.observation_from_msg(msg)
