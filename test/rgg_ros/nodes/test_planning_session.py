import time

import numpy as np
import pytest

from rgg_ros.planner_factory import make_planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig
from rgg_ros.interface.topics import PlanKeys
from rgg_ros.nodes.latest_state import LatestState, StampedState
from rgg_ros.nodes.planning_session import PlanningSession, PlanRequest, RuntimeSettings

START, GOAL = np.array([-1.0, -1.0, 0.0, 0.0]), np.array([1.0, 1.0])


def session(bundle, method="diffuser"):
    planner = make_planner(bundle, PlannerConfig(method=method, sampler=SamplerConfig("ddim", 2)))
    return PlanningSession(planner, "tiny", fresh_state_timeout_s=0.05)


def request(**kw):
    base = dict(source="get_plan", goal=GOAL, goal_frame="map", goal_stamp_ns=0, received_s=time.perf_counter(),
                start=START, start_frame="map", start_stamp_ns=5, plan_id=1)
    return PlanRequest(**(base | kw))


@pytest.fixture(scope="module")
def diffuser(tiny_bundle):
    return session(tiny_bundle)


def test_a_valid_request_is_planned_and_judged_ok_without_a_gap(diffuser):
    outcome = diffuser.solve(request(), RuntimeSettings())
    assert outcome.ok and outcome.stamp_ns == 5 and outcome.request_ms > 0
    np.testing.assert_allclose(outcome.plan.states[0], START, atol=1e-5)
    a = diffuser.assess(outcome)
    assert a.level == "OK" and "unavailable (method diffuser)" in a.message
    assert a.values[PlanKeys.PREDICTED_GAP] == a.values[PlanKeys.ARTIFACT_FLAG] == "unavailable (method diffuser)"
    assert float(a.values[PlanKeys.LATENCY_MS]) > 0 and a.values[PlanKeys.METHOD] == "diffuser"


@pytest.mark.parametrize("kw, reason", [
    ({"goal_frame": "odom"}, "goal is in frame 'odom', the planner plans in 'map'"),
    ({"start_frame": ""}, "start is in frame ''"),
    ({"goal": np.array([np.nan, 1.0])}, "goal contains NaN"),
    ({"start": np.array([9.0, 0.0, 0.0, 0.0])}, "outside the map"),
    ({"goal": np.array([0.0, 0.0])}, "inside a wall"),
])
def test_bad_input_ends_as_an_error_outcome_judged_error(diffuser, kw, reason):
    outcome = diffuser.solve(request(**kw), RuntimeSettings())
    assert not outcome.ok and reason in outcome.error
    a = diffuser.assess(outcome)
    assert a.level == "ERROR" and reason in a.values[PlanKeys.REASON]


def test_a_goal_without_start_plans_from_the_newest_state_or_says_there_is_none(diffuser):
    states = LatestState()
    no_state = diffuser.solve(request(start=None, start_frame="", start_stamp_ns=0), RuntimeSettings(), states)
    assert "no start state" in no_state.error
    states.update(StampedState(START, "map", 42, "odom"))
    outcome = diffuser.solve(request(start=None, goal_stamp_ns=42), RuntimeSettings(), states)
    assert outcome.ok and outcome.stamp_ns == 42 and outcome.request.start_frame == "map"


def test_a_gap_above_the_threshold_is_flagged_warn(tiny_bundle_with_gap):
    rgg = session(tiny_bundle_with_gap, "rgg")
    outcome = rgg.solve(request(), RuntimeSettings(n_samples=2, gap_threshold=1e-9))
    a = rgg.assess(outcome)
    assert a.level == "WARN" and a.values[PlanKeys.ARTIFACT_FLAG] == "true"
    assert float(a.values[PlanKeys.PREDICTED_GAP]) == pytest.approx(outcome.plan.predicted_gap, abs=1e-4)
    outcome = rgg.solve(request(), RuntimeSettings(n_samples=2, gap_threshold=1e9))
    assert rgg.assess(outcome).level == "OK" and rgg.assess(outcome).values[PlanKeys.ARTIFACT_FLAG] == "false"


def test_threshold_zero_uses_the_gap_bundles_calibrated_b(tiny_bundle_with_gap):
    rgg = session(tiny_bundle_with_gap, "rgg")
    rgg.planner.gap_predictor.calibrated_threshold = 1e9
    outcome = rgg.solve(request(), RuntimeSettings(n_samples=2, gap_threshold=0.0))
    assert rgg.gap_threshold(RuntimeSettings(gap_threshold=0.0)) == 1e9
    assert rgg.assess(outcome).values[PlanKeys.GAP_THRESHOLD] == 1e9
    assert rgg.gap_threshold(RuntimeSettings(gap_threshold=2.0)) == 2.0  # an explicit b wins


@pytest.mark.parametrize("method", ["gap-rank", "batch-gap"])
def test_ranking_sessions_plan_with_eight_candidates_by_default(tiny_bundle_with_gap, method):
    s = session(tiny_bundle_with_gap, method)
    outcome = s.solve(request(), RuntimeSettings())
    assert outcome.ok and outcome.plan.method == method
    assert outcome.plan.timings["n_samples"] == 8 and outcome.plan.predicted_gap is not None
    assert s.assess(outcome).values[PlanKeys.METHOD] == method


def test_a_plan_with_nan_is_never_served(diffuser, monkeypatch):
    from rgg_ros.interface.topics import PlanResultCode

    real = diffuser.planner.plan

    def nan_plan(*a, **kw):
        plan = real(*a, **kw)
        plan.waypoints[3, 0] = np.nan
        return plan
    monkeypatch.setattr(diffuser.planner, "plan", nan_plan)
    outcome = diffuser.solve(request(), RuntimeSettings())
    assert not outcome.ok and outcome.code == PlanResultCode.NO_VALID_PATH and "NaN" in outcome.error


def test_a_start_state_older_than_max_state_age_is_refused_or_warned(diffuser):
    from rgg_ros.interface.topics import PlanResultCode

    states = LatestState()
    states.update(StampedState(START, "map", 1_000_000_000, "odom"))
    goal = request(start=None, goal_stamp_ns=0)
    stale = diffuser.solve(goal, RuntimeSettings(max_state_age_s=1.0), states, now_ns=5_000_000_000)
    assert not stale.ok and stale.code == PlanResultCode.STALE_START and "4.000 s old" in stale.error
    warned = diffuser.solve(goal, RuntimeSettings(max_state_age_s=1.0, on_stale_start="warn"), states,
                            now_ns=5_000_000_000)
    assert warned.ok and diffuser.assess(warned).level == "WARN"
    fresh = diffuser.solve(goal, RuntimeSettings(max_state_age_s=10.0), states, now_ns=5_000_000_000)
    assert fresh.ok and diffuser.assess(fresh).level == "OK"


def test_an_unbounded_frame_id_is_clipped_in_the_reason(diffuser):
    outcome = diffuser.solve(request(goal_frame="x" * 100_000), RuntimeSettings())
    assert not outcome.ok and len(outcome.error) < 400 and "100002 chars" in outcome.error


def test_clipped_actions_are_counted_and_said_in_a_warn(diffuser, monkeypatch):
    from dataclasses import replace

    outcome = diffuser.solve(request(), RuntimeSettings())
    assert diffuser.assess(outcome).values[PlanKeys.CLIPPED_ACTIONS] == 0
    clipped = replace(outcome, plan=replace(outcome.plan, clipped_actions=3, action_excess=0.27))
    a = diffuser.assess(clipped)
    assert a.level == "WARN" and a.values[PlanKeys.CLIPPED_ACTIONS] == 3
    assert "3 planned action values outside the action bounds clipped to them (by up to 0.27)" in a.message


def test_the_settings_tolerance_moves_a_goal_in_a_wall_for_requests_without_their_own(diffuser):
    """goal_pose and the Nav2 actions carry no tolerance: the node's parameter (settings) applies.
    U-Maze's wall cell (2, 2) spans [-0.5, 0.5]^2; (0.3, 0) is 0.2 m from the free face x = 0.5."""
    in_wall = request(source="goal_pose", goal=np.array([0.3, 0.0]))
    refused = diffuser.solve(in_wall, RuntimeSettings())
    assert refused.error.endswith("the nearest free goal is 0.2 m away, beyond tolerance 0")
    moved = diffuser.solve(in_wall, RuntimeSettings(tolerance=0.25))
    assert moved.ok and moved.goal_moved_m == pytest.approx(0.2, abs=1e-5)
    np.testing.assert_allclose(moved.plan.states[-1, :2], [0.5, 0.0], atol=1e-5)
    a = diffuser.assess(moved)
    assert a.values[PlanKeys.REQUESTED_GOAL] == "[0.3000, 0.0000]" and a.values[PlanKeys.GOAL] == "[0.5000, 0.0000]"
    own = diffuser.solve(request(goal=np.array([0.3, 0.0]), tolerance=0.1), RuntimeSettings(tolerance=0.25))
    assert not own.ok and "beyond tolerance 0.1" in own.error


def test_closed_loop_states_without_a_step_draw_fresh_noise_by_their_stamp(diffuser, tiny_hopper_bundle,
                                                                           in_hopper_data_dir):
    hopper = PlanningSession(make_planner(tiny_hopper_bundle, PlannerConfig(method="diffuser")), "tiny")
    settings = RuntimeSettings(seed=3)
    state = dict(source="observation", goal=None, start=np.zeros(11))
    by_step = hopper.plan_seed(request(**state, step=7, start_stamp_ns=10**9), settings)
    assert by_step == 3 * 1_000_003 + 7                          # rgg eval's seed of step 7
    a, b = (hopper.plan_seed(request(**state, start_stamp_ns=s), settings) for s in (10**9, 10**9 + 8_000_000))
    assert a != b and a == hopper.plan_seed(request(**state, start_stamp_ns=10**9), settings)
    assert diffuser.plan_seed(request(start_stamp_ns=10**9), settings) == 3   # a goal: the node's seed
