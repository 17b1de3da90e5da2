"""planner_node's ``device`` parameter: declared (configure-time, default cpu), checked like every
parameter (without a ROS graph), read at configure, and a device the machine lacks refused there."""
import pytest
import torch

from rgg_ros.nodes.planner_parameters import BY_NAME, PARAMETERS, refusal

DEVICE_DOMAIN = 187
FAST = {"sampler": "ddim", "n_steps": 2, "method": "diffuser"}


@pytest.fixture
def no_cuda(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)


def test_device_is_a_configure_time_string_defaulting_to_cpu():
    spec = BY_NAME["device"]
    assert spec in PARAMETERS and spec.default == "cpu" and spec.type_name == "string"
    assert spec.configure_time and not spec.read_only
    assert "auto, cpu, cuda, cuda:N, mps" in spec.description


def test_usable_devices_are_accepted_and_refused_while_configured():
    assert refusal("device", "cpu", configured=False) is None
    assert refusal("device", "auto", configured=False) is None
    assert "read when the node is configured" in refusal("device", "cpu", configured=True)
    assert "locked" in refusal("device", "cpu", configured=False, locked=True)


def test_an_unavailable_device_is_refused_naming_it(no_cuda):
    assert refusal("device", "cuda", configured=False) == \
        f"device cuda: torch reports no CUDA device on this machine (torch {torch.__version__})"
    assert refusal("device", "cuda:1", configured=False).startswith("device cuda:1: torch reports no CUDA device")


@pytest.mark.parametrize("value, message", [
    ("gpu", "device 'gpu': not a device name; expected one of auto, cpu, cuda, cuda:N, mps"),
    (0, "device must be of type string, got integer 0"),
])
def test_a_bad_device_value_is_refused_with_the_reason(value, message):
    assert refusal("device", value, configured=False) == message


def test_the_node_reads_device_at_configure_and_refuses_one_it_lacks(tiny_bundle, no_cuda, monkeypatch):
    from rclpy.parameter import Parameter

    from rgg_ros.harness.ros_context import spinning_context
    from rgg_ros.nodes.planner_node import PlannerNode

    reported = []
    monkeypatch.setattr(PlannerNode, "_lifecycle_status", lambda self, level, message: reported.append((level, message)))

    def node(device):
        return PlannerNode(context=ros.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in {"bundle": str(tiny_bundle), **FAST, "device": device}.items()])

    with spinning_context(DEVICE_DOMAIN) as ros:
        n = node("cpu")
        try:
            assert n.autostart()
            assert n._session.planner.device == torch.device("cpu")
            assert any("device cpu" in m for level, m in reported if level == "OK")
        finally:
            n.release()
            n.destroy_node()
        reported.clear()
        n = node("cuda")
        try:
            assert not n.autostart(), "a node configured for a device this machine lacks"
            assert ("ERROR", "configure failed: device cuda: torch reports no CUDA device on this machine "
                             f"(torch {torch.__version__})") in reported
        finally:
            n.release()
            n.destroy_node()
