"""Does the gap tell one state's candidates apart? Per state, the candidates a planner draws are
scored by the gap predictor G, the value J and the dynamics check, and compared.

    .venv/bin/python scripts/candidate_readings.py --bundle rgg_ros/models/hopper-medium \
        --states 200 --out results/locomotion/hopper-medium-candidates.json

For each of --states random dataset states, --candidates value-guided plans (the domain's default
planner, the labels' planner) are drawn; for each candidate: G(tau, 0), J(tau, 0) and the mean and
worst dynamic error of its transitions (the simulator's check). Printed: the within-state
Spearman of G (and of J) with the dynamic error, averaged over states, and the mean dynamic error
of the candidate each rule keeps (lowest G, highest J, highest J - beta G, the first one).
"""
from __future__ import annotations

import argparse
import json

import numpy as np
import torch
from tqdm import tqdm

from rgg_ros.guidance.sample_quality import average_ranks, spearman
from rgg_ros.planner_factory import make_planner


def within(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman of two readings of one state's candidates (nan when either is constant)."""
    if average_ranks(a).std() == 0 or average_ranks(b).std() == 0:
        return float("nan")
    return spearman(a, b)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bundle", required=True)
    p.add_argument("--states", type=int, default=200)
    p.add_argument("--candidates", type=int, default=8)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out")
    args = p.parse_args()
    torch.set_num_threads(1)
    planner = make_planner(args.bundle)       # value-guided Diffuser, with <bundle>-gap beside it
    if planner.gap_predictor is None or planner.value_function is None:
        raise SystemExit(f"{args.bundle}: needs <bundle>-gap and <bundle>-value beside it")
    domain, a, beta = planner.domain, planner.config.action_dim, planner.guidance.beta
    arrays = domain.load_dataset(domain.default_dataset())
    rng = np.random.default_rng(args.seed)
    starts, _ = domain.labelling_tasks(arrays, args.states, rng)
    rows = []
    for i, s in enumerate(tqdm(starts, desc="states", unit="state")):
        plan = planner.plan(s, seed=args.seed * 100003 + i, n_samples=args.candidates, keep_candidates=True)
        world = plan.candidates
        x = torch.from_numpy(planner.normalizer.normalize(world.astype(np.float32)))
        t0 = torch.zeros(len(x), dtype=torch.long)
        with torch.no_grad():
            g = planner.gap_predictor(x, t0).numpy().astype(np.float64)
            j = planner.value_function(x, t0).numpy().astype(np.float64)
        errors = np.stack([domain.transition_errors(w[:, a:], w[:, :a]) for w in world])
        rows.append({"g": g, "j": j, "mean_error": errors.mean(1), "worst_error": errors.max(1)})
    out = {"bundle": args.bundle, "states": args.states, "candidates": args.candidates, "beta": beta,
           "spearman_within_state": {}, "kept_mean_error": {}}
    for reading in ("g", "j"):
        for err in ("mean_error", "worst_error"):
            vals = [within(r[reading], r[err]) for r in rows]
            out["spearman_within_state"][f"{reading}~{err}"] = float(np.nanmean(vals))
    rules = {"lowest G": lambda r: np.argmin(r["g"]), "highest J": lambda r: np.argmax(r["j"]),
             "highest J - beta G": lambda r: np.argmax(r["j"] - beta * r["g"]), "first": lambda r: 0,
             "lowest dynamic error (oracle)": lambda r: np.argmin(r["mean_error"])}
    for name, pick in rules.items():
        kept = np.array([r["mean_error"][pick(r)] for r in rows])
        out["kept_mean_error"][name] = {"mean": float(kept.mean()), "se": float(kept.std(ddof=1) / np.sqrt(len(kept)))}
    pooled_g = np.concatenate([r["g"] for r in rows])
    pooled_e = np.concatenate([r["mean_error"] for r in rows])
    out["spearman_pooled"] = {"g~mean_error": within(pooled_g, pooled_e)}
    print(json.dumps(out, indent=1))
    if args.out:
        with open(args.out, "w") as f:
            json.dump(out, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
