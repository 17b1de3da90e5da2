"""``rgg bench scale``: labels / hour and eval episodes / hour in this process, on 1 and on 2 Ray
workers, side by side in one run, with what the workers lose to start-up and serialization.

Each row runs the real command (``rgg label``, ``rgg eval``) on the same seeds; a Ray of w CPUs is
started before the w-worker rows and its start-up is timed apart. "per hour" counts the command's
whole wall time (driver set-up, each worker building its planner, the chunks, the results coming
back) on workers already started; "incl. start-up" adds starting Ray and its worker processes
(importing torch, the planner and the simulator), which a command pays once. The results files of every row are the same (the tests
check it), so only the clock differs.
"""
from __future__ import annotations

import os
import pickle
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class ScaleRow:
    mode: str                      # "serial" or "<w> workers"
    workers: int                   # 0: in this process, no Ray
    ray_start_s: float = 0.0
    worker_start_s: float = 0.0    # w fresh worker processes importing torch and the planner
    label_s: float = 0.0
    eval_s: float = 0.0
    busy_cores: float = float("nan")   # the machine's busy cores over the row (every process, ours or not)
    extra: dict = field(default_factory=dict)


@dataclass
class ScaleBench:
    plans: int
    chunk_size: int
    episodes: int
    batch_size: int
    rows: list[ScaleRow]
    worker_setup_s: float          # one worker building its planner and dataset (label)
    chunk_s: float                 # one label chunk, in this process
    chunk_bytes: int               # one label chunk's result, pickled
    chunk_pickle_ms: float         # pickling + unpickling it
    task_overhead_ms: float        # one empty Ray task, round trip (2 workers)
    load_average: tuple


def _cpu_ticks() -> tuple[int, int] | None:
    """(busy, total) jiffies of all cores from /proc/stat (Linux), None elsewhere."""
    try:
        values = [int(v) for v in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except (OSError, ValueError):
        return None
    idle = values[3] + (values[4] if len(values) > 4 else 0)
    return sum(values) - idle, sum(values)


def _time(fn) -> float:
    t0 = time.perf_counter()
    rc = fn()
    if rc:
        raise RuntimeError(f"benchmarked command failed with exit code {rc}")
    return time.perf_counter() - t0


def _noop(_ctx, job):
    return job


def _import_probe(_ctx, job):
    """What a fresh worker process does before its first chunk: import torch, the planner, the simulator."""
    import time as _t

    import rgg_ros.cli.eval_cmd  # noqa: F401
    import rgg_ros.cli.label_cmd  # noqa: F401
    import rgg_ros.evaluation.episodes  # noqa: F401
    import rgg_ros.planner  # noqa: F401
    import sim_bridge.envs.maze2d  # noqa: F401

    _t.sleep(0.2)   # keep this worker busy so the next probe starts another
    return os.getpid()


def _none(_spec):
    return None


def bench_scale(bundle: str, env: str, data: str | None, plans: int, chunk_size: int, episodes: int,
                batch_size: int, planner: str = "diffuser", workers=(1, 2), say=print, device: str = "cpu") -> ScaleBench:
    from rgg_ros.cli.label_cmd import label_context
    from rgg_ros.cli.main import build_parser, main
    from rgg_ros.guidance.labelling import timed_label_chunk
    from rgg_ros.scale.ray_chunks import ChunkRunner, RaySession, ScaleConfig

    data_args = [] if data is None else ["--data", data]
    device_args = ["--device", str(device)]
    label_argv = ["label", "--bundle", bundle, *data_args, "--plans", str(plans), "--chunk-size", str(chunk_size),
                  "--batch-size", str(chunk_size), "--no-progress", *device_args]
    eval_argv = ["eval", "--env", env, "--bundle", bundle, "--planner", planner, "--episodes", str(episodes),
                 "--batch-size", str(batch_size), "--no-progress", *device_args]
    tmp = Path(tempfile.mkdtemp(prefix="rgg-bench-scale-"))
    load = os.getloadavg()

    # what one worker pays before its first chunk, and what one chunk costs to ship back
    t0 = time.perf_counter()
    planner_, arrays, _, _, cfg, gap_cfg = label_context(build_parser().parse_args(label_argv + ["--out", str(tmp / "x")]))
    setup_s = time.perf_counter() - t0
    result = timed_label_chunk((planner_, arrays, cfg, gap_cfg), 0)
    t0 = time.perf_counter()
    blob = pickle.dumps(result, protocol=5)
    pickle.loads(blob)
    pickle_ms = 1000 * (time.perf_counter() - t0)

    rows, overhead_ms = [], float("nan")
    for w in (0, *workers):
        row = ScaleRow("serial (no Ray)" if w == 0 else f"{w} worker{'s' if w > 1 else ''}", w)
        scale = [] if w == 0 else ["--workers", str(w)]
        session = None
        if w:
            t0 = time.perf_counter()
            session = RaySession(ScaleConfig(workers=w))
            row.ray_start_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            ChunkRunner(ScaleConfig(workers=w), setup=_none).map(_import_probe, range(w), progress=False)
            row.worker_start_s = time.perf_counter() - t0
        ticks = _cpu_ticks()
        try:
            say(f"  {row.mode}: label {plans} plans ...")
            row.label_s = _time(lambda: main([*label_argv, *scale, "--out", str(tmp / f"labels-{w}")]))
            say(f"  {row.mode}: eval {episodes} episodes ...")
            row.eval_s = _time(lambda: main([*eval_argv, *scale, "--out", str(tmp / f"eval-{w}.json")]))
            after = _cpu_ticks()
            if ticks and after and after[1] > ticks[1]:
                row.busy_cores = (os.cpu_count() or 1) * (after[0] - ticks[0]) / (after[1] - ticks[1])
            if w == max(workers):
                runner = ChunkRunner(ScaleConfig(workers=w), setup=_none)
                runner.map(_noop, range(20), progress=False)    # warm
                t0 = time.perf_counter()
                runner.map(_noop, range(200), progress=False)
                overhead_ms = 1000 * (time.perf_counter() - t0) / 200
        finally:
            if session is not None:
                session.close()
        rows.append(row)
    return ScaleBench(plans, chunk_size, episodes, batch_size, rows, setup_s, result[1], len(blob), pickle_ms,
                      overhead_ms, load)


def format_table(b: ScaleBench, command: str) -> str:
    per_hour = {r.mode: (3600 * b.plans / r.label_s, 3600 * b.episodes / r.eval_s) for r in b.rows}
    one = next((r for r in b.rows if r.workers == 1), None)
    two = next((r for r in b.rows if r.workers == 2), None)
    serial = b.rows[0]
    head = f"{'':34s}" + "".join(f"{r.mode:>17s}" for r in b.rows) + f"{'2 vs 1 worker':>15s}{'2 w vs serial':>15s}"
    lines = [f"$ {command}",
             f"load average at start {b.load_average[0]:.2f} {b.load_average[1]:.2f} {b.load_average[2]:.2f} "
             f"on {os.cpu_count()} cores",
             head]

    def row(name, values, fmt, ratio=True):
        text = f"{name:34s}" + "".join(f"{v:17{fmt}}" for v in values)
        if ratio and one is not None and two is not None:
            i1, i2 = b.rows.index(one), b.rows.index(two)
            text += f"{values[i2] / values[i1]:14.2f}x{values[i2] / values[0]:14.2f}x"
        return text

    lines.append(row(f"labels / hour ({b.plans} plans)", [per_hour[r.mode][0] for r in b.rows], ",.0f"))
    lines.append(row(f"eval episodes / hour ({b.episodes} ep)", [per_hour[r.mode][1] for r in b.rows], ",.0f"))
    lines.append(row("labels / hour incl. start-up", [3600 * b.plans / (r.label_s + r.ray_start_s + r.worker_start_s)
                                                      for r in b.rows], ",.0f"))
    lines.append(row("label command wall s", [r.label_s for r in b.rows], ".1f", ratio=False))
    lines.append(row("eval command wall s", [r.eval_s for r in b.rows], ".1f", ratio=False))
    lines.append(row("Ray start s", [r.ray_start_s for r in b.rows], ".1f", ratio=False))
    lines.append(row("worker processes start s", [r.worker_start_s for r in b.rows], ".1f", ratio=False))
    lines.append(row("busy cores (all processes)", [r.busy_cores for r in b.rows], ".2f", ratio=False))
    ideal = serial.label_s / 2
    lines += [
        "",
        f"ideal 2 workers: 2.00x. Where the rest goes (label, {b.plans // b.chunk_size} chunks of {b.chunk_size}):",
        f"  worker start-up: each worker builds its planner and reads the dataset once: {b.worker_setup_s:.1f} s "
        f"(the serial run pays it once too, in its driver; with workers the driver and every worker pay it)",
        f"  one chunk in this process: {b.chunk_s:.1f} s; its result pickled: {b.chunk_bytes / 1e3:.0f} kB, "
        f"{b.chunk_pickle_ms:.1f} ms to pickle and unpickle; an empty Ray task: {b.task_overhead_ms:.1f} ms round trip",
        f"  Ray start-up: {two.ray_start_s:.1f} s, then {two.worker_start_s:.1f} s until {two.workers} fresh worker "
        f"processes have imported torch and the planner (paid once per command; joining a running cluster with "
        f"--ray-address skips the first)" if two else "",
        f"  ideal 2-worker label time {ideal:.1f} s against {two.label_s:.1f} s measured" if two else "",
        f"  busy cores: {os.cpu_count()} would be every core working; a row whose workers find a core taken by "
        f"another process (load average above) cannot reach 2x" if two else "",
    ]
    return "\n".join(x for x in lines if x is not None)
