"""RGG's premise against the base model's training: does a better-trained Diffuser make some plans
feasible, does the restoration gap tell them apart, and does RGG then gain?

    .venv/bin/python scripts/premise_curve.py results/locomotion/premise/hopper-medium [--json out.json]

The folder holds one sub-folder per base model, named by its training steps (``39k``, ``78k``,
``156k``), each with what these commands wrote there (any may be missing; its cells print "-"):

    rgg label --bundle B --plans 500 --out <point>/labels                  # the official gap reading
    rgg eval --env E --bundle B --planner diffuser --seed 100 --episodes 15 --out <point>/diffuser.json
    rgg eval ... --planner rgg  (and rgg+) ... --out <point>/rgg.json       # with B's gap predictor

and prints per point: the share of labelled plans the dynamics check passes (and, where
``scripts/premise_transitions.py`` wrote ``transitions.json``, the share of infeasible transitions
and of plans whose first, executed, transition is feasible), the measured gap's
AUROC for infeasible plans (n/a while every plan or none is infeasible) and its Spearman rank
correlation with each plan's worst dynamic error, Diffuser's score on the held-out seeds, and
RGG - Diffuser and RGG+ - RGG paired over the shared seeds.
"""
from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

import numpy as np

from rgg_ros.evaluation.gap_detection import detection_aurocs
from rgg_ros.guidance.labelling import load_labels
from rgg_ros.guidance.sample_quality import spearman


def paired(base: dict | None, other: dict | None) -> tuple[float, float, int] | None:
    """mean(other - base) +- SE over the episode seeds both ran."""
    if base is None or other is None:
        return None
    b = {e["seed"]: e["score"] for e in base["per_episode"]}
    o = {e["seed"]: e["score"] for e in other["per_episode"]}
    d = np.array([o[s] - b[s] for s in sorted(set(b) & set(o))])
    if len(d) < 2:
        return None
    return float(d.mean()), float(d.std(ddof=1) / math.sqrt(len(d))), len(d)


def read_point(folder: Path) -> dict:
    out: dict = {"point": folder.name}
    if (folder / "labels").is_dir():
        labels, manifest = load_labels(folder / "labels")
        infeasible = labels["artifacts"].astype(bool)
        auroc = detection_aurocs({"gap": labels["gaps"].astype(np.float64)}, infeasible)["gap"]
        out["labels"] = {"plans": int(len(infeasible)), "feasible_share": float(1 - infeasible.mean()),
                         "gap_auroc": None if auroc is None else auroc["value"],
                         "gap_error_spearman": spearman(labels["gaps"], labels["worst_errors"]),
                         "median_worst_error": float(np.median(labels["worst_errors"])),
                         "gap_config": manifest["gap_config"]}
    if (folder / "transitions.json").is_file():    # scripts/premise_transitions.py
        out["transitions"] = json.loads((folder / "transitions.json").read_text())
    runs = {m: json.loads((folder / f"{m}.json").read_text()) for m in ("diffuser", "rgg", "rgg+")
            if (folder / f"{m}.json").is_file()}
    for m, r in runs.items():
        seeds = sorted(e["seed"] for e in r["per_episode"])
        score = r["score"] if isinstance(r["score"], dict) else {"mean": r["score"], "se": r.get("score_se")}
        out[m] = {"score": score["mean"], "se": score["se"], "seeds": f"{seeds[0]}-{seeds[-1]}",
                  "infeasible_plan_rate": r.get("infeasible_plan_rate")}
    out["rgg_minus_diffuser"] = paired(runs.get("diffuser"), runs.get("rgg"))
    out["rggplus_minus_rgg"] = paired(runs.get("rgg"), runs.get("rgg+"))
    return out


def steps_of(name: str) -> float:
    m = re.match(r"(\d+(?:\.\d+)?)k", name)
    return float(m.group(1)) if m else math.inf


def fmt(v, spec=".3f") -> str:
    return "-" if v is None else format(v, spec)


def fmt_diff(d) -> str:
    return "-" if d is None else f"{d[0]:+.1f} +- {d[1]:.1f} ({d[2]})"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folder")
    p.add_argument("--json")
    args = p.parse_args()
    points = [read_point(f) for f in sorted(Path(args.folder).iterdir(), key=lambda f: steps_of(f.name)) if f.is_dir()]
    print("| base model | feasible plans | infeasible transitions | first transition feasible | "
          "median worst error (data stds) | gap AUROC (infeasible plan) | gap AUROC (infeasible first transition) | "
          "Spearman gap / worst error | Diffuser (seeds) | RGG - Diffuser | RGG+ - RGG |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for pt in points:
        lab = pt.get("labels") or {}
        dif = pt.get("diffuser")
        feasible = "-" if not lab else f"{100 * lab['feasible_share']:.1f}% of {lab['plans']}"
        diffuser = "-" if dif is None else f"{dif['score']:.1f} +- {fmt(dif['se'], '.1f')} ({dif['seeds']})"
        tr = pt.get("transitions") or {}
        shares = ["-" if key not in tr else f"{100 * tr[key]:.1f}%"
                  for key in ("infeasible_transition_share", "first_transition_feasible_share")]
        print(f"| {pt['point']} steps | {feasible} | {shares[0]} | {shares[1]} | "
              f"{fmt(lab.get('median_worst_error'), '.2f')} | "
              f"{fmt(lab.get('gap_auroc'))} | {fmt(tr.get('gap_auroc_first_transition_infeasible'))} | "
              f"{fmt(lab.get('gap_error_spearman'))} | {diffuser} | {fmt_diff(pt['rgg_minus_diffuser'])} | "
              f"{fmt_diff(pt['rggplus_minus_rgg'])} |")
    if args.json:
        Path(args.json).write_text(json.dumps(points, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
