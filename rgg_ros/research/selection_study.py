"""Which criterion picks a feasible plan among a task's candidates? (RGG's selection step, isolated.)

RGG samples several candidates for one start and goal and keeps the one with the lowest
predicted gap. That needs the criterion to rank candidates *of the same task*, which a high
AUROC over plans of many tasks does not imply: hard tasks have large gaps whatever the plan.
For the same unguided Diffuser candidates this scores every criterion by
- the artifact rate of the candidate it keeps (beside the first candidate: Diffuser, and the
  oracle: a clean candidate whenever the task has one),
- the within-task AUROC: over pairs (artifact, clean) of candidates of one task, how often the
  artifact is ranked worse (ties count half),
- the pooled AUROC over all candidates, as `rgg gaps` measures it.
``guidance_effect`` then sets guided candidates (same tasks, same noise) beside the unguided
ones, separating what RGG's gradient does to the candidates from what its selection does.
"""
from __future__ import annotations

import numpy as np
import torch

from rgg_ros.guidance.sample_quality import auroc, within_task_auroc


def selection_rates(criteria: dict[str, np.ndarray], artifact: np.ndarray,
                    measures: dict[str, np.ndarray] | None = None) -> dict:
    """Per criterion: artifact rate of the kept candidate and both AUROCs; plus first and oracle.

    ``measures``, optional: more per-candidate quantities (tasks, M), e.g. ``arrival``
    (``arrival_fraction``: a criterion that prefers slow plans gives away score, as the reward
    counts steps at the goal), ``length`` or a crossing with the ball's radius; the mean over
    the kept candidates is reported as ``kept_<name>`` (for random: over all candidates).
    """
    n = len(artifact)
    rows = np.arange(n)
    measures = measures or {}
    mixed = artifact.any(axis=1) & ~artifact.all(axis=1)

    def kept_measures(kept) -> dict:
        return {f"kept_{k}": float(v[rows, kept].mean()) for k, v in measures.items()}

    out = {"first": {"artifact_rate": float(artifact[:, 0].mean())} | kept_measures(np.zeros(n, dtype=int)),
           "oracle": {"artifact_rate": float(artifact.all(axis=1).mean())},
           "random": {"artifact_rate": float(artifact.mean())}
           | {f"kept_{k}": float(v.mean()) for k, v in measures.items()}}
    pooled_ok = artifact.any() and not artifact.all()
    for name, badness in criteria.items():
        kept = badness.argmin(axis=1)
        out[name] = {"artifact_rate": float(artifact[rows, kept].mean()),
                     "within_task_auroc": within_task_auroc(badness, artifact),
                     "pooled_auroc": auroc(badness.ravel(), artifact.ravel()) if pooled_ok else None} | kept_measures(kept)
    return out | {"_tasks": {"n": n, "mixed": int(mixed.sum()), "all_artifact": int(artifact.all(axis=1).sum()),
                             "all_clean": int((~artifact).all(axis=1).sum())}}


def candidates_for_tasks(planner, starts: np.ndarray, goals: np.ndarray, n_candidates: int, seed: int,
                         batch_tasks: int = 25, guide=None) -> tuple[torch.Tensor, np.ndarray]:
    """Candidates (tasks, M, K, C) normalized and their wall crossings (tasks, M, K-1); unguided
    unless a ``guide`` (e.g. a guided planner's ``planner.guide``) is given."""
    xs = []
    gen = torch.Generator().manual_seed(int(seed))
    for s in range(0, len(starts), batch_tasks):
        st = np.stack([planner.check_start(v) for v in starts[s:s + batch_tasks]])
        gl = np.stack([planner.check_goal(v) for v in goals[s:s + batch_tasks]])
        cond = planner.conditions(np.repeat(st, n_candidates, 0), np.repeat(gl, n_candidates, 0))
        x, _ = planner.sample_normalized(cond, len(st) * n_candidates, gen, guide=guide)
        xs.append(x.reshape(len(st), n_candidates, *x.shape[1:]))
    x = torch.cat(xs)
    world = planner.normalizer.unnormalize(x.numpy()).astype(np.float64)
    crossings = planner.domain.geometry.plan_crossings(world)
    return x, crossings


def arrival_fraction(world: np.ndarray, goals: np.ndarray, radius: float) -> np.ndarray:
    """Index of the first knot within ``radius`` of the goal over the knot count (1: never), (...,).

    world (..., K, >=2) plans, goals (..., 2) broadcast against them (e.g. (tasks, 1, 2)).
    """
    near = np.linalg.norm(world[..., :2] - goals[..., None, :2], axis=-1) <= radius
    knots = world.shape[-2]
    return np.where(near.any(-1), near.argmax(-1), knots) / knots


def path_lengths(world: np.ndarray) -> np.ndarray:
    """Length of each plan's polyline in world units, (...,) for plans (..., K, >=2)."""
    return np.linalg.norm(np.diff(world[..., :2], axis=-2), axis=-1).sum(-1)


def guidance_effect(unguided: dict, guided: dict) -> dict:
    """Candidates drawn with and without guidance from the same noise, side by side.

    Each side: ``artifact`` (tasks, M) bool, ``predicted_gap`` (tasks, M), ``length`` (tasks, M).
    Returns per side the candidates' artifact rate, mean predicted gap and mean length, the
    artifact rate of the candidate with the lowest predicted gap (RGG's pick), and the flips:
    candidates that guidance turned from clean into crossing and back.
    """
    out = {}
    for name, side in (("unguided", unguided), ("guided", guided)):
        n = len(side["artifact"])
        kept = side["predicted_gap"].argmin(axis=1)
        out[name] = {"candidate_artifact_rate": float(side["artifact"].mean()),
                     "mean_predicted_gap": float(side["predicted_gap"].mean()),
                     "mean_length": float(side["length"].mean()),
                     "kept_artifact_rate": float(side["artifact"][np.arange(n), kept].mean())}
    a, b = unguided["artifact"], guided["artifact"]
    return out | {"flips": {"clean_to_artifact": float((~a & b).mean()), "artifact_to_clean": float((a & ~b).mean())}}
