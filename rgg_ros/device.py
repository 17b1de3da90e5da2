"""The torch device that training and planning run on: ``--device auto|cpu|cuda[:N]|mps``.

One place turns a name into a ``torch.device`` and refuses one this machine does not have, naming
it (``--device cuda: torch reports no CUDA device on this machine (torch 2.x+cpu)``); every command
and the planner node use it. CPU is the default everywhere; ``auto`` picks CUDA when torch sees a
CUDA device, else MPS when available, else CPU.

Constructors that cannot be handed a device (a training loop built deep inside a training
function) read ``current_device()``: the device of the innermost ``using_device(...)`` block, CPU
outside one; ``call_on_device`` runs a function inside such a block (picklable, so it also
crosses into spawned training processes).
"""
from __future__ import annotations

import contextlib
import contextvars
import re
from typing import Any, Callable

import torch

DEVICE_NAMES = ("auto", "cpu", "cuda", "cuda:N", "mps")
DEFAULT_DEVICE = "cpu"
DEVICE_HELP = (f"torch device: {', '.join(DEVICE_NAMES)} (default {DEFAULT_DEVICE}; auto: cuda when torch sees "
               f"one, else mps, else cpu)")

_CUDA = re.compile(r"cuda(?::(\d+))?")
_CURRENT: contextvars.ContextVar[torch.device] = contextvars.ContextVar("rgg_device", default=torch.device("cpu"))


class DeviceError(ValueError):
    """A device name that is malformed or names a device this machine does not have."""


def _mps_available() -> bool:
    mps = getattr(torch.backends, "mps", None)
    return bool(mps is not None and mps.is_available())


def device_problem(name) -> str | None:
    """Why ``name`` (a string or torch.device) names no usable device here, starting with the name
    (``"cuda: torch reports no CUDA device on this machine (torch ...)"``), or None if it is usable."""
    text = str(name) if isinstance(name, torch.device) else name
    if not isinstance(text, str):
        return f"{text!r}: a device name must be a string, one of {', '.join(DEVICE_NAMES)}"
    text = text.strip().lower()
    if text in ("auto", "cpu"):
        return None
    m = _CUDA.fullmatch(text)
    if m:
        if not torch.cuda.is_available():
            return f"{text}: torch reports no CUDA device on this machine (torch {torch.__version__})"
        count = torch.cuda.device_count()
        if m.group(1) is not None and int(m.group(1)) >= count:
            return (f"{text}: torch reports {count} CUDA device(s) on this machine (cuda:0"
                    f"{f' to cuda:{count - 1}' if count > 1 else ''})")
        return None
    if text == "mps":
        return None if _mps_available() else \
            f"{text}: torch reports no MPS device on this machine (torch {torch.__version__})"
    return f"{name!r}: not a device name; expected one of {', '.join(DEVICE_NAMES)}"


def resolve_device(name: str | torch.device | None = DEFAULT_DEVICE, flag: str = "--device") -> torch.device:
    """The torch.device ``name`` stands for (None: CPU); DeviceError (a ValueError) starting with
    ``flag`` for a malformed name or a device this machine does not have."""
    if name is None:
        return torch.device("cpu")
    problem = device_problem(name)
    if problem is not None:
        raise DeviceError(f"{flag} {problem}")
    text = str(name).strip().lower()
    if text == "auto":
        if torch.cuda.is_available():
            return torch.device("cuda")
        return torch.device("mps") if _mps_available() else torch.device("cpu")
    return torch.device(text)


def add_device_argument(p) -> None:
    """``--device``, the same for every command that trains or plans (kept a string: Ray workers and
    training processes resolve it themselves)."""
    p.add_argument("--device", default=DEFAULT_DEVICE, metavar="{" + ",".join(DEVICE_NAMES) + "}", help=DEVICE_HELP)


def device_from_args(args) -> torch.device:
    """The device of a command's ``--device`` (CPU where the command has no such flag)."""
    return resolve_device(getattr(args, "device", None) or DEFAULT_DEVICE)


def is_cpu(device) -> bool:
    return torch.device(device).type == "cpu"


def check_processes(device: torch.device, processes: int, what: str | None = None) -> None:
    """Refuse several training processes on a device other than the CPU: the process groups here
    run gloo on CPU (``rgg_ros.scale.ddp``); one process per GPU is not set up. ``what``: how the
    message names the processes (default ``--nproc N``)."""
    if processes > 1 and not is_cpu(device):
        raise DeviceError(f"{what or f'--nproc {processes}'} with --device {device}: several training processes "
                          f"train on CPU only (gloo); train one process on {device}, or several with --device cpu")


def module_device(module) -> torch.device:
    """The device of a module's first parameter or buffer (CPU for one that has neither or is no module)."""
    if isinstance(module, torch.nn.Module):
        for t in module.parameters():
            return t.device
        for t in module.buffers():
            return t.device
    return torch.device("cpu")


def to_device(obj, device: torch.device):
    """``obj`` with every tensor in it (nested in tuples, lists, dicts) on ``device``; other values
    as they are. A tensor already there is returned as it is (no copy)."""
    if isinstance(obj, torch.Tensor):
        return obj.to(device)
    if isinstance(obj, tuple):
        items = [to_device(v, device) for v in obj]
        return type(obj)(*items) if hasattr(obj, "_fields") else tuple(items)
    if isinstance(obj, list):
        return [to_device(v, device) for v in obj]
    if isinstance(obj, dict):
        return {k: to_device(v, device) for k, v in obj.items()}
    return obj


def current_device() -> torch.device:
    """The device of the innermost ``using_device`` block (CPU outside one)."""
    return _CURRENT.get()


@contextlib.contextmanager
def using_device(device: str | torch.device | None):
    """Within the block, ``current_device()`` is ``device`` (resolved, refused if unavailable)."""
    token = _CURRENT.set(resolve_device(device))
    try:
        yield _CURRENT.get()
    finally:
        _CURRENT.reset(token)


def call_on_device(device: str | torch.device | None, fn: Callable[..., Any], /, *args, **kwargs):
    """``fn(*args, **kwargs)`` inside ``using_device(device)``; with functools.partial a picklable
    stand-in for ``fn`` that a spawned process runs on that device."""
    with using_device(device):
        return fn(*args, **kwargs)
