"""max_memory_mb: a planner_node process refuses at configure a bundle whose estimated memory is
over the limit, says so on /diagnostics, and never allocates it."""
import json
import shutil
import time
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy import create_node

from rgg_ros.bundle import config_content_hash
from rgg_ros.harness.launcher import PLANNER_MODULE, NodeProcess
from rgg_ros.harness.proc_status import peak_rss_mb
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import call_service
from rgg_ros.interface import topics as itf
from rgg_ros.nodes.planner_parameters import refusal

MEMORY_DOMAIN = 195
STARTUP_S = 60.0
FORGED_KNOTS = 4096          # the most knots the bundle schema serves


def test_the_parameter_takes_a_whole_number_of_mb_and_zero_for_the_machine_default():
    assert refusal("max_memory_mb", 0, configured=False) is None
    assert refusal("max_memory_mb", 2048, configured=False) is None
    assert refusal("max_memory_mb", -1, configured=False).startswith("max_memory_mb must be in [0, ")
    assert "read when the node is configured" in refusal("max_memory_mb", 4096, configured=True)


def wait_for_subscribers_of(node, topic: str, timeout_s: float) -> bool:
    """Whether the node under test publishes ``topic`` to our reader (matched both ways)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(i.node_name == itf.PLANNER_NODE_NAME for i in node.get_publishers_info_by_topic(topic)):
            return True
        time.sleep(0.1)
    return False


def _forged_horizon(tiny_bundle, folder: Path) -> Path:
    b = Path(shutil.copytree(tiny_bundle, folder))
    cfg = json.loads((b / "config.json").read_text())
    cfg["model"]["horizon"] = FORGED_KNOTS * cfg["model"]["stride"]
    cfg["content_sha256"] = config_content_hash(cfg)   # a forger recomputes the hash
    (b / "config.json").write_text(json.dumps(cfg))
    return b


def test_a_forged_horizon_is_refused_at_configure_on_diagnostics_with_peak_rss_under_1gb(tiny_bundle, tmp_path,
                                                                                         inbox):
    forged = _forged_horizon(tiny_bundle, tmp_path / "forged")
    # configured by this client, as a lifecycle manager would: the diagnostics reader is matched by then
    planner = NodeProcess(itf.PLANNER_NODE_NAME, PLANNER_MODULE,
                          {"bundle": str(forged), "method": "gap-rank", "n_samples": 64, "max_memory_mb": 64,
                           "autostart": False}, MEMORY_DOMAIN, tmp_path / "planner_node.log")
    refused = lambda msgs: [s for m in msgs for s in m.status
                            if s.name == itf.PLANNER_STATUS_NAME and "configure failed" in s.message]
    with spinning_context(MEMORY_DOMAIN) as ros, planner:
        client = ros.add(create_node("lifecycle_client", context=ros.context))
        diagnostics = inbox(client, itf.DIAGNOSTICS)
        change = client.create_client(ChangeState, f"/{itf.PLANNER_NODE_NAME}/change_state")
        assert change.wait_for_service(timeout_sec=STARTUP_S), planner.log_tail()
        assert wait_for_subscribers_of(client, itf.DIAGNOSTICS.name, STARTUP_S)
        answer = call_service(change, ChangeState.Request(transition=Transition(id=Transition.TRANSITION_CONFIGURE)),
                              STARTUP_S)
        assert answer is not None and not answer.success, planner.log_tail()
        (status,) = refused(diagnostics.wait(lambda msgs: refused(msgs), STARTUP_S))
        time.sleep(0.5)      # the node keeps running, unconfigured
        assert planner.running, planner.log_tail()
        peak = peak_rss_mb(planner.proc.pid)
    assert status.level == DiagnosticStatus.ERROR
    assert f"with 64 candidates of {FORGED_KNOTS} knots needs an estimated" in status.message, status.message
    assert "more than max_memory_mb 64" in status.message, status.message
    assert peak is not None and peak < 1024, peak
