"""`rgg data ... --chunk-steps K [--workers N | --ray-address ADDR]`: a Maze2D or locomotion
dataset collected as independent segments (``sim_bridge.data.segments``) through the chunk runner.
Without --chunk-steps the dataset is one segment: today's bytes. The arrays (and so the sidecar's
``content_sha256``) are the same on any number of workers; the sidecar's steps per second is a timing.
"""
from __future__ import annotations

import math


def no_context(_spec) -> None:
    return None


def runner_of(args):
    from rgg_ros.scale.ray_chunks import ChunkRunner, scale_from_args

    return ChunkRunner(scale_from_args(args), setup=no_context, spec=None)


def _maze_segment(_ctx, job):
    from sim_bridge.data.collect import collect_maze2d

    name, steps, seed, expert = job
    return collect_maze2d(name, steps, seed, expert, progress=False)


def collect_maze2d_segments(name: str, steps: int, seed: int, expert, chunk_steps: int | None, runner,
                            progress: bool = True):
    """``collect_maze2d``'s (arrays, stats, params), collected in segments."""
    from dataclasses import fields

    from sim_bridge.data.collect import CollectionStats, collect_maze2d
    from sim_bridge.data.segments import join_arrays, segment_plan, segment_seed

    plan = segment_plan(steps, chunk_steps)
    if len(plan) == 1 and runner.serial:
        return collect_maze2d(name, steps, seed, expert, progress=progress)
    jobs = [(name, n, segment_seed(seed, i), expert) for i, n in plan]
    parts = runner.map(_maze_segment, jobs, desc=f"collect {name}", unit="step", weights=[n for _, n in plan],
                       progress=progress)
    stats = CollectionStats(*(sum(getattr(p[1], f.name) for p in parts) for f in fields(CollectionStats)))
    params = parts[0][2] | {"steps": steps, "seed": seed, "chunk_steps": chunk_steps}
    return join_arrays([p[0] for p in parts]), stats, params


def _rollout_segment(_ctx, job):
    from sim_bridge.data.locomotion_rollout import rollout_policy

    env, act, steps, seed, sample = job
    return rollout_policy(env, act, steps, seed, sample, progress=False)


class SegmentedRollout:
    """``rollout_policy`` collected in segments of ``chunk_steps`` through ``runner``."""

    def __init__(self, chunk_steps: int | None, runner):
        self.chunk_steps, self.runner = chunk_steps, runner

    def __call__(self, env, act, steps, seed, sample, progress=True, desc=None):
        from sim_bridge.data.locomotion_rollout import RolloutStats, rollout_policy
        from sim_bridge.data.segments import join_arrays, segment_plan, segment_seed
        from rgg_ros.tasks.locomotion_spec import normalized_score

        plan = segment_plan(steps, self.chunk_steps)
        if len(plan) == 1 and self.runner.serial:
            return rollout_policy(env, act, steps, seed, sample, progress, desc)
        jobs = [(env, act, n, segment_seed(seed, i), sample) for i, n in plan]
        parts = self.runner.map(_rollout_segment, jobs, desc=desc or f"rollout {env}", unit="step",
                                weights=[n for _, n in plan], progress=progress)
        stats = [s for _, s in parts]
        episodes = sum(s.episodes for s in stats)
        total = sum(s.return_mean * s.episodes for s in stats if s.episodes)
        mean = total / episodes if episodes else float("nan")
        score = float(normalized_score(env, mean)) if episodes else float("nan")
        return join_arrays([a for a, _ in parts]), RolloutStats(
            steps, episodes, mean, score, sum(s.falls for s in stats), sum(s.seconds for s in stats))


def check_chunk_steps(args) -> None:
    if args.chunk_steps is not None and (args.chunk_steps < 1 or not math.isfinite(args.chunk_steps)):
        raise ValueError(f"--chunk-steps must be >= 1, got {args.chunk_steps}")


def _stacking_chunk(_ctx, job):
    from sim_bridge.data.stacking_datasets import collect_chunk

    run, index = job
    return collect_chunk(run, index)


def stacking_chunk_mapper(runner, progress: bool = True):
    """``generate_stacking_dataset``'s ``map_chunks`` on ``runner``'s workers (None when serial:
    the collector then keeps one simulator for every chunk)."""
    if runner.serial:
        return None

    def map_chunks(run, indices, on_chunk):
        runner.map(_stacking_chunk, [(run, i) for i in indices], desc="collect kuka-stacking",
                   on_result=lambda k, arrays: on_chunk(indices[k], arrays), progress=progress)

    return map_chunks
