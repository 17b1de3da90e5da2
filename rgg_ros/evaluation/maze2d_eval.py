"""The paper's Maze2D protocol: plan once at the episode start, follow the plan open loop with
Diffuser's controller until the time limit, score the return.

Per episode we also record what a robot cares about: whether the plan crosses a wall (artifact,
by ``segment_hits_wall`` on consecutive knots) and whether the executed ball touched a wall
(MuJoCo contacts). ``strict_walls`` ends an episode at its first wall contact.
Plans are drawn in batches across episodes (much faster than one at a time on a CPU).
"""
from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sim_bridge.controllers.waypoint_tracking import diffuser_action, waypoint_at
from sim_bridge.controllers.rollout import mean_se
from sim_bridge.envs.maze2d import Maze2DEnv

REFERENCE_FILE = Path(__file__).resolve().parents[2] / "sim_bridge" / "envs" / "reference_returns.json"


@dataclass
class EvalConfig:
    env: str
    episodes: int = 200
    seed: int = 0
    multi_task: bool = False
    strict_walls: bool = False
    batch_size: int = 50       # plans drawn together
    n_samples: int = 1


def own_references(env: str, multi_task: bool) -> dict | None:
    """Our random / expert returns (``rgg reference``) for own-normalized scores, if measured."""
    if not REFERENCE_FILE.is_file():
        return None
    table = json.loads(REFERENCE_FILE.read_text()).get("multi2d" if multi_task else "single", {})
    row = table.get(env)
    return None if row is None else {"random": row["random"]["return"]["mean"],
                                      "expert": row["expert"]["return"]["mean"]}


def episode_starts_goals(env: Maze2DEnv, cfg: EvalConfig):
    """Episode i draws its start and goal from seed cfg.seed + i (the same for every method)."""
    pairs = [env.sample_start_goal(np.random.default_rng(cfg.seed + i)) for i in range(cfg.episodes)]
    return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])


@dataclass
class Rollout:
    episode_return: float   # the paper's protocol: run to the time limit
    strict_return: float    # strict walls: the reward collected before the first wall contact
    contact_step: int       # first step touching a wall, -1 if none
    xy: np.ndarray          # executed positions


def run_plan(env: Maze2DEnv, start, goal, waypoints, strict_walls: bool = False) -> Rollout:
    """Execute one plan with Diffuser's controller. One rollout gives both protocols' returns;
    ``strict_walls`` only stops the simulation at the first contact (nothing after it counts)."""
    obs = env.reset(start=start, goal=goal)
    xy = [obs[:2].copy()]
    ret, strict_ret, contact_step = 0.0, 0.0, -1
    for t in range(env.episode_steps):
        r = env.step(diffuser_action(obs, waypoint_at(waypoints, t)))
        obs = r.observation
        xy.append(obs[:2].copy())
        if r.wall_contact and contact_step < 0:
            contact_step = t
            if strict_walls:
                break
        ret += r.reward
        strict_ret += r.reward if contact_step < 0 else 0.0
    return Rollout(ret, strict_ret, contact_step, np.array(xy))


def evaluate(planner, cfg: EvalConfig, progress: bool = True, keep_paths: int = 0) -> dict:
    env = Maze2DEnv(cfg.env, multi_task=cfg.multi_task)
    starts, goals = episode_starts_goals(env, cfg)
    refs = own_references(cfg.env, cfg.multi_task)
    episodes, drawn = [], []
    bar = tqdm(total=cfg.episodes, desc=f"eval {getattr(planner, 'method', 'planner')} {cfg.env}",
               disable=not progress, unit="ep")
    for b in range(0, cfg.episodes, cfg.batch_size):
        sl = slice(b, min(b + cfg.batch_size, cfg.episodes))
        plans = planner.plan_batch(starts[sl], goals[sl], seed=cfg.seed * 1_000_003 + b, n_samples=cfg.n_samples)
        for j, plan in enumerate(plans):
            i = b + j
            roll = run_plan(env, starts[i], goals[i], plan.waypoints)
            ret = roll.strict_return if cfg.strict_walls else roll.episode_return
            crossings = plan.wall_crossings
            inflated = env.geometry.plan_crossings(plan.states, env.geometry.ball_radius)
            episodes.append({
                "episode": i, "seed": cfg.seed + i,
                "start": starts[i].round(4).tolist(), "goal": goals[i].round(4).tolist(),
                "return": ret, "score": env.normalized_score(ret),
                "score_paper": env.normalized_score(roll.episode_return),
                "score_strict": env.normalized_score(roll.strict_return),
                "own_score": None if refs is None else 100 * (ret - refs["random"]) / (refs["expert"] - refs["random"]),
                "success": ret > 0, "artifact": bool(crossings.any()), "wall_crossings": int(crossings.sum()),
                "artifact_inflated": bool(inflated.any()),
                "wall_contact": roll.contact_step >= 0, "contact_step": roll.contact_step,
                "path_cells": env.geometry.path_length_cells(starts[i][:2], goals[i]),
                "latency_ms": plan.timings.get("per_plan_ms"),
                "predicted_gap": plan.predicted_gap,
            })
            if len(drawn) < keep_paths:
                drawn.append({"plan": plan.states[:, :2], "crossings": crossings, "executed": roll.xy,
                              "attribution": plan.attribution})
            bar.update(1)
    bar.close()
    env.close()
    return summarize(cfg, planner, episodes, refs) | ({"_drawn": drawn} if keep_paths else {})


def summarize(cfg: EvalConfig, planner, episodes: list[dict], refs) -> dict:
    score_m, score_se = mean_se([e["score"] for e in episodes])
    paper_m, paper_se = mean_se([e["score_paper"] for e in episodes])
    strict_m, strict_se = mean_se([e["score_strict"] for e in episodes])
    lat = np.array([e["latency_ms"] or 0.0 for e in episodes])
    out = {
        "env": cfg.env, "planner": getattr(planner, "method", "planner"), "episodes": len(episodes),
        "seed": cfg.seed, "multi_task": cfg.multi_task, "strict_walls": cfg.strict_walls,
        "bundle": getattr(planner, "bundle_id", None),
        "sampler": asdict(planner.sampler) if hasattr(planner, "sampler") else None,
        "guidance": planner.guidance.to_dict() if getattr(planner, "guide", None) is not None else None,
        "gap_bundle": getattr(planner, "gap_bundle_id", None),
        "score": {"mean": score_m, "se": score_se},
        "score_paper_protocol": {"mean": paper_m, "se": paper_se},
        "score_strict_walls": {"mean": strict_m, "se": strict_se},
        "own_score": None,
        "success_rate": float(np.mean([e["success"] for e in episodes])),
        "artifact_rate": float(np.mean([e["artifact"] for e in episodes])),
        "artifact_rate_inflated": float(np.mean([e["artifact_inflated"] for e in episodes])),
        "collision_rate": float(np.mean([e["wall_contact"] for e in episodes])),
        "latency_ms": {"p50": float(np.percentile(lat, 50)), "p95": float(np.percentile(lat, 95)),
                       "note": f"per plan, amortized over batches of {cfg.batch_size}"},
        "config": asdict(cfg),
        "per_episode": episodes,
    }
    if refs is not None:
        m, se = mean_se([e["own_score"] for e in episodes])
        out["own_score"] = {"mean": m, "se": se, "references": refs}
    return out
