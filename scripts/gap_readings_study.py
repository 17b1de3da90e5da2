"""More readings of the restoration gap from one set of restorations (issue 4, session 4).

python scripts/gap_readings_study.py PLANS.npz [--seed S] [--out study.json]

PLANS.npz: plans written by `rgg gaps --save-plans` / `rgg gaps select --save-plans` (shipped
Large bundle). Restores every plan 10 times at t_hat 0.7 / 0.9 / 1.0 (DDIM-8, as `GapConfig()`),
then scores readings that `GapConfig` does not offer, all in world position units: the mean of
the k worst transitions, the worst transition of the expected error, the per-knot standardized
worst transition (z-scored over the plans), the maximum or 75% quantile over samples, rank
ensembles over t_hat; the longest knot-to-knot jump is printed as a non-gap reference. Prints
each reading's AUROC for wall-crossing plans, best first. About a minute per 800 plans and t_hat
on one core.
"""
import argparse
import json

import numpy as np
import torch

from rgg_ros.evaluation.gap_detection import conditions_of, load_plans
from rgg_ros.guidance.restoration_gap import GapConfig, restore_samples
from rgg_ros.guidance.sample_quality import auroc
from rgg_ros.planner import Planner, SamplerConfig

T_HATS = (0.7, 0.9, 1.0)


def average_rank(v: np.ndarray) -> np.ndarray:
    return np.argsort(np.argsort(v)).astype(np.float64)


def readings(world: np.ndarray, restored: np.ndarray) -> dict[str, np.ndarray]:
    """world (B, K, 2) plan positions; restored (B, S, K, 2): one score per plan for each reading."""
    err = restored - world[:, None]
    per_knot = (err ** 2).sum(-1)
    per_transition = np.sqrt(per_knot[..., 1:] + per_knot[..., :-1])       # (B, S, K-1)
    expected = per_transition.mean(1)                                       # (B, K-1)
    worst = np.sort(per_transition, -1)
    out = {"worst transition (shipped reading)": per_transition.max(-1).mean(1),
           "worst transition of the expected error": expected.max(-1),
           "whole plan": np.sqrt(per_knot.sum(-1)).mean(1),
           "worst transition, z-scored per knot": ((expected - expected.mean(0)) / (expected.std(0) + 1e-6)).max(-1),
           "worst transition, max over samples": per_transition.max(-1).max(1),
           "worst transition, 75% quantile over samples": np.quantile(per_transition.max(-1), 0.75, axis=1)}
    for k in (2, 3, 5):
        out[f"mean of the {k} worst transitions"] = worst[..., -k:].mean(-1).mean(1)
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("plans")
    p.add_argument("--seed", type=int, default=11)
    p.add_argument("--out")
    args = p.parse_args()
    torch.set_num_threads(1)
    planner = Planner.from_bundle("maze2d-large", SamplerConfig("ddim", 8))
    plans = load_plans(args.plans)
    x = plans.normalized.float()
    cond = conditions_of(x, planner.config.action_dim)
    world = plans.world[..., :2].astype(np.float64)
    scores = {}
    for t_hat in T_HATS:
        r = restore_samples(planner.diffusion, x, cond, GapConfig(t_hat=t_hat), torch.Generator().manual_seed(args.seed),
                            progress=True)
        restored = planner.normalizer.unnormalize(r.numpy())[..., :2].astype(np.float64)
        scores |= {f"t_hat {t_hat}: {name}": v for name, v in readings(world, restored).items()}
    shipped = "worst transition (shipped reading)"
    scores["rank ensemble t_hat 0.9 + 1.0"] = sum(average_rank(scores[f"t_hat {t}: {shipped}"]) for t in (0.9, 1.0))
    scores["rank ensemble t_hat 0.7 + 0.9 + 1.0"] = sum(average_rank(scores[f"t_hat {t}: {shipped}"]) for t in T_HATS)
    scores["(reference, not a gap) longest knot-to-knot jump"] = np.linalg.norm(np.diff(world, axis=1), axis=-1).max(-1)
    art = plans.artifact
    table = sorted(((auroc(v, art), name) for name, v in scores.items()), reverse=True)
    print(f"{len(art)} plans, {int(art.sum())} crossing a wall; AUROC per reading:")
    for a, name in table:
        print(f"  {a:.3f}  {name}")
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"plans": args.plans, "seed": args.seed, "n_plans": len(art), "n_artifacts": int(art.sum()),
                       "auroc": {name: a for a, name in table}}, f, indent=1)


if __name__ == "__main__":
    main()
