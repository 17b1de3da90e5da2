import re

import pytest

from rgg_ros.nodes.planner_parameters import BY_NAME, PARAMETERS, planner_config, refusal, runtime_settings


@pytest.mark.parametrize("name, value, message", [
    ("method", "rrt", "method must be one of diffuser, rgg, rgg\\+"),
    ("attribution", "lime", "attribution must be one of"),
    ("sampler", "euler", "sampler must be one of ddpm, ddim"),
    ("alpha", -0.1, "alpha must be a finite number >= 0"),
    ("lambda", float("inf"), "lambda must be a finite number >= 0"),
    ("gap_threshold", -1.0, "gap_threshold must be a finite number >= 0"),
    ("n_samples", 65, "n_samples must be in \\[0, 64\\]"),
    ("seed", -1, "seed must be in"),
    ("frame_id", " ", "frame_id must be a non-empty string"),
    ("bundle", "", "bundle must be a non-empty string"),
])
def test_bad_values_are_refused_with_the_reason(name, value, message):
    reason = refusal(name, value, configured=False)
    assert reason is not None and re.search(message, reason)


def test_configure_time_parameters_are_refused_while_configured_and_per_plan_ones_are_not():
    assert "deactivate and clean up" in refusal("method", "rgg", configured=True)
    assert refusal("method", "rgg", configured=False) is None
    assert refusal("gap_threshold", 2.0, configured=True) is None
    assert refusal("use_sim_time", True, configured=True) is None   # rclpy's own


def test_defaults_pass_their_own_checks_and_build_typed_settings():
    defaults = {p.name: p.default for p in PARAMETERS}
    assert all(refusal(name, value, configured=False) is None for name, value in defaults.items())
    cfg = planner_config(defaults)
    assert cfg.guidance.lambda_ == BY_NAME["lambda"].default and cfg.guidance.attribution == "gradcam"
    assert cfg == type(cfg)()   # the node's defaults are PlannerConfig's
    assert runtime_settings(defaults).frame_id == "map"
