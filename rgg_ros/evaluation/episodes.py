"""Evaluation of a planner with its domain's episode protocol.

Episode i draws its task from seed + i (the same for every method). Open-loop domains (Maze2D):
plans are drawn in batches across episodes (much faster than one at a time on a CPU), and the
domain executes each plan and records what a robot cares about beside the score: whether the
plan is infeasible (artifact) and whether execution touched a wall. ``strict`` ends an episode at
its first wall contact. With ``max_replans`` > 0, a plan whose gap exceeds b is drawn again
(``rgg_ros.rejection``). Closed-loop domains (locomotion) run every episode themselves, calling
the planner at every control step, and record the fall rate and the plans' dynamic error.
Episodes run in batches of ``batch_size`` (closed loop: in lockstep); a batch depends only on the
seed and its first episode, so batches may run on other processes (``runner``) with the same results.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from rgg_ros.rejection import accepts, plan_with_rejection
from sim_bridge.controllers.rollout import mean_se

# Boolean per-episode keys averaged into rates, when the domain records them
RATES = {"success_rate": "success", "artifact_rate": "artifact", "artifact_rate_inflated": "artifact_inflated",
         "collision_rate": "wall_contact", "rejected_rate": "rejected", "fall_rate": "fell",
         # block stacking's artifact kinds (rgg_ros.domains.stacking_checks)
         "joint_limit_rate": "joint_limit", "arm_collision_rate": "arm_collision",
         "block_overlap_rate": "block_overlap", "block_drift_rate": "block_drift", "grasp_reach_rate": "grasp_reach"}
SCORES = {"score": "score", "score_paper_protocol": "score_paper", "score_strict_walls": "score_strict"}
# Per-episode numbers of closed-loop domains, summarized as mean +- SE where every episode has one
MEANS = {"dynamic_error": "dynamic_error", "infeasible_plan_rate": "infeasible_plan_rate",
         "clipped_plan_rate": "clipped_plan_rate", "steps": "steps",
         "mean_value": "mean_value", "tower_height": "tower_height", "correct_pairs": "correct_pairs"}


@dataclass
class EvalConfig:
    env: str
    episodes: int = 200
    seed: int = 0
    multi_task: bool = False
    strict_walls: bool = False
    batch_size: int = 50       # plans drawn together
    n_samples: int = 1
    max_steps: int | None = None   # closed loop: end episodes here (None: the domain's time limit)


def batch_seed(cfg: EvalConfig, first_episode: int) -> int:
    return cfg.seed * 1_000_003 + first_episode


def draw_plans(planner, tasks, cfg: EvalConfig, first: int) -> tuple[list, list[int], list[float]]:
    """Plans for a batch of tasks; with rejection on, each plan above b is drawn again on its own
    (``plan_with_rejection``), keeping the lowest-gap one."""
    starts = np.array([t.start for t in tasks])
    goals = np.array([t.goal for t in tasks])
    seed = batch_seed(cfg, first)
    plans = planner.plan_batch(starts, goals, seed=seed, n_samples=cfg.n_samples)
    attempts, replan_ms = [1] * len(plans), [0.0] * len(plans)
    max_replans = planner.planner_config.selection.max_replans
    if max_replans == 0:
        return plans, attempts, replan_ms
    for j, first_plan in enumerate(plans):
        def draw(s, j=j, first_plan=first_plan):
            return first_plan if s == seed + j else planner.plan(starts[j], goals[j], seed=s, n_samples=cfg.n_samples)

        outcome = plan_with_rejection(draw, seed + j, planner.gap_threshold, max_replans)
        plans[j], attempts[j], replan_ms[j] = outcome.plan, outcome.attempts, outcome.replan_ms
    return plans, attempts, replan_ms


class EpisodeContext:
    """What a batch of episodes runs with: the planner, the config, the own-score references and
    (opened on first use, one per process) the domain's simulator."""

    def __init__(self, planner, cfg: EvalConfig, keep_paths: int = 0):
        self.planner, self.cfg, self.keep_paths = planner, cfg, keep_paths
        domain = planner.domain
        self.tasks = domain.episode_tasks(cfg.seed, cfg.episodes, cfg.multi_task)
        self.refs = None if domain.closed_loop or not hasattr(domain, "own_references") else \
            domain.own_references(cfg.multi_task)
        self._sim = None

    @property
    def sim(self):
        if self._sim is None:
            self._sim = self.planner.domain.open_simulator(self.cfg.multi_task)
        return self._sim

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
            self._sim = None


def batch_starts(cfg: EvalConfig) -> list[int]:
    """The first episode of every batch: the chunks of an evaluation (episode i's task and a
    batch's plan seed depend only on the seed and the episode index)."""
    return list(range(0, cfg.episodes, cfg.batch_size))


def closed_loop_batch(ctx: EpisodeContext, first: int) -> list[dict]:
    """One batch of closed-loop episodes, run in lockstep by the domain."""
    cfg, planner = ctx.cfg, ctx.planner
    tasks = ctx.tasks[first:first + cfg.batch_size]
    limit = {} if cfg.max_steps is None else {"max_steps": cfg.max_steps}
    records = planner.domain.run_closed_loop(planner, tasks, cfg.seed, **limit)
    return [{"episode": t.index, "seed": t.seed, **rec, "latency_ms": rec.get("plan_ms")}
            for t, rec in zip(tasks, records)]


def open_loop_batch(ctx: EpisodeContext, first: int) -> list[dict]:
    """One batch of open-loop episodes: plans drawn together, then each executed; the first
    ``keep_paths`` episodes carry what the figure draws (``_drawn``)."""
    cfg, planner, domain, refs = ctx.cfg, ctx.planner, ctx.planner.domain, ctx.refs
    b = planner.gap_threshold if planner.planner_config.selection.max_replans else None
    batch = ctx.tasks[first:first + cfg.batch_size]
    plans, attempts, replan_ms = draw_plans(planner, batch, cfg, first)
    first_plan_ms = plans[0].timings.get("per_plan_ms", 0.0) if plans else 0.0
    out = []
    for task, plan, n_attempts, extra_ms in zip(batch, plans, attempts, replan_ms):
        rec = domain.run_episode(ctx.sim, task, plan, cfg.strict_walls)
        executed = rec.pop("_executed", None)
        rec = {"episode": task.index, "seed": task.seed, "start": np.round(task.start, 4).tolist(),
               "goal": np.round(task.goal, 4).tolist(), **rec}
        rec["own_score"] = (None if refs is None else
                            100 * (rec["return"] - refs["random"]) / (refs["expert"] - refs["random"]))
        # the batch's amortized time per plan, plus this episode's replans
        rec["latency_ms"] = (first_plan_ms + extra_ms) if b is not None else plan.timings.get("per_plan_ms")
        rec["predicted_gap"] = plan.predicted_gap
        if b is not None:
            rec["attempts"] = n_attempts
            rec["rejected"] = not accepts(plan.gap, b)
        if task.index < ctx.keep_paths:
            rec["_drawn"] = {"plan": plan.states[:, :2], "crossings": plan.infeasible, "executed": executed,
                             "attribution": plan.attribution}
        out.append(rec)
    return out


def evaluate(planner, cfg: EvalConfig, progress: bool = True, keep_paths: int = 0, runner=None) -> dict:
    """Every episode, in batches of ``cfg.batch_size`` (the chunks ``runner`` may hand to Ray
    workers: ``rgg eval --workers N``); the results are the same however the batches are run."""
    from rgg_ros.scale.ray_chunks import ChunkRunner

    runner = runner or ChunkRunner()
    domain = planner.domain
    ctx = EpisodeContext(planner, cfg, keep_paths)
    firsts = batch_starts(cfg)
    work = closed_loop_batch if domain.closed_loop else open_loop_batch
    try:
        batches = runner.map(work, firsts, context=ctx, desc=f"eval {planner.method} {cfg.env}", unit="ep",
                             weights=[min(cfg.batch_size, cfg.episodes - f) for f in firsts], progress=progress)
    finally:
        ctx.close()
    episodes = [rec for batch in batches for rec in batch]
    drawn = [rec.pop("_drawn") for rec in episodes if "_drawn" in rec]
    out = summarize(cfg, planner, episodes, ctx.refs)
    if domain.closed_loop:
        out["latency_ms"]["note"] = (f"per control step: one batch of plans for up to {cfg.batch_size} episodes "
                                     f"running in lockstep, {planner.n_samples} candidates each (median over steps)")
        scale = getattr(domain, "dynamics", None)
        if scale is not None:
            out["dynamics_check"] = scale.to_dict()
    return out | ({"_drawn": drawn} if keep_paths else {})


def summarize(cfg: EvalConfig, planner, episodes: list[dict], refs) -> dict:
    lat = np.array([e["latency_ms"] or 0.0 for e in episodes])
    pc = planner.planner_config
    out = {
        "env": cfg.env, "planner": planner.method, "episodes": len(episodes),
        "seed": cfg.seed, "multi_task": cfg.multi_task, "strict_walls": cfg.strict_walls,
        "bundle": planner.bundle_id,
        "sampler": asdict(pc.sampler),
        "guidance": asdict(pc.guidance) if planner.guide is not None else None,
        "selection": asdict(pc.selection),
        "gap_bundle": planner.gap_bundle_id,
        **({"value_bundle": planner.value_bundle_id} if getattr(planner, "value_bundle_id", None) else {}),
        "gap_threshold": planner.gap_threshold if pc.selection.max_replans else None,
        # how the networks ran (results recorded before the fast mode existed ran eagerly)
        "inference": getattr(planner, "inference", "eager"),
        # off the CPU the device is recorded (CPU results, all those before devices, have no key)
        **({"device": str(planner.device)} if getattr(planner, "device", None) is not None
           and planner.device.type != "cpu" else {}),
    }
    for key, field_name in SCORES.items():
        if episodes and field_name not in episodes[0]:
            continue   # a protocol this domain does not have (strict walls in locomotion)
        m, se = mean_se([e[field_name] for e in episodes])
        out[key] = {"mean": m, "se": se}
    for key, field_name in MEANS.items():
        values = [e.get(field_name) for e in episodes]
        if values and all(v is not None for v in values):
            m, se = mean_se(values)
            out[key] = {"mean": m, "se": se}
    out["own_score"] = None
    for key, field_name in RATES.items():
        if episodes and field_name in episodes[0]:
            out[key] = float(np.mean([e[field_name] for e in episodes]))
    if episodes and "attempts" in episodes[0]:
        out["mean_attempts"] = float(np.mean([e["attempts"] for e in episodes]))
    out["latency_ms"] = {"p50": float(np.percentile(lat, 50)), "p95": float(np.percentile(lat, 95)),
                         "note": f"per plan, amortized over batches of {cfg.batch_size}"
                                 + ("; replans add to it" if pc.selection.max_replans else "")}
    out["config"] = asdict(cfg)
    out["per_episode"] = episodes
    if refs is not None:
        m, se = mean_se([e["own_score"] for e in episodes])
        out["own_score"] = {"mean": m, "se": se, "references": refs}
    return out
