"""Without nav2_msgs the planner node still runs, without the Nav2 actions, and says why."""
import subprocess
import sys

SCRIPT = """
import sys
sys.modules["nav2_msgs"] = None          # as on a machine without it: importing it raises ImportError
import rclpy
from rgg_ros.nodes import nav2_actions
from rgg_ros.nodes.planner_node import PlannerNode
reason = nav2_actions.unavailable_reason()
assert reason and "nav2_msgs is not importable" in reason and "compute_path_to_pose" in reason, reason
rclpy.init(domain_id=192)
node = PlannerNode()
assert node._nav2 is None
node.destroy_node()
rclpy.shutdown()
print("ok")
"""


def test_the_node_starts_without_nav2_msgs_and_logs_why():
    run = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and "ok" in run.stdout, run.stderr[-2000:]
    assert "nav2_msgs is not importable" in run.stderr     # the node's log line
