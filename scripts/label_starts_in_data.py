"""Are the states a labelling drew its plans from in another copy of the dataset?

    .venv/bin/python scripts/label_starts_in_data.py LABELS BUNDLE DATA.npz [--plans 200]

LABELS is an ``rgg label`` folder (its manifest names the dataset hash it drew from), BUNDLE the
Diffuser bundle the plans were drawn with (its normalizer), DATA a dataset file of the same env,
e.g. one regenerated on another machine. Prints, for the first --plans plans, the distance from the
plan's start (knot 0, unnormalized) to the nearest observation row of DATA: zero (up to float32
rounding of the normalizer's round trip) where the two copies hold the same states.
"""
import argparse

import numpy as np
import torch

from rgg_ros.diffusion.normalizers import normalizer_from_dict
from rgg_ros.guidance.labelling import load_labels
from rgg_ros.planner_factory import load_diffusion_bundle

ROWS_PER_CHUNK = 100_000          # bounds the distance matrix at plans x 100k


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("labels")
    p.add_argument("bundle")
    p.add_argument("data")
    p.add_argument("--plans", type=int, default=200)
    args = p.parse_args()
    labels, manifest = load_labels(args.labels)
    base = load_diffusion_bundle(args.bundle)
    a = base.config.action_dim
    plans = labels["plans"][:args.plans]
    starts = torch.tensor(normalizer_from_dict(base.config.normalizer).unnormalize(plans)[:, 0, a:], dtype=torch.float64)
    with np.load(args.data) as f:
        obs = torch.tensor(f["observations"], dtype=torch.float64)
    nearest = torch.full((len(starts),), float("inf"), dtype=torch.float64)
    for s in range(0, len(obs), ROWS_PER_CHUNK):
        nearest = torch.minimum(nearest, torch.cdist(starts, obs[s:s + ROWS_PER_CHUNK]).min(1).values)
    d = nearest.numpy()
    print(f"{len(d)} starts of {args.labels} (drawn from data {manifest.get('data_sha256', '?')[:8]}) against "
          f"{args.data}: nearest-row distance median {np.median(d):.3g}, 90th percentile "
          f"{np.quantile(d, 0.9):.3g}, max {d.max():.3g}; median |observation| {float(obs.abs().median()):.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
