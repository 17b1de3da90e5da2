"""trusted_bundles: a node started with a list of content hashes loads those bundles only."""
from rgg_ros.bundle import bundle_hash
from rgg_ros.nodes.planner_parameters import refusal

TRUSTED_DOMAIN = 188
FAST = {"sampler": "ddim", "n_steps": 2, "method": "diffuser"}


def test_a_malformed_list_is_refused_naming_the_entry():
    assert refusal("trusted_bundles", "abc", configured=False) == (
        "trusted_bundles entry 'abc' is not a sha256 content hash (64 hex digits: the content_sha256 in a "
        "bundle's config.json)")
    assert refusal("trusted_bundles", "", configured=False) is None


def test_only_a_listed_bundle_is_configured(tiny_bundle, monkeypatch):
    from rclpy.parameter import Parameter

    from rgg_ros.harness.ros_context import spinning_context
    from rgg_ros.nodes.planner_node import PlannerNode

    reported = []
    monkeypatch.setattr(PlannerNode, "_lifecycle_status", lambda self, level, message: reported.append((level, message)))

    def node(trusted):
        return PlannerNode(context=ros.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in {"bundle": str(tiny_bundle), **FAST, "trusted_bundles": trusted}.items()])

    digest = bundle_hash(tiny_bundle)
    with spinning_context(TRUSTED_DOMAIN) as ros:
        for trusted, configured in ((f"{'e' * 64}, {digest}", True), ("f" * 64, False)):
            reported.clear()
            n = node(trusted)
            try:
                assert n.autostart() is configured
                if not configured:
                    assert ("ERROR", f"configure failed: bundle {tiny_bundle} (content_sha256 {digest}) is not in "
                                     f"trusted_bundles: only the 1 bundle(s) listed there are loaded") in reported
                    assert n._session is None
                # start-up only: no peer can widen the list
                assert not n.set_parameters([Parameter("trusted_bundles", value="")])[0].successful
            finally:
                n.release()
                n.destroy_node()


def test_a_gap_predictor_beside_a_trusted_bundle_must_be_listed_too(tiny_bundle_with_gap, monkeypatch):
    from rclpy.parameter import Parameter

    from rgg_ros.harness.ros_context import spinning_context
    from rgg_ros.nodes.planner_node import PlannerNode

    reported = []
    monkeypatch.setattr(PlannerNode, "_lifecycle_status", lambda self, level, message: reported.append((level, message)))
    from rgg_ros.guidance.gap_bundle import default_gap_bundle

    bundle = tiny_bundle_with_gap
    gap = default_gap_bundle(str(bundle))
    with spinning_context(TRUSTED_DOMAIN) as ros:
        for trusted, configured in ((bundle_hash(bundle), False), (f"{bundle_hash(bundle)} {bundle_hash(gap)}", True)):
            reported.clear()
            n = PlannerNode(context=ros.context, parameter_overrides=[Parameter(k, value=v) for k, v in {
                "bundle": str(bundle), **FAST, "method": "rgg", "trusted_bundles": trusted}.items()])
            try:
                assert n.autostart() is configured
                if not configured:
                    assert any(level == "ERROR" and f"gap predictor of {bundle}" in m and "not in trusted_bundles" in m
                               for level, m in reported)
            finally:
                n.release()
                n.destroy_node()
