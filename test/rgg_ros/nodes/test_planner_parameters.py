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
    ("inference", "jit", "inference must be one of auto, fast, eager"),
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


@pytest.mark.parametrize("name, value, message", [
    ("n_samples", "eight", "n_samples must be of type integer, got string 'eight'"),
    ("n_samples", 2.0, "n_samples must be of type integer, got double 2.0"),
    ("seed", True, "seed must be of type integer, got bool True"),
    ("alpha", "1", "alpha must be of type double, got string"),
    ("alpha", False, "alpha must be of type double, got bool"),
    ("frame_id", 7, "frame_id must be of type string, got integer 7"),
    ("autostart", 1, "autostart must be of type bool, got integer 1"),
    ("bundle", None, "bundle must be of type string, got not set"),
    ("method", [1, 2], "method must be of type string, got list"),
])
def test_a_value_of_another_type_is_refused_naming_both_types(name, value, message):
    assert message in refusal(name, value, configured=False)


def test_an_integer_for_a_double_is_accepted_as_that_double():
    from rgg_ros.nodes.planner_parameters import coerce

    assert refusal("alpha", 1, configured=False) is None and refusal("gap_threshold", 2, configured=True) is None
    assert coerce("alpha", 1) == 1.0 and isinstance(coerce("alpha", 1), float)
    assert coerce("n_samples", 3) == 3 and isinstance(coerce("n_samples", 3), int)
    assert coerce("autostart", True) is True
    assert "must be a finite number >= 0, got -1.0" in refusal("alpha", -1, configured=False)


def test_locked_configure_time_parameters_are_refused_in_every_state():
    assert "locked" in refusal("bundle", "/tmp/elsewhere", configured=False, locked=True)
    assert "locked" in refusal("method", "rgg", configured=True, locked=True)
    assert refusal("gap_threshold", 1.0, configured=True, locked=True) is None   # per-plan: still settable


def test_a_transition_the_state_lacks_is_refused_naming_the_available_ones():
    from rgg_ros.nodes.lifecycle_guard import transition_refusal

    available = [(4, "deactivate"), (7, "shutdown")]
    assert transition_refusal(4, "", "active", available) is None
    assert transition_refusal(0, "shutdown", "active", available) is None   # a label wins, as in rclpy
    assert "id 3 is not available in state active (available: deactivate (4), shutdown (7))" in \
        transition_refusal(3, "", "active", available)
    assert "'fly' is not available" in transition_refusal(4, "fly", "active", available)
    assert "available: none" in transition_refusal(1, "", "finalized", [])
    assert len(transition_refusal(1, "x" * 10_000, "active", available)) < 500


def test_a_given_method_takes_its_own_domain_defaults_and_other_given_values_stay(tiny_hopper_bundle):
    from rgg_ros.nodes.planner_parameters import bundle_planner_defaults

    values = {p.name: p.default for p in PARAMETERS} | {"method": "rgg+", "n_samples": 4}
    config = planner_config(values, bundle_planner_defaults(tiny_hopper_bundle, "rgg+"), given={"method", "n_samples"})
    g = config.guidance
    assert config.method == "rgg+" and config.selection.n_samples == 4
    # RGG's hopper-medium row, with the official code's first-order TV gradient
    assert (g.attribution, g.tv_mode, g.beta, g.lambda_) == ("saliency", "first_order", 1.0, 0.1)
    plain = planner_config(values, bundle_planner_defaults(tiny_hopper_bundle), given=set())
    assert plain.method == "diffuser" and plain.selection.n_samples == 8
    exact = planner_config(values | {"tv_mode": "exact"}, bundle_planner_defaults(tiny_hopper_bundle, "rgg+"),
                           given={"method", "tv_mode"})
    assert (exact.guidance.attribution, exact.guidance.tv_mode) == ("saliency", "exact")


def test_a_finite_difference_tv_with_another_map_is_refused_by_name():
    values = {p.name: p.default for p in PARAMETERS} | {"method": "rgg+", "tv_mode": "finite_difference"}
    assert refusal("tv_mode", "second_order", configured=False) is not None
    with pytest.raises(ValueError, match="needs attribution 'saliency'"):
        planner_config(values, given={"method", "tv_mode"})      # Maze2D's default map is Grad-CAM


def test_guide_steps_take_the_domains_default_unless_given():
    from rgg_ros.domains.locomotion import LocomotionDomain

    values = {p.name: p.default for p in PARAMETERS}
    hopper = LocomotionDomain("hopper-medium").planner_defaults()
    assert planner_config(values, hopper, given=set()).guidance.n_guide_steps == 1
    reference = planner_config(values | {"n_guide_steps": 2, "alpha": 0.1}, hopper, given={"n_guide_steps", "alpha"})
    assert (reference.guidance.n_guide_steps, reference.guidance.alpha) == (2, 0.1)
    assert "n_guide_steps" in refusal("n_guide_steps", 0, configured=False)
