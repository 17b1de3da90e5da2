"""Our own small launcher: nodes as child processes on one ROS domain, always stopped again.

(The ``launch`` package is not part of our install.) Each node runs as ``python -m <module>``
with ``--ros-args -p name:=value``, its output goes to a log file, and ``stop`` escalates
SIGINT -> SIGTERM -> SIGKILL. Children also get SIGTERM if the launching process dies, so no
node outlives a crashed demo or test. No rclpy here.
"""
from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

# SIGINT lets rclpy shut the node down cleanly; a node that has not exited after this long is
# sent SIGTERM, then SIGKILL after the same again.
STOP_GRACE_S = 5.0
LOG_TAIL_LINES = 30
_PR_SET_PDEATHSIG = 1   # linux/prctl.h


def ros_environment(domain_id: int, base: dict | None = None) -> dict:
    """The environment of our nodes: their own domain, discovery kept on this machine, one
    torch thread unless the caller chose otherwise (small models: more threads only contend)."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("OMP_NUM_THREADS", "1")
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("MUJOCO_GL", "egl")
    return env


def ros_args(params: dict, remaps: dict | None = None, params_file: Path | None = None) -> list[str]:
    """``--ros-args [--params-file F] -p k:=v ... -r from:=to ...``; floats keep a decimal point so
    ROS types them as doubles (``-p`` values override the file's). ``remaps`` renames topics, or
    puts the node in a namespace (``{"__ns": "/sim"}``)."""
    out = ["--ros-args"] + (["--params-file", str(params_file)] if params_file is not None else [])
    for key, value in params.items():
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, float):
            text = repr(value)
        else:
            text = str(value)
        out += ["-p", f"{key}:={text}"]
    for source, target in (remaps or {}).items():
        out += ["-r", f"{source}:={target}"]
    return out


def _die_with_parent() -> None:
    # Runs in the child between fork and exec: ask the kernel for SIGTERM when the parent dies.
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


@dataclass
class NodeProcess:
    """One node in a child process; use as a context manager or call ``stop`` in a finally."""

    name: str
    module: str
    params: dict
    domain_id: int
    log_path: Path
    env: dict | None = None
    remaps: dict = field(default_factory=dict)
    params_file: Path | None = None   # a ROS 2 params file (``--params-file``) under the -p values
    proc: subprocess.Popen | None = field(default=None, repr=False)

    def start(self) -> "NodeProcess":
        if self.module == PLANNER_MODULE:
            # no lifecycle manager here: the planner walks itself to active, unless told otherwise
            self.params = {"autostart": True, **self.params}
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "wb")
        try:
            self.proc = subprocess.Popen(
                [sys.executable, "-m", self.module, *ros_args(self.params, self.remaps, self.params_file)],
                env=ros_environment(self.domain_id, self.env), stdout=log, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, start_new_session=True,
                preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None)
        finally:
            log.close()   # the child holds its own descriptor
        return self

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    @property
    def returncode(self) -> int | None:
        return None if self.proc is None else self.proc.poll()

    def stop(self, grace_s: float = STOP_GRACE_S) -> int | None:
        """Stop the node (SIGINT, then SIGTERM, then SIGKILL); returns its exit code."""
        if self.proc is None:
            return None
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.proc.poll() is not None:
                break
            try:
                self.proc.send_signal(sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                continue
        return self.proc.wait()

    def log_tail(self, lines: int = LOG_TAIL_LINES) -> str:
        try:
            text = self.log_path.read_text(errors="replace").splitlines()
        except OSError:
            return ""
        return "\n".join(text[-lines:])

    def __enter__(self) -> "NodeProcess":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()


PLANNER_MODULE = "rgg_ros.nodes.planner_node"
SIM_BRIDGE_MODULE = "sim_bridge.nodes.sim_bridge_node"
