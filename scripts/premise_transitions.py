"""Where a plan fails the dynamics check: per transition, not per plan. A plan fails the check
when any of its transitions does; in the closed loop only its first action is executed, so the
first transition's feasibility is what a receding-horizon planner lives on.

    .venv/bin/python scripts/premise_transitions.py results/locomotion/premise/hopper-medium/78k BUNDLE

reads the point's labels (``rgg label`` output: the plans, normalized), judges every transition of
every plan with the env's dynamics check (the simulator put in each planned state, stepped once
with the planned action), and writes ``<point>/transitions.json``: the threshold, the share of
infeasible transitions, the share of plans whose first transition is feasible, the median error,
and the share infeasible at each knot. ``scripts/premise_curve.py`` prints it beside the rest.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from rgg_ros.diffusion.normalizers import normalizer_from_dict
from rgg_ros.domains import domain_for
from rgg_ros.guidance.labelling import load_labels
from rgg_ros.guidance.sample_quality import spearman
from rgg_ros.planner_factory import load_diffusion_bundle


def auroc_or_none(scores, positives) -> float | None:
    """AUROC of ``scores`` for ``positives`` (None while one class is empty)."""
    from rgg_ros.guidance.sample_quality import auroc

    positives = np.asarray(positives, dtype=bool)
    if positives.all() or not positives.any():
        return None
    return float(auroc(np.asarray(scores, dtype=np.float64), positives))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("point")
    p.add_argument("bundle")
    args = p.parse_args()
    labels, manifest = load_labels(Path(args.point) / "labels")
    base = load_diffusion_bundle(args.bundle)
    if base.bundle_id != manifest["bundle_sha256"]:
        raise SystemExit(f"{args.bundle} is not the bundle these labels were drawn with")
    domain = domain_for(base.config.env)
    a = base.config.action_dim
    world = normalizer_from_dict(base.config.normalizer).unnormalize(labels["plans"]).astype(np.float64)
    errors = np.stack([domain.transition_errors(plan[:, a:], plan[:, :a]) for plan in world])   # (N, K-1)
    threshold = domain.dynamics.threshold
    infeasible = errors > threshold
    out = {"plans": int(len(errors)), "threshold": float(threshold),
           "infeasible_transition_share": float(infeasible.mean()),
           "first_transition_feasible_share": float(1 - infeasible[:, 0].mean()),
           "median_transition_error": float(np.median(errors)),
           "median_first_transition_error": float(np.median(errors[:, 0])),
           "infeasible_share_by_knot": [round(float(v), 4) for v in infeasible.mean(axis=0)],
           # does the measured gap rank plans by how much of them is infeasible?
           "gap_spearman_infeasible_share": spearman(labels["gaps"], infeasible.mean(axis=1)),
           "gap_auroc_first_transition_infeasible": auroc_or_none(labels["gaps"], infeasible[:, 0]),
           "bundle_sha256": base.bundle_id}
    (Path(args.point) / "transitions.json").write_text(json.dumps(out, indent=1))
    print(json.dumps({k: v for k, v in out.items() if k != "infeasible_share_by_knot"}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
