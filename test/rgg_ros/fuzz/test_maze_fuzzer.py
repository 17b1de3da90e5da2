"""`rgg bench fuzz` in small: every case answered, no crash, no silent wrong plan, bounded memory."""
import numpy as np

from rgg_ros.fuzz.maze_fuzzer import FuzzConfig, format_report, parameter_msg, plan_message
from rgg_ros.fuzz.run import run_fuzz
from rgg_ros.fuzz.cases import make_cases
from rgg_ros.harness.proc_status import rss_mb
from sim_bridge.nodes import conversions as cv
from sim_bridge.plan_follower import InvalidPlan, PlanLimits

FUZZ_DOMAIN = 164
SMALL_CASES = 40


def test_cases_are_seeded_and_cover_every_kind_ending_with_the_lifecycle():
    cases = make_cases("maze2d-umaze", 400, seed=3)
    assert [c.what for c in cases] == [c.what for c in make_cases("maze2d-umaze", 400, seed=3)]
    assert {c.kind for c in cases} == {"goal_pose", "odom", "observation", "get_plan", "burst", "parameter",
                                       "lifecycle", "plan_trajectory", "plan"}
    kinds = [c.kind for c in cases]
    assert kinds[kinds.index("lifecycle"):] == ["lifecycle"] * kinds.count("lifecycle")
    assert cases[-6].what == "active: shutdown (7)" and all(c.data["state"] == "finalized" for c in cases[-5:])
    assert {c.kind for c in make_cases("maze2d-umaze", 100, seed=0, simulator=False)}.isdisjoint({"plan", "plan_trajectory"})


def test_a_large_fuzz_has_every_case_it_asks_for_though_the_lifecycle_cases_run_out():
    from rgg_ros.fuzz.cases import CaseMaker

    cases = make_cases("maze2d-umaze", 1000, seed=1)     # a quarter would be lifecycle cases: more than there are
    assert len(cases) == 1000 and sum(c.kind == "lifecycle" for c in cases) == CaseMaker.lifecycle_capacity() < 250


def test_every_refusable_plan_message_is_refused_by_the_simulators_checks():
    limits = PlanLimits.for_episode("map", 300, 0.01)
    for case in make_cases("maze2d-umaze", 400, seed=0):
        if case.kind in ("plan", "plan_trajectory"):
            msg = plan_message(case.kind, case.data["defect"], 10**18)
            convert = cv.timed_plan if case.kind == "plan" else cv.timed_trajectory
            try:
                convert(msg, limits)
                refused = False
            except InvalidPlan:
                refused = True
            assert refused == case.should_refuse, case.what


def test_parameter_messages_and_memory_readings():
    assert parameter_msg("x", None, "not_set").value.type == 0
    assert parameter_msg("x", b"\x01", "byte_array").value.byte_array_value == [b"\x01"]
    import os

    assert rss_mb(os.getpid()) > 1 and rss_mb(2**22 + 12345) is None


def test_a_small_fuzz_finds_no_crash_no_silent_wrong_plan_and_answers_everything(tiny_bundle, tmp_path):
    cfg = FuzzConfig(bundle=str(tiny_bundle), env="maze2d-umaze", sampler="ddim", n_steps=2, cases=SMALL_CASES,
                     seed=1, domain_id=FUZZ_DOMAIN, out_dir=tmp_path, max_seconds=120)
    report = run_fuzz(cfg, say=lambda text: None)
    text = format_report(report)
    total = report.total()
    assert total.cases == SMALL_CASES and total.skipped == 0, text
    assert report.ok, text
    assert total.answered == SMALL_CASES and total.refused > SMALL_CASES // 2, text
    assert len(report.rss_mb) >= 2 and np.all([len(s) == 3 for _, s in report.rss_mb]), text
    assert (tmp_path / "fuzz.json").exists()
