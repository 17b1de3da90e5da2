"""The stacking domain: inputs it refuses, how a plan is executed, the episode protocol."""
import numpy as np
import pytest

from rgg_ros.domains import PlanningInputError, domain_for
from rgg_ros.domains.plan_sequence import run_plan_sequence
from rgg_ros.domains.stacking import PLAN_STEPS, StackingDomain
from rgg_ros.tasks.stacking_spec import N_JOINTS


@pytest.fixture(scope="module")
def domain():
    d = domain_for("kuka-stacking")
    yield d
    d.close()


def test_both_tasks_are_found_by_name():
    assert isinstance(domain_for("kuka-stacking-conditional"), StackingDomain)
    with pytest.raises(ValueError, match="unknown stacking env"):
        StackingDomain("kuka-stacking-5")


def test_check_start_names_the_problem(domain):
    good = np.asarray(domain.episode_tasks(0, 1)[0].start, dtype=np.float64)   # a state the world can be in
    assert domain.check_start(good).shape == (39,)
    with pytest.raises(PlanningInputError, match="39 values"):
        domain.check_start(np.zeros(38))
    with pytest.raises(PlanningInputError, match="NaN"):
        domain.check_start(np.full(39, np.nan))
    bad = good.copy()
    bad[3] = 2.5
    with pytest.raises(PlanningInputError, match="joint_4 .* outside its limits"):
        domain.check_start(bad)


def test_check_start_refuses_states_the_world_cannot_be_in(domain):
    good = np.asarray(domain.episode_tasks(0, 1)[0].start, dtype=np.float64)
    b0, b1 = slice(N_JOINTS, N_JOINTS + 8), slice(N_JOINTS + 8, N_JOINTS + 16)
    cases = {"blocks 0 and 1 are inside each other": lambda s: s.__setitem__(slice(N_JOINTS, N_JOINTS + 3),
                                                                             s[b1][:3]),
             "block0_z = -0.05 m puts the block inside the table": lambda s: s.__setitem__(N_JOINTS + 2, -0.05),
             "block0's orientation .* not a unit quaternion": lambda s: s.__setitem__(slice(N_JOINTS + 3, N_JOINTS + 7), 0.0),
             "block0_attached = 0.5; it must be 0": lambda s: s.__setitem__(N_JOINTS + 7, 0.5),
             "blocks 0 and 1 are all held .* one block at a time": lambda s: s.__setitem__([N_JOINTS + 7, N_JOINTS + 15], 1.0),
             r"block0 is free \(not held\) with its centre 0.470 m above .* mid-air": lambda s: s.__setitem__(N_JOINTS + 2, 0.5)}
    for reason, edit in cases.items():
        bad = good.copy()
        edit(bad)
        with pytest.raises(PlanningInputError, match=reason):
            domain.check_start(bad)
    assert good[b0].shape == (8,)


def test_the_conditional_task_names_a_missing_or_malformed_goal_order():
    d = domain_for("kuka-stacking-conditional")
    with pytest.raises(PlanningInputError, match="need the goal order"):
        d.check_goal(None)
    for bad in ([0, 0, 1, 2], [0, 1, 2], [0, 1, 2, 4], [0.5, 1, 2, 3]):
        with pytest.raises(PlanningInputError, match="permutation of 0..3"):
            d.check_goal(bad)
    assert d.check_goal([2, 0, 3, 1]).tolist() == [2, 0, 3, 1]


def test_execution_interpolates_joints_and_switches_grasps_at_knots(domain):
    states = np.zeros((32, 39))
    states[:, :N_JOINTS] = np.linspace(0, 1, 32)[:, None]
    states[10:, N_JOINTS + 7] = 1.0            # block 0 attached from knot 10
    ex = domain.execution(states, 4)
    assert ex.actions.shape == (31 * 4, 11) and ex.waypoints.shape == (31 * 4 + 1, 39)
    np.testing.assert_allclose(ex.actions[:, 0], np.linspace(0, 1, 125)[1:], atol=1e-9)
    attach = ex.actions[:, N_JOINTS]
    # step j reaches time (j + 1) / 4 knots: attached once the next knot shows it
    assert attach[:36].max() == 0 and attach[36:].min() == 1


class ScriptedPlanner:
    """Plans the demonstrator's own moves (a stand-in for a model, to test the protocol)."""

    def __init__(self, moves):
        self.moves, self.domain = moves, domain_for("kuka-stacking")

    def plan_batch(self, starts, goals=None, seed=0):
        from rgg_ros.planner import Plan

        plans = []
        for i, s in enumerate(starts):
            states = self.moves[i].pop(0)
            states[0] = s
            ex = self.domain.execution(states, 4)
            plans.append(Plan(states=states, waypoints=ex.waypoints, actions=ex.actions, stride=4,
                              timings={"total_ms": 1.0}))
        return plans


def test_three_consecutive_plans_of_the_demonstrator_build_a_tower(domain):
    from sim_bridge.data.stacking_datasets import DemoRun, collect_chunk, demo_seed
    from rgg_ros.domains.base import EpisodeTask

    obs = collect_chunk(DemoRun(demos=1, seed=0, per_chunk=1), 0)["observations"].astype(np.float64)
    moves = [[obs[k * PLAN_STEPS:(k + 1) * PLAN_STEPS:4].copy() for k in range(3)]]
    sims = [domain.open_simulator()]
    task = EpisodeTask(0, demo_seed(0, 0), sims[0].reset_episode(demo_seed(0, 0)), None)
    try:
        logs = run_plan_sequence(ScriptedPlanner(moves), sims, [task], 0, 3, PLAN_STEPS, domain.artifact_kinds)
    finally:
        sims[0].close()
    assert logs[0].steps == 3 * PLAN_STEPS
    assert logs[0].reward == 3
    assert not any(logs[0].kinds.values())
