"""The family table: every part of every family loads by name; an edge asking for a part a family
lacks, or for a family not in the table, is told so by name instead of taking another's."""
import pytest

from rgg_ros.domains import domain_for
from rgg_ros.families import FAMILIES, PARTS, env_part, family_part
from rgg_ros.tasks.families import FAMILY_NAMES, LOCOMOTION, MAZE2D, STACKING, family_of, known_env


def test_every_part_of_every_family_names_an_object_that_loads():
    assert set(FAMILIES) == set(FAMILY_NAMES)
    for family, row in FAMILIES.items():
        for part in PARTS:
            if getattr(row, part) is None:
                continue
            assert family_part(family, part) is not None, (family, part)


@pytest.mark.parametrize("env, family", [("maze2d-large", MAZE2D), ("hopper-medium-replay", LOCOMOTION),
                                         ("halfcheetah-medium-expert", LOCOMOTION), ("kuka-stacking", STACKING),
                                         ("kuka-stacking-conditional", STACKING)])
def test_an_env_name_belongs_to_one_family_and_its_domain_says_so(env, family):
    assert family_of(env) == family and known_env(env)
    assert domain_for(env).family == family
    assert env_part(env, "domain") is type(domain_for(env))


@pytest.mark.parametrize("env, said", [
    ("maze2d-huge", "unknown maze 'maze2d-huge'; known: maze2d-umaze"),
    ("hopper-expert", "unknown locomotion dataset 'hopper-expert'; known: hopper-medium|medium-replay|medium-expert"),
    ("ant-medium", "expected a Maze2D map .*locomotion <robot>-<dataset>.*block stacking"),
    ("kuka", "expected a Maze2D map"), ("", "unknown env ''")])
def test_an_unknown_env_is_refused_with_the_forms_it_could_take(env, said):
    assert not known_env(env)
    with pytest.raises(ValueError, match=said):
        domain_for(env)


def test_a_part_a_family_lacks_or_a_family_not_in_the_table_is_named():
    with pytest.raises(ValueError, match="the maze2d family has no messages"):
        family_part(MAZE2D, "messages")
    with pytest.raises(ValueError, match="no task family 'arm'; known families: maze2d, locomotion, stacking"):
        family_part("arm", "domain")
    with pytest.raises(ValueError, match="no family part 'robot'"):
        family_part(MAZE2D, "robot")


def test_the_closed_loop_edges_refuse_a_family_they_do_not_know_rather_than_treat_it_as_locomotion():
    from rgg_ros.fuzz.cases import closed_loop_family
    from rgg_ros.nodes.closed_loop_outputs import ClosedLoopMessages, StackingMessages, closed_loop_messages

    maze = domain_for("maze2d-umaze")
    with pytest.raises(ValueError, match="the maze2d family has no messages"):
        closed_loop_messages(maze)
    with pytest.raises(ValueError, match="no cases for the maze2d family"):
        closed_loop_family(maze)
    assert type(closed_loop_messages(domain_for("hopper-medium"))) is ClosedLoopMessages
    assert type(closed_loop_messages(domain_for("kuka-stacking"))) is StackingMessages


TOY_FAMILY = '''
"""A fourth task family, as a user would add one: its domain, message builders and fuzz cases."""
import numpy as np

from rgg_ros.domains.base import Domain
from rgg_ros.fuzz.cases import Case


class ToyArmDomain(Domain):
    family = "toy-arm"
    closed_loop = True

    def __init__(self, env):
        self.env = env

    def check_start(self, start):
        return np.asarray(start, dtype=np.float64)

    def condition_knots(self, knots):
        return {"start": 0}

    def read_dataset(self, path):
        raise FileNotFoundError(path)

    def infeasible_transitions(self, states):
        return np.zeros(len(states) - 1, dtype=bool)

    def execution(self, states, stride, actions=None):
        raise NotImplementedError

    def episode_tasks(self, seed, episodes, multi_task):
        return []

    def open_simulator(self, multi_task):
        raise NotImplementedError

    def normalized_score(self, episode_return):
        return float(episode_return)


class ToyArmMessages:
    takes_goal = False

    def __init__(self, domain):
        self.env = domain.env


def toy_arm_cases(env, count, seed, simulator=True):
    return [Case(i, "state", f"toy state {i}", should_refuse=False) for i in range(count)]
'''


def test_a_new_family_is_its_own_module_plus_its_rows_and_every_edge_finds_its_parts(tmp_path, monkeypatch):
    """What adding a task family costs: its own module and one row in each table; the domain
    registry, the node's message path and the fuzz case maker then take its parts, unchanged."""
    from rgg_ros import families
    from rgg_ros.fuzz.cases import make_cases
    from rgg_ros.nodes.closed_loop_outputs import closed_loop_messages
    from rgg_ros.tasks import families as task_families

    (tmp_path / "toy_arm_family.py").write_text(TOY_FAMILY)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(task_families.ACCEPTS, "toy-arm", lambda env: env.startswith("toy-arm-"))
    monkeypatch.setitem(families.FAMILIES, "toy-arm", families.FamilyParts(
        domain="toy_arm_family:ToyArmDomain", messages="toy_arm_family:ToyArmMessages",
        recorded_topics="rgg_ros.interface.topics:RECORDED_TOPICS", demo="toy_arm_family:missing",
        plan_bench="toy_arm_family:missing", dataset="toy_arm_family:missing", fuzz_cases="toy_arm_family:toy_arm_cases",
        fuzz_kit=None))

    domain = domain_for("toy-arm-reach")
    assert type(domain).__name__ == "ToyArmDomain" and domain.env == "toy-arm-reach" and known_env("toy-arm-reach")
    assert type(closed_loop_messages(domain)).__name__ == "ToyArmMessages"
    cases = make_cases("toy-arm-reach", 3, seed=0)
    assert [c.what for c in cases] == ["toy state 0", "toy state 1", "toy state 2"]
    with pytest.raises(ValueError, match=", or an env of toy-arm"):
        family_of("toy-other")
