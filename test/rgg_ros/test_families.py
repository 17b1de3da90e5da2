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
