"""Training on several processes with torch DistributedDataParallel (gloo: CPU, any host).

``run_ranks(fn, nproc, kwargs)`` runs ``fn(**kwargs)`` in ``nproc`` processes of this machine
(``torch.multiprocessing``, spawned), each in one process group, and returns rank 0's result.
Under ``torchrun`` (``RANK`` / ``WORLD_SIZE`` set: several hosts, or several processes started
by torchrun) this process is one rank: it joins the group torchrun describes and runs ``fn``
itself. Ranks other than 0 get ``rank_overrides`` (no bundle, no progress bar), and torch
``threads`` each (default: this machine's cores over the processes on it).

The ``Trainer`` (``rgg_ros.training.trainer``) notices the group: each rank draws ``batch_size /
world`` windows from its own stream, DDP averages the gradients, so one step of N ranks is one
step of the full batch; rank 0 alone writes checkpoints (with every rank's RNG state, so a resumed
run on N ranks continues each stream).
"""
from __future__ import annotations

import os
import pickle
import socket
import tempfile
from pathlib import Path
from typing import Any, Callable

RANK_ZERO_ONLY = {"bundle_out": None, "progress": False}


def under_torchrun() -> bool:
    return int(os.environ.get("WORLD_SIZE", "1")) > 1 and "RANK" in os.environ


def world() -> tuple[int, int]:
    """(rank, world size) of the running process group; (0, 1) outside one."""
    import torch.distributed as dist

    if dist.is_available() and dist.is_initialized():
        return dist.get_rank(), dist.get_world_size()
    return 0, 1


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _threads(nproc_here: int) -> int:
    return max(1, (os.cpu_count() or 1) // max(nproc_here, 1))


def _rank_main(rank: int, fn, kwargs: dict, overrides: dict, world_size: int, port: int, threads: int,
               result_path: str) -> None:
    import torch
    import torch.distributed as dist

    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(threads)
    dist.init_process_group("gloo", rank=rank, world_size=world_size)
    try:
        out = fn(**(kwargs if rank == 0 else kwargs | overrides))
        if rank == 0:
            Path(result_path).write_bytes(pickle.dumps(out))
    finally:
        dist.destroy_process_group()


def run_ranks(fn: Callable[..., Any], nproc: int, kwargs: dict, rank_overrides: dict | None = None,
              threads: int | None = None) -> Any:
    """``fn(**kwargs)`` on ``nproc`` DDP ranks (or this torchrun rank); rank 0's return value."""
    import torch

    overrides = RANK_ZERO_ONLY if rank_overrides is None else rank_overrides
    if under_torchrun():
        import torch.distributed as dist

        torch.set_num_threads(threads or _threads(int(os.environ.get("LOCAL_WORLD_SIZE", "1"))))
        dist.init_process_group("gloo")
        try:
            return fn(**(kwargs if dist.get_rank() == 0 else kwargs | overrides))
        finally:
            dist.destroy_process_group()
    if nproc <= 1:
        return fn(**kwargs)
    import torch.multiprocessing as mp

    with tempfile.TemporaryDirectory(prefix="rgg-ddp-") as tmp:
        result = os.path.join(tmp, "rank0.pkl")
        mp.start_processes(_rank_main, nprocs=nproc, join=True, start_method="spawn",
                           args=(fn, kwargs, overrides, nproc, _free_port(), threads or _threads(nproc), result))
        return pickle.loads(Path(result).read_bytes())
