"""Run a list of independent chunk jobs in this process or as Ray tasks, with the same results.

A command describes its work as ``work(context, job) -> result`` over a list of jobs (chunk
indices, episode batches), where every result depends only on the job and the run's seed. The
``ChunkRunner`` then

- without ``--workers`` / ``--ray-address`` (``ScaleConfig.serial``): calls ``work`` on each job in
  order with the context the command already built; Ray is never imported;
- with ``--workers N``: starts a local Ray of N CPUs on this machine; with ``--ray-address ADDR``
  joins a running cluster (``ray start --head`` on one node, ``ray start --address`` on the others).
  Each worker process builds the context once from ``setup(spec)`` (a bundle path and the command's
  arguments, not the model itself) and reuses it for every chunk it runs.

Results come back to the driver, which is the only writer: ``on_result(index, result)`` runs once
per job, as jobs finish, so a chunk file is written exactly once whichever worker computed it. A
worker process that dies mid-chunk (killed, out of memory) has its task rerun by Ray
(``max_retries``); a chunk whose code raises is not retried and fails the run. ``map`` returns the
results in job order. Each task sets ``threads`` torch threads and reserves as many Ray CPUs, so N
workers never run more threads than the cluster has cores. The bar counts chunks done across all
workers (weighted by ``weights``, e.g. plans per chunk).
"""
from __future__ import annotations

import os
import pickle
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from tqdm import tqdm

Work = Callable[[Any, Any], Any]


@dataclass(frozen=True)
class ScaleConfig:
    workers: int = 0              # local Ray CPUs (0 with no address: serial, in-process)
    address: str | None = None    # an existing Ray cluster ("auto", "HOST:6379", "ray://HOST:10001")
    threads: int = 1              # torch threads per task (and Ray CPUs it reserves)
    max_retries: int = 3          # reruns of a task whose worker process died

    def __post_init__(self):
        for name, minimum in (("workers", 0), ("threads", 1), ("max_retries", 0)):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool) or v < minimum:
                raise ValueError(f"--{name} must be an integer >= {minimum}, got {v!r}")

    @property
    def serial(self) -> bool:
        return self.workers == 0 and not self.address


def add_scale_arguments(p) -> None:
    g = p.add_argument_group("scale-out (Ray)")
    g.add_argument("--workers", type=int, default=0,
                   help="run the chunks as Ray tasks on a local Ray of N CPUs (default 0: in this process)")
    g.add_argument("--ray-address", default=None,
                   help="run the chunks on an existing Ray cluster (e.g. HEAD:6379, or auto)")


# the flags (argparse names) that hold a file or folder
PATH_FLAGS = frozenset({"bundle", "data", "out", "from_plans", "save_plans", "gap_bundle", "guide_gap_bundle",
                        "value_bundle", "policies", "labels"})


def worker_spec(args, **overrides):
    """A copy of a command's parsed arguments for its workers: ``overrides`` (e.g. the dataset the
    driver resolved) applied, and every path that exists here made absolute, so a worker resolves
    the same files whatever its working folder."""
    import argparse

    spec = argparse.Namespace(**(vars(args) | overrides))
    for k, v in vars(spec).items():
        if k.startswith("_"):
            setattr(spec, k, None)   # the parser's own callables stay on the driver
        elif k in PATH_FLAGS and isinstance(v, (str, os.PathLike)) and os.path.exists(v):
            setattr(spec, k, os.path.abspath(v))   # a bundle may also be a shipped name: kept as it is
    return spec


def scale_from_args(args) -> ScaleConfig:
    threads = getattr(args, "threads", 1) or 1
    return ScaleConfig(workers=args.workers, address=args.ray_address, threads=threads)


# ---------------------------------------------------------------------------- worker side
_CONTEXTS: dict[bytes, Any] = {}


def _context(setup: Callable[[Any], Any], spec: Any) -> Any:
    """The context of (setup, spec), built once per worker process."""
    key = pickle.dumps((getattr(setup, "__module__", ""), getattr(setup, "__qualname__", repr(setup)), spec))
    if key not in _CONTEXTS:
        _CONTEXTS.clear()   # one command's context at a time: a worker may serve several runs
        _CONTEXTS[key] = setup(spec)
    return _CONTEXTS[key]


def _run_task(setup, spec, work, job, threads: int, cwd: str):
    import torch

    torch.set_num_threads(threads)
    if os.path.isdir(cwd) and os.getcwd() != cwd:
        os.chdir(cwd)   # relative paths mean what they mean to the driver (a cluster node may lack it)
    return work(_context(setup, spec), job)


# ---------------------------------------------------------------------------- driver side
class RaySession:
    """Ray joined or started for a command; shut down at exit only if this session started it."""

    def __init__(self, scale: ScaleConfig):
        import ray   # only here: serial runs never import it

        self.ray = ray
        self.owned = False
        if not ray.is_initialized():
            quiet = {"include_dashboard": False, "log_to_driver": False, "configure_logging": True,
                     "logging_level": "ERROR"}
            if scale.address:
                ray.init(address=scale.address, **quiet)
            else:
                env = {"env_vars": {k: os.environ[k] for k in ("MUJOCO_GL", "PYTHONPATH") if k in os.environ}}
                ray.init(num_cpus=scale.workers, runtime_env=env, **quiet)
            self.owned = True

    def close(self) -> None:
        if self.owned:
            self.ray.shutdown()
            self.owned = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class ChunkRunner:
    """``map(work, jobs, context)``: serial with ``context``, or Ray tasks that build it from
    ``setup(spec)`` (both module-level or picklable callables; ``spec`` must be picklable)."""

    def __init__(self, scale: ScaleConfig | None = None, setup: Callable[[Any], Any] | None = None,
                 spec: Any = None):
        self.scale = scale or ScaleConfig()
        if not self.scale.serial and setup is None:
            raise ValueError("Ray workers need a setup(spec) that builds the chunks' context")
        self.setup, self.spec = setup, spec

    @property
    def serial(self) -> bool:
        return self.scale.serial

    @property
    def parallelism(self) -> int:
        return 1 if self.serial else max(1, self.scale.workers)

    def map(self, work: Work, jobs: Sequence, context: Any = None,
            on_result: Callable[[int, Any], None] | None = None, desc: str = "chunks", unit: str = "chunk",
            weights: Sequence[int] | None = None, initial: int = 0, total: int | None = None,
            progress: bool = True) -> list:
        jobs = list(jobs)
        weights = [1] * len(jobs) if weights is None else list(weights)
        bar = tqdm(total=sum(weights) + initial if total is None else total, initial=initial, desc=desc, unit=unit,
                   disable=not progress, mininterval=0.5)
        results: list = [None] * len(jobs)
        try:
            if self.serial:
                if context is None and self.setup is not None:
                    context = self.setup(self.spec)
                for i, job in enumerate(jobs):
                    results[i] = work(context, job)
                    if on_result is not None:
                        on_result(i, results[i])
                    bar.update(weights[i])
            else:
                self._map_ray(work, jobs, results, on_result, bar, weights)
        finally:
            bar.close()
        return results

    def _map_ray(self, work, jobs, results, on_result, bar, weights) -> None:
        with RaySession(self.scale) as session:
            ray = session.ray
            task = ray.remote(num_cpus=self.scale.threads, max_retries=self.scale.max_retries,
                              retry_exceptions=False)(_run_task)
            setup, spec, fn = ray.put(self.setup), ray.put(self.spec), ray.put(work)
            pending = {task.remote(setup, spec, fn, job, self.scale.threads, os.getcwd()): i for i, job in enumerate(jobs)}
            try:
                while pending:
                    done, _ = ray.wait(list(pending), num_returns=1)
                    for ref in done:
                        i = pending.pop(ref)
                        results[i] = ray.get(ref)
                        if on_result is not None:
                            on_result(i, results[i])
                        bar.update(weights[i])
            finally:
                for ref in pending:   # a failed chunk ends the run: cancel what is still queued
                    ray.cancel(ref, force=True)
