"""`rgg bench soak`: a planner_node in its own process over DDS serves small soaks of valid
requests (Maze2D GetPlan and goal_pose, Hopper labelled states), and a soak whose planner refuses a
request and then dies is reported as failed."""
import os
import re
import signal

import numpy as np
import pytest

from rgg_ros.harness import soak
from rgg_ros.harness.soak import SoakConfig, run_soak
from rgg_ros.harness.soak_client import SoakRequest
from rgg_ros.harness.soak_report import SoakReport, format_soak_report

MAZE_DOMAIN, HOPPER_DOMAIN, FAILING_DOMAIN = 225, 226, 227
PLANS, WARMUP, RSS_EVERY = 30, 5, 10
MAZE_PARAMS = {"method": "diffuser", "sampler": "ddim", "n_steps": 2}


def _check_figures(report, text, plans=PLANS):
    assert report.ok and text.endswith("PASS"), text
    assert report.sent == report.answered == plans and report.failed == 0 and report.crash is None, text
    # RSS at the warm-up's end, every RSS_EVERY plans after it, and at the end
    assert [done for done, _ in report.rss_mb] == [5, 15, 25, 30][:len(report.rss_mb)] and len(report.rss_mb) >= 3, text
    assert len(report.round_trip_ms) == len(report.planner_ms) == plans - WARMUP, text
    assert all(r > 0 for r in report.round_trip_ms), text
    assert re.search(r"sent -> result received: p50 [\d.]+, p99 [\d.]+ ms", text), text
    assert re.search(r"growth [+-][\d.]+ MB \(bound 50 MB\): PASS", text), text


@pytest.mark.parametrize("request_kind", ["get_plan", "goal_pose"])
def test_a_small_maze_soak_answers_every_plan_once_and_reports_memory_and_latency(tiny_bundle, tmp_path, request_kind):
    cfg = SoakConfig(env="maze2d-umaze", node_params={"bundle": str(tiny_bundle), **MAZE_PARAMS}, plans=PLANS,
                     warmup=WARMUP, rss_every=RSS_EVERY, request_kind=request_kind, domain_id=MAZE_DOMAIN,
                     out_dir=str(tmp_path), progress=False)
    report = run_soak(cfg, say=lambda text: None)
    _check_figures(report, format_soak_report(report))


def test_a_small_hopper_soak_plans_every_labelled_state_within_the_action_bounds(
        tiny_hopper_bundle, in_hopper_data_dir, tmp_path):
    cfg = SoakConfig(env="hopper-medium", node_params={"bundle": str(tiny_hopper_bundle)}, plans=PLANS,
                     warmup=WARMUP, rss_every=RSS_EVERY, domain_id=HOPPER_DOMAIN, out_dir=str(tmp_path),
                     progress=False)
    report = run_soak(cfg, say=lambda text: None)
    assert report.request_kind == "observation"
    _check_figures(report, format_soak_report(report))


def test_a_refused_request_and_a_planner_that_dies_mid_soak_fail_the_soak(tiny_bundle, tmp_path, monkeypatch):
    valid = soak.soak_requests

    def with_one_off_the_map(env, n, seed):
        requests = valid(env, n, seed)
        requests[2] = SoakRequest(requests[2].start, np.array([50.0, 50.0]))   # far outside the U-maze
        return requests
    monkeypatch.setattr(soak, "soak_requests", with_one_off_the_map)

    def kill_at_the_second_sample(text):
        if m := re.search(r"pid (\d+)", text):
            kill_at_the_second_sample.pid = int(m.group(1))
        if text.startswith(f"RSS after {WARMUP + RSS_EVERY} plans"):
            os.kill(kill_at_the_second_sample.pid, signal.SIGKILL)

    cfg = SoakConfig(env="maze2d-umaze", node_params={"bundle": str(tiny_bundle), **MAZE_PARAMS}, plans=PLANS,
                     warmup=WARMUP, rss_every=RSS_EVERY, domain_id=FAILING_DOMAIN, out_dir=str(tmp_path),
                     progress=False)
    report = run_soak(cfg, say=kill_at_the_second_sample)
    text = format_soak_report(report)
    assert not report.ok and text.endswith("FAIL"), text
    assert report.refused == 1 and "request 2: GOAL_OUTSIDE_MAP" in text, text
    assert report.crash and "-9" in report.crash, text
    # the request in flight when it died is unanswered or never sent; none after it is sent
    assert WARMUP + RSS_EVERY <= report.sent <= WARMUP + RSS_EVERY + 1 and report.answered < PLANS, text
    assert report.failed >= 1 + PLANS - report.sent, text


def test_memory_growth_past_the_bound_fails_a_soak_with_every_plan_answered():
    report = SoakReport(plans=10, request_kind="get_plan", sent=10, answered=10, warmup=2,
                        rss_mb=[(2, 300.0), (10, 351.0)])
    text = format_soak_report(report)
    assert report.rss_growth_mb == pytest.approx(51.0) and not report.rss_ok and not report.ok
    assert "growth +51.0 MB (bound 50 MB): FAIL" in text and text.endswith("FAIL")
    report.rss_mb[-1] = (10, 349.0)
    assert report.ok and format_soak_report(report).endswith("PASS")


def test_a_soak_needs_a_warmup_shorter_than_itself():
    with pytest.raises(ValueError, match="warm-up"):
        SoakConfig(env="maze2d-umaze", node_params={}, plans=10, warmup=10)
