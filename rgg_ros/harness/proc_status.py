"""A process's resident memory, from /proc/<pid>/status (Linux; no psutil needed)."""
from __future__ import annotations

from pathlib import Path

KB_PER_MB = 1024


def _status_mb(pid: int, key: str) -> float | None:
    try:
        text = Path(f"/proc/{int(pid)}/status").read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith(f"{key}:"):
            return int(line.split()[1]) / KB_PER_MB   # reported in kB
    return None


def rss_mb(pid: int) -> float | None:
    """VmRSS of ``pid`` in MB, or None when the process is gone or /proc has no such line."""
    return _status_mb(pid, "VmRSS")


def peak_rss_mb(pid: int) -> float | None:
    """VmHWM of ``pid`` in MB: the most resident memory it has held, or None as for ``rss_mb``."""
    return _status_mb(pid, "VmHWM")
