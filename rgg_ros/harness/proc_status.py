"""A process's resident memory, from /proc/<pid>/status (Linux; no psutil needed)."""
from __future__ import annotations

from pathlib import Path

KB_PER_MB = 1024


def rss_mb(pid: int) -> float | None:
    """VmRSS of ``pid`` in MB, or None when the process is gone or /proc has no such line."""
    try:
        text = Path(f"/proc/{int(pid)}/status").read_text()
    except OSError:
        return None
    for line in text.splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / KB_PER_MB   # reported in kB
    return None
