"""The stacking artifact checks flag what is impossible and pass what the demonstrator does."""
import numpy as np
import pytest

from rgg_ros.domains.stacking_checks import KINDS, artifact_kinds
from rgg_ros.tasks.stacking_spec import block_slice


@pytest.fixture(scope="module")
def kin():
    from sim_bridge.envs.kuka_kinematics import KukaKinematics

    k = KukaKinematics()
    yield k
    k.close()


@pytest.fixture(scope="module")
def demo_plan():
    """One move of the scripted demonstrator at stride 4: a plan without artifacts."""
    from sim_bridge.data.stacking_datasets import DemoRun, collect_chunk

    obs = collect_chunk(DemoRun(demos=1, seed=0, per_chunk=1), 0)["observations"].astype(np.float64)
    return obs[:128:4]


def kinds_of(states, kin):
    return artifact_kinds(states, kin.link_positions(states[:, :7]), kin.lower, kin.upper)


def test_the_demonstrators_move_has_no_artifact(demo_plan, kin):
    assert not any(v.any() for v in kinds_of(demo_plan, kin).values())


def test_each_kind_flags_its_own_fault_at_the_right_transition(demo_plan, kin):
    k = 10
    beyond = demo_plan.copy()
    beyond[k, 1] = kin.upper[1] + 0.3
    teleport = demo_plan.copy()
    free = [b for b in range(4) if demo_plan[k:k + 2, block_slice(b, "attached")].max() < 0.5][0]
    teleport[k + 1:, block_slice(free, "pos")] += (0.2, 0.0, 0.0)
    overlap = demo_plan.copy()
    overlap[k, block_slice(1, "pos")] = overlap[k, block_slice(2, "pos")]
    reach = demo_plan.copy()
    held = [b for b in range(4) if demo_plan[:, block_slice(b, "attached")].max() > 0.5][0]
    knot = int(np.flatnonzero(demo_plan[:, block_slice(held, "attached")][:, 0] > 0.5)[0])
    k_reach = knot + 2
    reach[k_reach, block_slice(held, "pos")] += (0.0, 0.3, 0.0)     # held, but 30 cm from the hand
    table = demo_plan.copy()
    table[k, :7] = (0.0, 2.0, 0.0, -0.6, 0.0, 0.0, 0.0)     # the forearm 0.2 m into the table
    for states, kind, at in ((beyond, "joint_limit", k), (teleport, "block_drift", k), (overlap, "block_overlap", k),
                             (table, "arm_collision", k), (reach, "grasp_reach", k_reach)):
        flags = kinds_of(states, kin)
        assert flags[kind].any(), kind
        first = int(np.flatnonzero(flags[kind])[0])
        assert first in (at - 1, at), (kind, first)
    assert set(KINDS) == set(kinds_of(demo_plan, kin))
