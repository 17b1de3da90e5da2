"""`rgg bench fuzz` for block stacking and locomotion: the cases, the checks they found missing,
and a few cases per domain over DDS against planner_node and a lockstep sim_bridge_node."""
import re

import numpy as np
import pytest

from rgg_ros.domains import PlanningInputError, domain_for
from rgg_ros.fuzz.maze_fuzzer import FuzzConfig, format_report
from rgg_ros.fuzz.run import run_fuzz
from rgg_ros.fuzz.cases import make_cases, reason_clue

STACKING_DOMAIN, CONDITIONAL_DOMAIN, HOPPER_DOMAIN = 161, 162, 163
SMALL_CASES = 20
SEED = 16            # its 20 cases hold every kind but the lifecycle's six at the end
KINDS = {"state", "valid_state", "goal", "burst", "get_plan", "goal_pose", "joint_trajectory", "lifecycle"}


@pytest.mark.parametrize("env", ["kuka-stacking", "kuka-stacking-conditional", "hopper-medium"])
def test_closed_loop_cases_are_seeded_end_with_the_lifecycle_and_bad_states_fail_the_domains_checks(env):
    cases = make_cases(env, 300, seed=3)
    assert [c.what for c in cases] == [c.what for c in make_cases(env, 300, seed=3)]
    kinds = [c.kind for c in cases]
    assert KINDS | {"label", "stamp", "parameter"} <= set(kinds)
    assert kinds[kinds.index("lifecycle"):] == ["lifecycle"] * kinds.count("lifecycle")
    assert {c.kind for c in make_cases(env, 100, seed=0, simulator=False)}.isdisjoint({"joint_trajectory"})
    assert KINDS <= {c.kind for c in make_cases(env, SMALL_CASES, seed=SEED)}
    domain = domain_for(env)
    names = tuple(domain.layout.observations)
    checked = 0
    for case in cases:
        if case.kind != "state" or tuple(case.data["names"] or names) != names:
            continue
        try:   # the domain itself refuses it, saying why ...
            domain.check_start(case.data["values"])
        except PlanningInputError as refused:
            clue = reason_clue(case.what.replace(" (no goal order)", ""))   # over ROS the order is missed first
            assert clue is None or re.search(clue, str(refused)), (case.what, str(refused))
            checked += 1
        else:  # ... or the value is one the planner's range check refuses (far outside the model's data)
            assert re.search(r"1e30|1e4|off the table|under the floor", case.what), case.what
    assert checked > 10


def test_a_state_whose_names_differ_is_refused_saying_how():
    from rgg_ros.nodes.planning_session import names_difference

    expected = ("a", "b", "c", "d")
    assert names_difference(("a", "b", "c"), expected) == "3 values named, 4 expected; missing d"
    assert names_difference(("d", "c", "b", "a"), expected) == \
        "the names are in another order (value 0 is 'd', expected 'a')"
    assert names_difference(("a", "b", "x", "d"), expected) == "missing c; unknown x"


def test_the_locomotion_bridge_refuses_a_plan_for_other_joints_sizes_or_times():
    from rgg_ros.interface.locomotion_messages import TrajectoryArrays
    from sim_bridge.nodes.locomotion_bridge import check_plan_layout
    from sim_bridge.plan_follower import InvalidPlan

    joints = ("thigh", "leg", "foot")

    def plan(names=joints, positions=([0.0] * 3, [0.0] * 3), times=(0, 8_000_000)):
        return TrajectoryArrays(tuple(names), 1, np.array(times, dtype=np.int64), [list(p) for p in positions],
                                [[0.0] * 3 for _ in positions], [[0.0] * 3 for _ in positions])

    check_plan_layout(plan(), joints, 10**10)
    for bad, why in ((plan(names=joints[::-1]), "joint_names"), (plan(positions=([0.0] * 3, [0.0] * 2)), "point 1"),
                     (plan(times=(5, 5)), "strictly increase"), (plan(times=(0, 10**11)), "spans")):
        with pytest.raises(InvalidPlan, match=why):
            check_plan_layout(bad, joints, 10**10)


def test_a_conditional_task_is_planned_with_the_unconditional_model_by_the_env_parameter(tiny_stacking_bundle):
    from rgg_ros.nodes.planner_parameters import BY_NAME, bundle_planner_defaults, refusal

    assert BY_NAME["env"].configure_time and BY_NAME["env"].default == ""
    assert refusal("env", "kuka-stacking-conditional", configured=True) is not None   # read at configure
    conditional = bundle_planner_defaults(tiny_stacking_bundle, None, "kuka-stacking-conditional")
    assert conditional == domain_for("kuka-stacking-conditional").planner_defaults()


def _with_cases(monkeypatch, env, extra):
    """The seeded small cases, then ``extra(maker)`` (cases of its own), then the lifecycle ones."""
    from rgg_ros.fuzz import run as fuzz_run
    from rgg_ros.fuzz.cases import ClosedLoopCaseMaker

    def cases(env_, count, seed, simulator=True):
        drawn = make_cases(env_, count, seed, simulator)
        first = next(i for i, c in enumerate(drawn) if c.kind == "lifecycle")
        maker = ClosedLoopCaseMaker(env, seed)
        maker._index = len(drawn)
        return drawn[:first] + extra(maker) + drawn[first:]
    monkeypatch.setattr(fuzz_run, "make_cases", cases)


def _small_fuzz(bundle, env, domain_id, out):
    cfg = FuzzConfig(bundle=str(bundle), env=env, sampler=None, n_steps=None, cases=SMALL_CASES, seed=SEED,
                     domain_id=domain_id, out_dir=out, max_seconds=120)
    report = run_fuzz(cfg, say=lambda text: None)
    text = format_report(report)
    total = report.total()
    assert total.skipped == 0 and total.answered == total.cases, text
    assert report.ok, text
    assert KINDS <= set(report.tallies), text
    assert len(report.rss_mb) >= 2 and all(len(s) == 2 for _, s in report.rss_mb), text
    assert (out / "fuzz.json").exists()
    return report, text


def test_a_small_stacking_fuzz_answers_everything_with_reasons_that_name_the_problem(
        tiny_stacking_bundle, tmp_path, monkeypatch):
    # a stamp past a header's int32 seconds: its plan could not carry it (it would wrap), so it is refused
    past_2038 = "valid state with a stamp in 2116 (past a header's int32 seconds)"
    _with_cases(monkeypatch, "kuka-stacking", lambda m: [m._state("stamp", past_2038, "refuse", m.valid()[0],
                                                                  stamp=2**62 + 1)])
    report, text = _small_fuzz(tiny_stacking_bundle, "kuka-stacking", STACKING_DOMAIN, tmp_path)
    assert "past what a header stamp holds" in report.reasons[past_2038], text
    assert report.tallies["valid_state"].refused == 0 and report.tallies["state"].refused == \
        report.tallies["state"].cases, text
    assert any("is planned from the states on 'observation'" in r for r in report.reasons.values()), text


def test_a_small_conditional_stacking_fuzz_plans_valid_goal_orders_and_refuses_bad_ones(
        tiny_stacking_bundle, tmp_path, monkeypatch):
    # the unconditional model, as shipped, planning the conditional task (planner_node's env parameter);
    # a state without its goal order is refused, not planned with none
    _with_cases(monkeypatch, "kuka-stacking-conditional",
                lambda m: [m._state("goal", "no goal order", "refuse", m.valid()[0], goal=None),
                           m._state("goal", "goal order valid", "plan", m.valid()[0], goal=[3, 1, 0, 2])])
    report, text = _small_fuzz(tiny_stacking_bundle, "kuka-stacking-conditional", CONDITIONAL_DOMAIN, tmp_path)
    assert report.tallies["valid_state"].refused == 0, text
    assert "need the goal order" in report.reasons["no goal order"], text
    goals = [r for w, r in report.reasons.items() if w.startswith(("goal order", "no goal order"))]
    assert goals and all("goal order" in r for r in goals), text


def test_a_small_hopper_fuzz_answers_everything(tiny_hopper_bundle, in_hopper_data_dir, tmp_path):
    report, text = _small_fuzz(tiny_hopper_bundle, "hopper-medium", HOPPER_DOMAIN, tmp_path)
    assert report.tallies["valid_state"].refused == 0 and report.tallies["joint_trajectory"].cases > 0, text
