"""sim_bridge_node in its own process ends after its episodes (exit code 0), unless
wait_after_episodes keeps it up, idle, for the reset service to run one more."""
import json
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy import create_node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from rgg_ros.harness.launcher import SIM_BRIDGE_MODULE, NodeProcess
from rgg_ros.harness.ros_context import spinning_context
from rgg_ros.harness.ros_waits import call_service
from rgg_ros.interface import topics as itf
from rgg_ros.interface.qos import qos_profile

EXIT_DOMAIN = 196
# one U-Maze episode without a planner, as fast as the simulator runs
SIM = {"env": "maze2d-umaze", "episodes": 1, "rate": 0.0, "wait_for_plan": False, "min_subscribers": 1}
EPISODE_S = 120.0


def reader(ros):
    """A node reading every topic the bridge waits for (min_subscribers 1); returns it and the
    episode records it receives."""
    node = ros.add(create_node("episode_reader", context=ros.context))
    episodes = []
    node.create_subscription(String, itf.EPISODE.name, episodes.append, qos_profile(itf.EPISODE))
    for msg_type, topic in ((Odometry, itf.ODOM), (PoseStamped, itf.GOAL_POSE), (DiagnosticArray, itf.DIAGNOSTICS)):
        node.create_subscription(msg_type, topic.name, lambda msg: None, qos_profile(topic))
    return node, episodes


def test_the_bridge_exits_with_code_0_after_its_episodes(tmp_path):
    sim = NodeProcess(itf.SIM_BRIDGE_NODE_NAME, SIM_BRIDGE_MODULE, SIM, EXIT_DOMAIN, tmp_path / "sim.log")
    with spinning_context(EXIT_DOMAIN) as ros, sim:
        client, episodes = reader(ros)
        deadline = time.monotonic() + EPISODE_S
        while sim.running and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not sim.running, f"still running {EPISODE_S:.0f} s on:\n{sim.log_tail()}"
        assert sim.returncode == 0, sim.log_tail()
        time.sleep(0.5)
    assert len(episodes) == 1 and json.loads(episodes[0].data)["episode"] == 0   # delivered before it ended
    assert "all 1 episode(s) done; exiting" in sim.log_tail()


def test_told_to_wait_it_stays_up_and_a_reset_runs_one_more(tmp_path):
    sim = NodeProcess(itf.SIM_BRIDGE_NODE_NAME, SIM_BRIDGE_MODULE, {**SIM, "wait_after_episodes": True}, EXIT_DOMAIN,
                      tmp_path / "sim.log")
    with spinning_context(EXIT_DOMAIN) as ros, sim:
        client, episodes = reader(ros)
        deadline = time.monotonic() + EPISODE_S
        while not episodes and time.monotonic() < deadline:
            assert sim.running, sim.log_tail()
            time.sleep(0.1)
        assert episodes, sim.log_tail()
        time.sleep(2.0)
        assert sim.running and len(episodes) == 1, sim.log_tail()     # idle, not gone, no episode unasked
        reset = client.create_client(Trigger, itf.RESET_SERVICE)
        assert reset.wait_for_service(timeout_sec=30.0)
        assert call_service(reset, Trigger.Request(), 30.0).success
        deadline = time.monotonic() + EPISODE_S
        while len(episodes) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert [json.loads(m.data)["episode"] for m in episodes] == [0, 1], sim.log_tail()
        assert sim.running, sim.log_tail()
    assert "all 1 episode(s) done; idle until reset" in sim.log_tail()
