"""The artifact-detection study behind ``rgg gaps`` (paper Fig. 2 and the top-K figure), as functions.

Plans are Diffuser samples from dataset start/goal pairs; a plan is an artifact when a knot-to-knot
transition crosses a wall (``segment_hits_wall``, the paper's definition for validation). Each
metric is turned into a *badness* (higher = more likely an artifact): the restoration gap, the
rarity score and the k-NN distance as they are, the realism score negated (the paper's "negative
realism"). Executing every plan once in the simulator scores the top-K% plans of each metric.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch
from tqdm import tqdm

from rgg_ros.diffuser_model import inpainting_conditions
from rgg_ros.guidance import ranking
from rgg_ros.guidance.restoration_gap import GapConfig, restoration_gap
from rgg_ros.guidance.sample_quality import QualityConfig, RealManifold, auroc_with_ci, badness, window_features
from rgg_ros.tasks.waypoint_tracking import interpolate_waypoints

PLAN_BATCH = 250                    # plans sampled per denoise call (bounds memory at 96 knots)
TOP_K_PERCENTS = tuple(range(10, 101, 10))
# Every metric enters as its badness (sample_quality.badness: realism negated). path_cells (grid
# shortest path from start to goal) is no detector: it shows how much of a metric's ranking is
# just trip length, which the score of an executed plan depends on too
METRIC_LABELS = {"restoration_gap": "restoration gap", "realism": "negative realism",
                 "rarity": "rarity", "knn_distance": "k-NN distance", "path_cells": "path length (cells)"}


@dataclass
class StudyPlans:
    """Diffuser plans with their artifact labels."""

    starts: np.ndarray       # (N, 4) world
    goals: np.ndarray        # (N, 2) world
    normalized: torch.Tensor  # (N, K, C) the model's units, as the gap sees them
    world: np.ndarray        # (N, K, 4)
    crossings: np.ndarray    # (N, K-1) transitions through a wall
    plans_per_s: float | None = None  # sampling throughput (None when loaded from a file)

    @property
    def artifact(self) -> np.ndarray:
        return self.crossings.any(axis=1)


def dataset_start_goal_pairs(arrays: dict, geometry, n: int, rng: np.random.Generator):
    """Start = a recorded state, goal = a recorded expert goal, rows drawn uniformly (the rule of
    rgg_ros.guidance.labelling, so these plans match the gap predictor's training plans).
    A start the planner would refuse (in a wall at radius 0) is redrawn."""
    obs, goals = arrays["observations"], arrays["infos/goal"]
    starts = np.empty((0, 4))
    while len(starts) < n:
        cand = obs[rng.integers(0, len(obs), n - len(starts))].astype(np.float64)
        starts = np.concatenate([starts, cand[~geometry.in_wall(cand[:, :2], radius=0.0)]])
    return starts, goals[rng.integers(0, len(goals), n)].astype(np.float64)


def conditions_of(x: torch.Tensor, action_dim: int = 0) -> dict[int, torch.Tensor]:
    """The inpainting conditions a plan was drawn with: the observations of its first and last
    knot (inpainting keeps them exactly)."""
    return {k: v.clone() for k, v in inpainting_conditions(x, action_dim).items()}


def generate_plans(planner, starts: np.ndarray, goals: np.ndarray, seed: int,
                   progress: bool = False) -> StudyPlans:
    """One plan per pair with the planner's sampler, in batches (as Planner.plan_batch samples)."""
    gen = torch.Generator().manual_seed(int(seed))
    at_rest = np.concatenate([goals[:, :2], np.zeros((len(goals), 2))], axis=1)  # Diffuser's goal
    out = []
    t0 = time.perf_counter()
    for b in tqdm(range(0, len(starts), PLAN_BATCH), desc="plan", unit="batch", disable=not progress):
        sl = slice(b, b + PLAN_BATCH)
        cond = planner.conditions(starts[sl], at_rest[sl])
        x, _ = planner.sample_normalized(cond, len(starts[sl]), gen)
        out.append(x)
    seconds = time.perf_counter() - t0
    x = torch.cat(out)
    world = planner.normalizer.unnormalize(x.numpy()).astype(np.float64)
    crossings = planner.domain.geometry.plan_crossings(world)
    return StudyPlans(starts, goals[:, :2], x, world, crossings, len(starts) / seconds)


def slice_plans(plans: StudyPlans, a: int, b: int) -> StudyPlans:
    """Plans [a, b) (a chunk of plans loaded from a file)."""
    return StudyPlans(plans.starts[a:b], plans.goals[a:b], plans.normalized[a:b], plans.world[a:b],
                      plans.crossings[a:b], plans.plans_per_s)


def concat_plans(parts: list[StudyPlans]) -> StudyPlans:
    """Chunks of plans joined in order (their sampling throughput is the caller's to measure)."""
    return StudyPlans(np.concatenate([p.starts for p in parts]), np.concatenate([p.goals for p in parts]),
                      torch.cat([p.normalized for p in parts]), np.concatenate([p.world for p in parts]),
                      np.concatenate([p.crossings for p in parts]), None)


def save_plans(path, plans: StudyPlans, **extra: np.ndarray) -> None:
    """The plans (normalized and world), their labels and any per-plan arrays, as a plain .npz."""
    np.savez(path, normalized=plans.normalized.numpy(), world=plans.world, starts=plans.starts,
             goals=plans.goals, artifact=plans.artifact, wall_crossings=plans.crossings, **extra)


def load_plans(path) -> StudyPlans:
    """Plans written by ``save_plans`` (``rgg gaps --save-plans``)."""
    with np.load(path, allow_pickle=False) as f:
        missing = {"normalized", "world", "starts", "goals", "wall_crossings"} - set(f.files)
        if missing:
            raise ValueError(f"{path}: not a plans file of `rgg gaps --save-plans` (missing {sorted(missing)})")
        return StudyPlans(f["starts"], f["goals"], torch.from_numpy(f["normalized"]), f["world"],
                          f["wall_crossings"].astype(bool))


def compute_gaps(planner, x: torch.Tensor, cfg: GapConfig, seed: int, progress: bool = False):
    """Restoration gaps of normalized plans, and plans/s."""
    t0 = time.perf_counter()
    cond = conditions_of(x, planner.config.action_dim)
    gaps = restoration_gap(planner.diffusion, x, cond, cfg, torch.Generator().manual_seed(int(seed)),
                           normalizer=planner.normalizer, progress=progress)
    return gaps.numpy().astype(np.float64), len(x) / (time.perf_counter() - t0)


def fit_real_manifold(planner, arrays: dict, cfg: QualityConfig, progress: bool = False) -> RealManifold:
    """k-NN hyperspheres of up to cfg.n_real real windows, shaped like the planner's plans."""
    c = planner.config
    return ranking.fit_real_manifold(arrays, c.knots, c.stride, planner.normalizer, cfg, progress,
                                     sampler=planner.domain.training_windows(arrays, c), action_dim=c.action_dim)


def quality_scores(manifold: RealManifold, x: torch.Tensor, action_dim: int = 0):
    """realism / rarity / k-NN distance of normalized plans, and plans/s."""
    t0 = time.perf_counter()
    scores = manifold.scores(window_features(x[..., action_dim:], manifold.cfg.features))
    return scores, len(x) / (time.perf_counter() - t0)


def execute_plans(env_name: str, plans: StudyPlans, stride: int, progress: bool = False) -> dict:
    """Run every plan once with Diffuser's controller (the paper's protocol, walls not strict)."""
    from rgg_ros.domains.maze2d import run_plan
    from sim_bridge.envs.maze2d import Maze2DEnv

    env = Maze2DEnv(env_name, multi_task=True)
    returns, scores, contact = [], [], []
    for i in tqdm(range(len(plans.starts)), desc="execute", unit="plan", disable=not progress):
        roll = run_plan(env, plans.starts[i], plans.goals[i], interpolate_waypoints(plans.world[i], stride))
        returns.append(roll.episode_return)
        scores.append(env.normalized_score(roll.episode_return))
        contact.append(roll.contact_step >= 0)
    env.close()
    return {"return": np.array(returns), "score": np.array(scores), "wall_contact": np.array(contact)}


def path_cells(geometry, plans: StudyPlans) -> np.ndarray:
    """Grid shortest-path length (moves between cells) from each plan's start to its goal."""
    return np.array([geometry.path_length_cells(s[:2], g) for s, g in zip(plans.starts, plans.goals)], dtype=float)


def execution_summary(executed: dict, artifact: np.ndarray, metrics: dict[str, np.ndarray]) -> dict:
    """Scores of executed plans overall, by label, and kept within the top-K% of each metric."""
    def mean_or_none(mask):
        return float(executed["score"][mask].mean()) if mask.any() else None

    contact = executed["wall_contact"].astype(float)
    return {
        "execution": {"score_mean": float(executed["score"].mean()), "score_normal": mean_or_none(~artifact),
                      "score_artifact": mean_or_none(artifact), "wall_contact_rate": float(contact.mean())},
        "top_k": {"k_percent": list(TOP_K_PERCENTS)} | {
            m: top_k_curve(badness(m, v), executed["score"]) for m, v in metrics.items()},
        "top_k_wall_contact": {m: top_k_curve(badness(m, v), contact) for m, v in metrics.items()},
    }


def detection_aurocs(metrics: dict[str, np.ndarray], artifact: np.ndarray, n_boot: int = 1000,
                     seed: int = 0) -> dict:
    """AUROC (+ bootstrap 95% interval) of each metric's badness for detecting artifacts."""
    if artifact.all() or not artifact.any():
        return {m: None for m in metrics}
    return {m: auroc_with_ci(badness(m, v), artifact, n_boot, seed) for m, v in metrics.items()}


def top_k_curve(bad: np.ndarray, performance: np.ndarray, k_percents=TOP_K_PERCENTS) -> list[float]:
    """Mean performance of the K% plans with the lowest badness, for each K."""
    order = np.argsort(bad, kind="stable")
    n = len(bad)
    return [float(np.mean(performance[order[:max(1, int(round(k / 100 * n)))]])) for k in k_percents]
