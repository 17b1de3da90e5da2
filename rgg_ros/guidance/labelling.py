"""Synthetic training data for the gap predictor: Diffuser plans labelled with their restoration gap.

Plans are drawn from tasks the domain draws from its dataset (``Domain.labelling_tasks``): Maze2D
pairs a random recorded state with a random recorded expert goal, locomotion takes random recorded
states and plans them with its value-guided Diffuser (RGG's locomotion labels). Each plan is
stored with the distance of every restoration (``gap_distances``, so another reduction over the
same restorations can be read later), whether the domain's check flags it (``artifacts``) and,
where the check measures how wrong a transition is, its worst transition (``worst_errors``). Each
chunk is generated from its own seed and written atomically (temporary file, then rename), so a
killed run loses at most the chunk in progress and a re-run skips every finished chunk; the same
command always produces the same chunks, and a re-run with a larger ``plans`` extends the folder.
A ``runner`` (``rgg_ros.scale.ray_chunks.ChunkRunner``, ``rgg label --workers N``) computes the
chunks on several processes or hosts; this process still writes every chunk and the manifest, so
the folder is byte-for-byte the one a serial run writes (the manifest's per-chunk ``seconds`` aside).

``candidates_per_task`` > 1 draws several plans for each start/goal pair (a "task", recorded per
plan), so a gap predictor can be taught how plans *of one task* differ (``rgg train gap-predictor
--target task_relative``), which is what RGG's selection and guidance need; the paper draws one.

A planner with RGG guidance labels the plans its guidance produces (a named deviation, not in
the paper): a predictor trained only on unguided plans has never seen where its own gradient
takes a plan, and there it can be wrong (``rgg selection --guided-alpha``). ``load_label_sets``
joins such folders with unguided ones for training.
"""
from __future__ import annotations

import json
import os
import time
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from rgg_ros.guidance.restoration_gap import GapConfig, plan_distances, reduce_samples, restore_samples

MANIFEST = "labels.json"


@dataclass
class LabelConfig:
    plans: int = 20_000
    chunk_size: int = 500
    seed: int = 0
    batch_size: int = 100  # plans sampled together
    candidates_per_task: int = 1  # plans per start/goal pair (1: the paper's one plan per pair)

    def __post_init__(self):
        if self.candidates_per_task < 1 or self.chunk_size % self.candidates_per_task:
            raise ValueError(f"candidates_per_task must be >= 1 and divide chunk_size {self.chunk_size}, "
                             f"got {self.candidates_per_task}")


def chunk_path(out_dir: Path, index: int) -> Path:
    return out_dir / f"chunk_{index:05d}.npz"


def _write_atomic_npz(path: Path, **arrays) -> None:
    """An .npz (np.load reads it) whose bytes depend on the arrays only: np.savez stamps each
    member with the time of writing, so the same chunk written twice would differ."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        with zipfile.ZipFile(f, "w", zipfile.ZIP_STORED, allowZip64=True) as z:
            for name, a in arrays.items():
                with z.open(zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0)), "w",
                            force_zip64=True) as member:
                    np.lib.format.write_array(member, np.asanyarray(a), allow_pickle=False)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def guidance_record(planner) -> dict | None:
    """What guided the labelled plans (None: unguided, the paper's Maze2D labels)."""
    if planner.guide is None:
        return None
    record = {"method": planner.method, "gap_bundle_sha256": planner.gap_bundle_id}
    if getattr(planner, "value_bundle_id", None):
        record["value_bundle_sha256"] = planner.value_bundle_id
    return record | asdict(planner.guidance)


def _repeat(a: np.ndarray | None, m: int) -> np.ndarray | None:
    return None if a is None else np.repeat(a, m, axis=0)


def label_chunk(planner, arrays: dict, index: int, cfg: LabelConfig, gap_cfg: GapConfig) -> dict:
    """Plans of chunk ``index`` with their restoration gaps (normalized plans, as G sees them)."""
    rng = np.random.default_rng([cfg.seed, index])
    m = cfg.candidates_per_task
    n_tasks = cfg.chunk_size // m
    domain, a = planner.domain, planner.config.action_dim
    starts, goals = domain.labelling_tasks(arrays, n_tasks, rng)
    starts, goals = _repeat(starts, m), _repeat(goals, m)
    task = np.repeat(index * n_tasks + np.arange(n_tasks), m)
    gen = torch.Generator().manual_seed(int(rng.integers(2**31)))
    parts: dict[str, list] = {"plans": [], "gaps": [], "gap_distances": [], "artifacts": [], "worst_errors": []}
    for b in range(0, cfg.chunk_size, cfg.batch_size):
        sl = slice(b, b + cfg.batch_size)
        cond = planner.conditions(starts[sl], None if goals is None else goals[sl])
        x, _ = planner.sample_normalized(cond, len(starts[sl]), gen, guide=planner.guide)
        restored = restore_samples(planner.diffusion, x, cond, gap_cfg, gen,
                                   guide=planner.guide if gap_cfg.restore_guide == "planner" else None)
        distances = plan_distances(x, restored, gap_cfg, planner.diffusion.action_dim)
        parts["gap_distances"].append(distances.numpy())
        parts["gaps"].append(reduce_samples(distances, gap_cfg.reduction).numpy())
        world = planner.normalizer.unnormalize(x.numpy()).astype(np.float64)
        for plan in world:
            states, actions = plan[:, a:], (plan[:, :a] if a else None)
            flagged, errors = domain.judge_plan(states, actions)
            parts["artifacts"].append(bool(flagged is not None and np.any(flagged)))
            parts["worst_errors"].append(np.nan if errors is None else float(np.max(errors)))
        parts["plans"].append(x.numpy())
    out = {"plans": np.concatenate(parts["plans"]).astype(np.float32),
           "gaps": np.concatenate(parts["gaps"]).astype(np.float32),
           "gap_distances": np.concatenate(parts["gap_distances"]).astype(np.float32),
           "artifacts": np.array(parts["artifacts"], dtype=bool),
           "starts": starts.astype(np.float32), "task": task.astype(np.int64)}
    if goals is not None:
        out["goals"] = goals[:, :goals.shape[1] // 2].astype(np.float32)  # positions, as before (at rest)
    if not np.all(np.isnan(parts["worst_errors"])):
        out["worst_errors"] = np.array(parts["worst_errors"], dtype=np.float32)
    return out


def timed_label_chunk(context: tuple, index: int) -> tuple[dict, float]:
    """``label_chunk`` of ``context`` = (planner, arrays, cfg, gap_cfg), and its seconds (a runner's work)."""
    planner, arrays, cfg, gap_cfg = context
    t0 = time.perf_counter()
    chunk = label_chunk(planner, arrays, index, cfg, gap_cfg)
    return chunk, round(time.perf_counter() - t0, 2)


def label_plans(planner, arrays: dict, data_hash: str, out_dir: str | Path, cfg: LabelConfig,
                gap_cfg: GapConfig, progress: bool = True, runner=None) -> dict:
    """Write (or complete) the chunks of a labelling run; returns the manifest. ``runner``
    (default: this process) computes the missing chunks; each is written here as it arrives."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest = {"bundle_sha256": planner.bundle_id, "data_sha256": data_hash, "label_config": asdict(cfg),
                "gap_config": gap_cfg.to_dict(), "sampler": asdict(planner.sampler),
                "guidance": guidance_record(planner), "chunks": {}}
    mpath = out / MANIFEST
    if mpath.is_file():
        old = json.loads(mpath.read_text())
        # fields added later take their defaults in folders written before them
        old["label_config"] = asdict(LabelConfig()) | old["label_config"]
        # the plan count may grow: chunk i depends only on (seed, i), so a larger run extends a
        # smaller one with exactly the chunks it would have written itself
        old["label_config"]["plans"] = cfg.plans
        old.setdefault("guidance", None)  # folders written before guided labelling are unguided
        old["gap_config"] = gap_config_of(old)
        for key in ("bundle_sha256", "data_sha256", "label_config", "gap_config", "sampler", "guidance"):
            if old[key] != manifest[key]:
                raise ValueError(f"{out}: existing labels were made with another {key} "
                                 f"({old[key]} vs {manifest[key]}); use a new folder")
        manifest["chunks"] = old.get("chunks", {})
    n_chunks = -(-cfg.plans // cfg.chunk_size)
    todo = [i for i in range(n_chunks) if not chunk_path(out, i).is_file()]

    def write(j: int, result: tuple[dict, float]) -> None:
        chunk, seconds = result
        i = todo[j]
        _write_atomic_npz(chunk_path(out, i), **chunk)
        manifest["chunks"][str(i)] = {"seconds": seconds, "artifact_rate": float(chunk["artifacts"].mean()),
                                      "mean_gap": float(chunk["gaps"].mean())}
        # chunks in index order, whatever order the workers finished them in
        manifest["chunks"] = dict(sorted(manifest["chunks"].items(), key=lambda kv: int(kv[0])))
        tmp = mpath.with_name(MANIFEST + ".tmp")
        tmp.write_text(json.dumps(manifest, indent=1))
        os.replace(tmp, mpath)

    if runner is None:
        from rgg_ros.scale.ray_chunks import ChunkRunner

        runner = ChunkRunner()
    runner.map(timed_label_chunk, todo, context=(planner, arrays, cfg, gap_cfg), on_result=write, desc="label",
               unit="plan", weights=[cfg.chunk_size] * len(todo), initial=(n_chunks - len(todo)) * cfg.chunk_size,
               progress=progress)
    return manifest


def gap_config_of(manifest: dict) -> dict:
    """The manifest's gap config with fields added later at their defaults (older folders)."""
    return GapConfig.from_dict(manifest["gap_config"]).to_dict()


def load_labels(out_dir: str | Path) -> tuple[dict, dict]:
    """All finished chunks concatenated, with the manifest; names a broken chunk."""
    out = Path(out_dir)
    mpath = out / MANIFEST
    if not mpath.is_file():
        raise FileNotFoundError(f"{out}: no {MANIFEST}: not a labelling folder (run `rgg label`)")
    manifest = json.loads(mpath.read_text())
    parts: dict[str, list] = {}
    for path in sorted(out.glob("chunk_*.npz")):
        try:
            with np.load(path, allow_pickle=False) as f:
                for k in f.files:
                    parts.setdefault(k, []).append(f[k])
        except Exception as e:  # noqa: BLE001 - a damaged chunk must name itself
            raise ValueError(f"{path}: unreadable label chunk ({e}); delete it and re-run `rgg label`") from None
    if not parts:
        raise ValueError(f"{out}: no finished chunks yet")
    n_chunks = max(len(v) for v in parts.values())
    # a key that older chunks lack ("task") is dropped rather than misaligned
    return {k: np.concatenate(v) for k, v in parts.items() if len(v) == n_chunks}, manifest


# the settings every joined label set must share (the sampler and its guidance may differ)
SHARED_LABEL_KEYS = ("bundle_sha256", "data_sha256", "gap_config")


def load_label_sets(out_dirs) -> tuple[dict, list[dict]]:
    """One or several labelling folders joined: (labels, manifests), labels with ``source`` (the
    folder's index per plan) and task ids made distinct across folders."""
    dirs = [out_dirs] if isinstance(out_dirs, (str, Path)) else list(out_dirs)
    if not dirs:
        raise ValueError("no labelling folder given")
    sets = [load_labels(d) for d in dirs]
    first = sets[0][1]
    for _, m in sets:
        m["gap_config"] = gap_config_of(m)
    for d, (_, m) in zip(dirs[1:], sets[1:]):
        for key in SHARED_LABEL_KEYS:
            if m[key] != first[key]:
                raise ValueError(f"{d}: labelled with another {key} than {dirs[0]} ({m[key]} vs {first[key]}); "
                                 f"label sets can only be joined when they share {SHARED_LABEL_KEYS}")
    keys = set.intersection(*(set(labels) for labels, _ in sets))
    joined = {k: np.concatenate([labels[k] for labels, _ in sets]) for k in sorted(keys)}
    joined["source"] = np.concatenate([np.full(len(labels["gaps"]), i) for i, (labels, _) in enumerate(sets)])
    if "task" in joined:
        offsets = np.cumsum([0] + [int(labels["task"].max()) + 1 for labels, _ in sets[:-1]])
        joined["task"] = joined["task"] + offsets[joined["source"]]
    return joined, [m for _, m in sets]
