"""Which sampler settings make the first planned transition, the one the closed loop executes,
dynamically feasible? Plans drawn from recorded dataset states (as ``rgg label`` draws them) under
several samplers and with or without the value guide, each transition judged by the dynamics check.

    .venv/bin/python scripts/first_transition.py BUNDLE [--plans 200] [--seed 0] [--out R.json]

prints per configuration the share of infeasible transitions at knots 0, 1, 2 and over the plan,
and the median first-transition error (dataset stds; the check's threshold beside it).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
import torch

from rgg_ros.planner_factory import make_planner

CONFIGS = {   # name: (method's sampler, n_steps, value guide on)
    "ddim-5 value-guided (shipped)": ("ddim", 5, True),
    "ddim-5 unguided": ("ddim", 5, False),
    "ddim-10 value-guided": ("ddim", 10, True),
    "ddpm-20 value-guided (reference)": ("ddpm", 0, True),
    "ddpm-20 unguided": ("ddpm", 0, False),
}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("bundle")
    p.add_argument("--plans", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out")
    args = p.parse_args()
    torch.set_num_threads(1)
    rows = {}
    for name, (sampler, n_steps, guided) in CONFIGS.items():
        planner = make_planner(args.bundle, None)
        defaults = planner.domain.planner_defaults()
        cfg = defaults.with_flat(sampler=sampler, n_steps=n_steps, **({} if guided else {"alpha": 0.0}))
        planner = make_planner(args.bundle, cfg)
        domain, a = planner.domain, planner.config.action_dim
        rng = np.random.default_rng(args.seed)
        starts, _ = domain.labelling_tasks(domain.load_dataset(domain.default_dataset()), args.plans, rng)
        gen = torch.Generator().manual_seed(args.seed)
        t0 = time.perf_counter()
        x, _ = planner.sample_normalized(planner.conditions(starts), len(starts), gen, guide=planner.guide)
        seconds = time.perf_counter() - t0
        world = planner.normalizer.unnormalize(x.numpy()).astype(np.float64)
        errors = np.stack([domain.transition_errors(w[:, a:], w[:, :a]) for w in world])
        bad = errors > domain.dynamics.threshold
        rows[name] = {"infeasible_knot0": float(bad[:, 0].mean()), "infeasible_knot1": float(bad[:, 1].mean()),
                      "infeasible_knot2": float(bad[:, 2].mean()), "infeasible_all": float(bad.mean()),
                      "median_first_error": float(np.median(errors[:, 0])), "sample_s": round(seconds, 1)}
        r = rows[name]
        print(f"{name:34s} infeasible at knot 0 {100 * r['infeasible_knot0']:5.1f}%, 1 {100 * r['infeasible_knot1']:5.1f}%, "
              f"2 {100 * r['infeasible_knot2']:5.1f}%, all {100 * r['infeasible_all']:5.1f}%; median first error "
              f"{r['median_first_error']:.3f} (threshold {domain.dynamics.threshold:.3f}); {seconds:.0f} s", flush=True)
    if args.out:
        with open(args.out, "w") as f:
            json.dump({"bundle": args.bundle, "plans": args.plans, "seed": args.seed, "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
