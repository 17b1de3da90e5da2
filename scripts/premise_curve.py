"""RGG's premise against the base model's training: does a better-trained Diffuser make some plans
feasible, does the restoration gap tell them apart, and does RGG then gain?

    .venv/bin/python scripts/premise_curve.py results/locomotion/premise/hopper-medium [--json out.json]
    .venv/bin/python scripts/premise_curve.py results/locomotion/premise/hopper-medium \
        results/locomotion/premise/walker2d-medium-replay --figure docs/img/premise-curve.png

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
RGG - Diffuser and RGG+ - RGG paired over the shared seeds. Given several folders (one per
dataset) it prints a table for each; ``--figure`` draws them side by side: the executed
transition's feasibility, Diffuser's score, and RGG's and RGG+'s paired gain over Diffuser, each
against the base model's training steps.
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
    out["rggplus_minus_diffuser"] = paired(runs.get("diffuser"), runs.get("rgg+"))
    return out


def steps_of(name: str) -> float:
    m = re.match(r"(\d+(?:\.\d+)?)k", name)
    return float(m.group(1)) if m else math.inf


def fmt(v, spec=".3f") -> str:
    return "-" if v is None else format(v, spec)


def fmt_diff(d) -> str:
    return "-" if d is None else f"{d[0]:+.1f} +- {d[1]:.1f} ({d[2]})"


def read_curve(folder: Path) -> list[dict]:
    """Every point of one dataset's curve, in training order."""
    return [read_point(f) for f in sorted(folder.iterdir(), key=lambda f: steps_of(f.name)) if f.is_dir()]


def print_table(points: list[dict]) -> None:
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


def draw_curves(curves: dict[str, list[dict]], path: Path) -> Path:
    """The curves side by side, one line per dataset: where a point lacks a reading it is left out."""
    import matplotlib
    matplotlib.use("Agg")   # headless: the figure goes to a file
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for i, (name, points) in enumerate(curves.items()):
        colour = f"C{i}"   # one colour per dataset in every panel
        steps = [steps_of(p["point"]) for p in points]
        feasible = [(s, 100 * p["transitions"]["first_transition_feasible_share"])
                    for s, p in zip(steps, points) if p.get("transitions")]
        if feasible:
            axes[0].plot(*zip(*feasible), "o-", color=colour, label=name)
        scores = [(s, p["diffuser"]["score"], p["diffuser"]["se"] or 0.0)
                  for s, p in zip(steps, points) if p.get("diffuser")]
        if scores:
            x, y, e = zip(*scores)
            axes[1].errorbar(x, y, yerr=e, fmt="o-", color=colour, capsize=3, label=name)
        for key, style, method in (("rgg_minus_diffuser", "o-", "RGG"), ("rggplus_minus_diffuser", "s--", "RGG+")):
            gains = [(s, p[key][0], p[key][1]) for s, p in zip(steps, points) if p.get(key)]
            if gains:
                x, y, e = zip(*gains)
                axes[2].errorbar(x, y, yerr=e, fmt=style, color=colour, capsize=3, label=f"{method}, {name}")
    axes[2].axhline(0.0, color="grey", lw=0.8)
    titles = ("executed (first) transition feasible, % of plans", "Diffuser's score (held-out seeds)",
              "gain over Diffuser, paired, +- 1 SE")
    for ax, title in zip(axes, titles):
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("base model's training steps (thousands)")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", help="one folder per dataset, e.g. results/locomotion/premise/hopper-medium")
    p.add_argument("--json", help="the points as JSON (with several folders: keyed by folder name)")
    p.add_argument("--figure", help="draw the curves to this PNG")
    args = p.parse_args()
    curves = {Path(f).name: read_curve(Path(f)) for f in args.folders}
    for name, points in curves.items():
        if len(curves) > 1:
            print(f"\n{name}\n")
        print_table(points)
    if args.json:
        only = next(iter(curves.values())) if len(curves) == 1 else curves
        Path(args.json).write_text(json.dumps(only, indent=1))
    if args.figure:
        print(f"wrote {draw_curves(curves, Path(args.figure))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
