"""The learned pair classifier beside the exact goal objective, on the planner's own candidates.

``python -m rgg_ros.research.stacking_pairs_study --pairs B --out R.json`` draws 8 unguided
candidates (DDIM-8, alpha 0) from the first state of each of ``--tasks`` evaluation episodes
(seeds 0..), and for the next goal pair of each (the first of its order not yet stacked) records
whether a candidate's final knot stacks it (``stacked_on``, the task's criterion) beside the exact J
and the classifier's J of that candidate. It reports: how well each J separates candidates that
stack the pair from those that do not (AUROC over all candidates, and within one start), how often
the candidate each J keeps stacks it (beside the first candidate's rate and the best possible),
the norm of each J's gradient at the noise levels the sampler guides at, and the latency of one
plan (8 candidates, one thread) of Diffuser and RGG with either J.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

ENV = "kuka-stacking-conditional"


def candidates_and_truth(planner, tasks, seed: int = 0):
    """(normalized candidates (N, 8, K, C), next pairs (N, 2) lower/upper, done (N,), stacked (N, 8))."""
    from rgg_ros.domains.stacking_goal import next_goal_pair
    from rgg_ros.tasks.stacking_spec import stacked_on

    starts = np.stack([t.start for t in tasks])
    goals = np.stack([t.goal for t in tasks]).astype(int)
    plans = planner.plan_batch(starts, goals, seed=seed, keep_candidates=True)
    world = np.stack([p.candidates for p in plans])                            # (N, 8, K, C)
    lower, upper, done = next_goal_pair(starts, goals, planner.domain.task)
    on = stacked_on(world[:, :, -1])                                           # (N, 8, 4, 4)
    stacked = on[np.arange(len(tasks))[:, None], np.arange(world.shape[1])[None], upper[:, None], lower[:, None]]
    norm = planner.normalizer.normalize(world.astype(np.float32))
    return torch.from_numpy(norm), goals, np.stack([lower, upper], 1), done, stacked


def values_of(value, x: torch.Tensor, goals: np.ndarray, t: int = 0, grad: bool = False):
    n, c = x.shape[:2]
    flat = x.reshape(n * c, *x.shape[2:]).detach().requires_grad_(grad)
    value.bind_goals(np.repeat(goals, c, 0))
    j = value(flat, torch.full((n * c,), t, dtype=torch.long))
    if not grad:
        return j.detach().numpy().reshape(n, c)
    (g,) = torch.autograd.grad(j.sum(), flat)
    return j.detach().numpy().reshape(n, c), g.reshape(x.shape)


def selection_summary(j: np.ndarray, stacked: np.ndarray) -> dict:
    from rgg_ros.guidance.sample_quality import auroc, within_task_auroc

    rows = np.arange(len(j))
    out = {"kept_stacks_pair": float(stacked[rows, j.argmax(1)].mean())}
    if stacked.any() and (~stacked).any():
        out["auroc_all_candidates"] = auroc(j.reshape(-1), stacked.reshape(-1))
        out["auroc_within_start"] = within_task_auroc(-j, ~stacked)
    return out


def gradient_norms(value, diffusion, x0: torch.Tensor, goals: np.ndarray, steps=(63, 54, 45, 36, 27, 18, 9),
                   seed: int = 0) -> dict:
    """Median over candidates of ||grad_x J(x_t, t)|| (knots 1.., the start is inpainted) per t."""
    gen = torch.Generator().manual_seed(seed)
    out = {}
    for t in steps:
        tt = torch.full(x0.shape[:2], t, dtype=torch.long).reshape(-1)
        flat = x0.reshape(-1, *x0.shape[2:])
        x_t = diffusion.schedule.q_sample(flat, tt, torch.randn(flat.shape, generator=gen))
        x_t[:, 0] = flat[:, 0]
        _, g = values_of(value, x_t.reshape(x0.shape), goals, t=t, grad=True)
        out[str(t)] = float(torch.linalg.vector_norm(g[:, :, 1:].reshape(g.shape[0] * g.shape[1], -1), dim=1)
                            .median())
    return out


def latency_ms(planner, task, repeats: int) -> float:
    start, goal = task.start[None], task.goal[None]
    planner.plan_batch(start, goal, seed=0)                 # warm-up
    times = []
    for r in range(repeats):
        t0 = time.perf_counter()
        planner.plan_batch(start, goal, seed=r + 1)
        times.append(1e3 * (time.perf_counter() - t0))
    return float(np.median(times))


def main(argv=None) -> int:
    from rgg_ros.domains import domain_for
    from rgg_ros.domains.stacking_pairs import load_pair_goal_value
    from rgg_ros.planner_factory import make_planner

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bundle", default="rgg_ros/models/kuka-stacking")
    p.add_argument("--pairs", required=True, help="the pair-classifier bundle")
    p.add_argument("--tasks", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--latency-repeats", type=int, default=10)
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    domain = domain_for(ENV)
    tasks = domain.episode_tasks(args.seed, args.tasks)
    unguided = make_planner(args.bundle, domain.planner_defaults("diffuser").with_flat(alpha=0.0), gap_bundle=None,
                            env=ENV)
    exact = unguided.value_function
    learned, learned_id = load_pair_goal_value(args.pairs, unguided_base(args.bundle), unguided.normalizer, domain.task)
    x, goals, pairs, done, stacked = candidates_and_truth(unguided, tasks, seed=args.seed)
    j_exact, j_learned = values_of(exact, x, goals), values_of(learned, x, goals)
    live = ~done
    report = {"bundle": args.bundle, "pairs": args.pairs, "pairs_value_id": learned_id, "tasks": args.tasks,
              "seed": args.seed, "candidates": int(x.shape[1]), "starts_with_pair_left": int(live.sum()),
              "candidates_stacking_the_pair": float(stacked[live].mean()),
              "first_candidate_stacks_pair": float(stacked[live, 0].mean()),
              "any_candidate_stacks_pair": float(stacked[live].any(1).mean()),
              "exact": selection_summary(j_exact[live], stacked[live]),
              "classifier": selection_summary(j_learned[live], stacked[live]),
              "same_candidate_kept": float((j_exact[live].argmax(1) == j_learned[live].argmax(1)).mean())}
    diffusion = unguided.diffusion
    report["grad_norm_exact"] = gradient_norms(exact, diffusion, x[live], goals[live], seed=args.seed)
    report["grad_norm_classifier"] = gradient_norms(learned, diffusion, x[live], goals[live], seed=args.seed)
    lat = {}
    for method in ("diffuser", "rgg"):
        for name, goal_value in (("exact", "exact"), ("classifier", args.pairs)):
            planner = make_planner(args.bundle, domain.planner_defaults(method),
                                   gap_bundle=None if method == "diffuser" else "auto", env=ENV, goal_value=goal_value)
            lat[f"{method}-{name}"] = latency_ms(planner, tasks[0], args.latency_repeats)
    report["latency_ms_one_plan_8_candidates"] = lat
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=1))
    print(json.dumps(report, indent=1))
    return 0


def unguided_base(bundle):
    from rgg_ros.planner_factory import load_diffusion_bundle

    return load_diffusion_bundle(bundle)


if __name__ == "__main__":
    raise SystemExit(main())
