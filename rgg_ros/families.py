"""The task families' table: for each family, the part every edge of the project takes from it,
named as ``module:attribute`` and loaded only when asked for (as Nav2's planner server loads a
``plugin:`` row by name). A new family is one row here, its domain and its parts; an edge that
asks a family for a part it lacks, or a family not in the table, is told so by name.

Which family an env name belongs to is ``rgg_ros.tasks.families.family_of``; the simulator side
keeps its own bridges, keyed by the same family names.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, fields

from rgg_ros.tasks.families import LOCOMOTION, MAZE2D, PENDULUM, STACKING, family_of


@dataclass(frozen=True)
class FamilyParts:
    domain: str               # the planning domain class, built with the env name
    messages: str | None      # closed-loop message builders (a JointTrajectory per plan); None: nav Paths
    recorded_topics: str      # the topics ``rgg demo`` records
    demo: str                 # ``run(args, domain) -> int`` of ``rgg demo``
    plan_bench: str           # ``run(args, bundle) -> int`` of ``rgg bench plan``
    dataset: str              # ``run(args) -> int`` of ``rgg data <env>``
    fuzz_cases: str           # ``cases(env, count, seed, simulator) -> list[Case]`` of ``rgg bench fuzz``
    fuzz_kit: str | None      # what the closed-loop fuzzer's cases and plans of the family are; None: not fuzzed so


FAMILIES: dict[str, FamilyParts] = {
    MAZE2D: FamilyParts(
        domain="rgg_ros.domains.maze2d:Maze2DDomain",
        messages=None,
        recorded_topics="rgg_ros.interface.topics:RECORDED_TOPICS",
        demo="rgg_ros.cli.maze_demo:run_maze_demo",
        plan_bench="rgg_ros.cli.bench_cmd:run_maze_plan",
        dataset="rgg_ros.cli.data_cmd:run_maze",
        fuzz_cases="rgg_ros.fuzz.cases:maze_cases",
        fuzz_kit=None),
    LOCOMOTION: FamilyParts(
        domain="rgg_ros.domains.locomotion:LocomotionDomain",
        messages="rgg_ros.nodes.closed_loop_outputs:ClosedLoopMessages",
        recorded_topics="rgg_ros.harness.closed_loop:CLOSED_LOOP_RECORDED_TOPICS",
        demo="rgg_ros.cli.locomotion_demo:run_locomotion_demo",
        plan_bench="rgg_ros.cli.bench_cmd:run_control_step",
        dataset="rgg_ros.cli.data_cmd:run_locomotion",
        fuzz_cases="rgg_ros.fuzz.cases:closed_loop_cases",
        fuzz_kit="rgg_ros.fuzz.closed_loop_kits:LocomotionKit"),
    STACKING: FamilyParts(
        domain="rgg_ros.domains.stacking:StackingDomain",
        messages="rgg_ros.nodes.closed_loop_outputs:StackingMessages",
        recorded_topics="rgg_ros.interface.topics:STACKING_RECORDED_TOPICS",
        demo="rgg_ros.cli.stacking_demo:run_stacking_demo",
        plan_bench="rgg_ros.cli.bench_cmd:run_stacking_plan",
        dataset="rgg_ros.cli.data_cmd:run_stacking",
        fuzz_cases="rgg_ros.fuzz.cases:closed_loop_cases",
        fuzz_kit="rgg_ros.fuzz.closed_loop_kits:StackingKit"),
    # the inverted pendulum runs locomotion's closed loop: its demo, control-step bench and bridge
    PENDULUM: FamilyParts(
        domain="rgg_ros.domains.pendulum:PendulumDomain",
        messages="rgg_ros.nodes.closed_loop_outputs:PendulumMessages",
        recorded_topics="rgg_ros.harness.closed_loop:CLOSED_LOOP_RECORDED_TOPICS",
        demo="rgg_ros.cli.locomotion_demo:run_locomotion_demo",
        plan_bench="rgg_ros.cli.bench_cmd:run_control_step",
        dataset="rgg_ros.cli.data_cmd:run_pendulum",
        fuzz_cases="rgg_ros.fuzz.cases:closed_loop_cases",
        fuzz_kit=None),
}
PARTS = tuple(f.name for f in fields(FamilyParts))


def family_parts(family: str) -> FamilyParts:
    """The row of ``family``; ValueError naming the families for one not in the table."""
    if family not in FAMILIES:
        raise ValueError(f"no task family {family!r}; known families: {', '.join(FAMILIES)}")
    return FAMILIES[family]


def family_part(family: str, part: str):
    """The object ``part`` of ``family`` names, imported now; ValueError for an unknown family or
    part, or a part the family does not have."""
    if part not in PARTS:
        raise ValueError(f"no family part {part!r}; expected one of {', '.join(PARTS)}")
    where = getattr(family_parts(family), part)
    if where is None:
        raise ValueError(f"the {family} family has no {part}")
    module, _, attribute = where.partition(":")
    return getattr(importlib.import_module(module), attribute)


def env_part(env: str, part: str):
    """``family_part`` of the family ``env`` belongs to."""
    return family_part(family_of(env), part)
