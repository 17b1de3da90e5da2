import time

from rgg_ros.harness.launcher import NodeProcess, ros_args, ros_environment

STARTUP_S = 10.0


def test_parameters_are_spelled_as_ros_args_with_doubles_kept_double():
    assert ros_args({"bundle": "/a/b", "rate": 0.0, "episodes": 3, "autostart": False}) == [
        "--ros-args", "-p", "bundle:=/a/b", "-p", "rate:=0.0", "-p", "episodes:=3", "-p", "autostart:=false"]


def test_children_get_their_own_domain_on_this_machine():
    env = ros_environment(123, {"PATH": "/bin"})
    assert env["ROS_DOMAIN_ID"] == "123" and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["OMP_NUM_THREADS"] == "1"


def test_a_child_that_ignores_sigint_and_sigterm_is_still_stopped(tmp_path):
    (tmp_path / "stubborn.py").write_text(
        "import signal, time\nsignal.signal(signal.SIGINT, signal.SIG_IGN)\n"
        "signal.signal(signal.SIGTERM, signal.SIG_IGN)\nprint('up', flush=True)\ntime.sleep(60)\n")
    proc = NodeProcess("stubborn", "stubborn", {}, 0, tmp_path / "stubborn.log", env={"PYTHONPATH": str(tmp_path)})
    proc.start()
    try:
        deadline = time.monotonic() + STARTUP_S
        while "up" not in proc.log_tail() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert proc.running
    finally:
        code = proc.stop(grace_s=0.3)
    assert code == -9 and not proc.running
