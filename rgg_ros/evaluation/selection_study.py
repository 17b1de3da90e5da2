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
"""
from __future__ import annotations

import numpy as np
import torch

from rgg_ros.guidance.sample_quality import auroc, within_task_auroc


def selection_rates(criteria: dict[str, np.ndarray], artifact: np.ndarray) -> dict:
    """Per criterion: artifact rate of the kept candidate and both AUROCs; plus first and oracle."""
    n = len(artifact)
    mixed = artifact.any(axis=1) & ~artifact.all(axis=1)
    out = {"first": {"artifact_rate": float(artifact[:, 0].mean())},
           "oracle": {"artifact_rate": float(artifact.all(axis=1).mean())},
           "random": {"artifact_rate": float(artifact.mean())}}
    pooled_ok = artifact.any() and not artifact.all()
    for name, badness in criteria.items():
        kept = badness.argmin(axis=1)
        out[name] = {"artifact_rate": float(artifact[np.arange(n), kept].mean()),
                     "within_task_auroc": within_task_auroc(badness, artifact),
                     "pooled_auroc": auroc(badness.ravel(), artifact.ravel()) if pooled_ok else None}
    return out | {"_tasks": {"n": n, "mixed": int(mixed.sum()), "all_artifact": int(artifact.all(axis=1).sum()),
                             "all_clean": int((~artifact).all(axis=1).sum())}}


def candidates_for_tasks(planner, starts: np.ndarray, goals: np.ndarray, n_candidates: int, seed: int,
                         batch_tasks: int = 25) -> tuple[torch.Tensor, np.ndarray]:
    """Unguided candidates (tasks, M, K, C) normalized and their wall crossings (tasks, M, K-1)."""
    xs = []
    gen = torch.Generator().manual_seed(int(seed))
    for s in range(0, len(starts), batch_tasks):
        st = np.stack([planner.check_start(v) for v in starts[s:s + batch_tasks]])
        gl = np.stack([planner.check_goal(v) for v in goals[s:s + batch_tasks]])
        cond = planner.conditions(np.repeat(st, n_candidates, 0), np.repeat(gl, n_candidates, 0))
        x, _ = planner.sample_normalized(cond, len(st) * n_candidates, gen)
        xs.append(x.reshape(len(st), n_candidates, *x.shape[1:]))
    x = torch.cat(xs)
    world = planner.normalizer.unnormalize(x.numpy()).astype(np.float64)
    crossings = planner.geometry.segment_hits_wall(world[..., :-1, :2], world[..., 1:, :2])
    return x, crossings
