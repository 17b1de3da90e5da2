"""Compact summaries of result JSONs, so the bulky per-episode and per-plan files need not be kept.

- ``rgg eval`` results (a ``per_episode`` list): one CSV row per run in ``<folder>/summary.csv``:
  score +- SE, strict-walls score +- SE, success, artifact rates, collision rate, latency, and the
  paired differences (score, strict-walls score) against the Diffuser run and the gap-rank run on
  the same episode seeds, bundle, task and sampler, wherever in the results such a run exists.
- ``rgg gaps`` results (a ``plans`` list): the same JSON without the per-plan records,
  ``<name>.summary.json``.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

SUMMARY_CSV = "summary.csv"
PAIRED_BASELINES = ("diffuser", "gap-rank")
PER_PLAN_KEY = "plans"
PER_EPISODE_KEY = "per_episode"
COLUMNS = ("file", "env", "multi_task", "planner", "sampler", "n_samples", "alpha", "lambda", "episodes", "seed",
           "score", "score_se", "strict", "strict_se", "success", "artifacts", "artifacts_inflated", "collisions",
           "latency_p50_ms")


@dataclass
class EvalRun:
    path: Path
    result: dict

    @property
    def pairing_key(self) -> tuple:
        """Runs with this key share episodes (seeds, starts, goals) and the diffusion model."""
        r = self.result
        return (r["env"], r["multi_task"], r["seed"], r["episodes"], r.get("bundle"), _sampler(r),
                r.get("strict_walls", False))

    def episode_scores(self, key: str) -> dict[int, float]:
        return {e["seed"]: e[key] for e in self.result[PER_EPISODE_KEY]}


def _sampler(r: dict) -> str:
    s = r.get("sampler") or {}
    return "-" if not s else s["sampler"] + (f"-{s['n_steps']}" if s.get("n_steps") else "")


def paired_difference(base: dict[int, float], other: dict[int, float]) -> tuple[float, float] | None:
    """mean(other - base) and its standard error over the shared episode seeds."""
    seeds = sorted(set(base) & set(other))
    if len(seeds) < 2:
        return None
    d = [other[s] - base[s] for s in seeds]
    mean = sum(d) / len(d)
    se = math.sqrt(sum((x - mean) ** 2 for x in d) / (len(d) - 1) / len(d))
    return mean, se


def load_eval_runs(root: Path) -> list[EvalRun]:
    runs = []
    for path in sorted(root.rglob("*.json")):
        try:
            r = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue
        if isinstance(r, dict) and PER_EPISODE_KEY in r:
            runs.append(EvalRun(path, r))
    return runs


def _baseline(run: EvalRun, planner: str, runs: list[EvalRun]) -> EvalRun | None:
    """The ``planner`` run paired with ``run`` (one candidate per plan for Diffuser), same folder first."""
    matches = [o for o in runs if o.result["planner"] == planner and o.pairing_key == run.pairing_key
               and o is not run and (planner != "diffuser" or o.result.get("config", {}).get("n_samples", 1) == 1)]
    matches.sort(key=lambda o: (o.path.parent != run.path.parent, str(o.path)))
    return matches[0] if matches else None


def summary_row(run: EvalRun, runs: list[EvalRun], root: Path) -> dict:
    r = run.result
    guidance = r.get("guidance") or {}
    strict = r.get("score_strict_walls") or {}
    row = {"file": str(run.path.relative_to(root)), "env": r["env"], "multi_task": r["multi_task"],
           "planner": r["planner"], "sampler": _sampler(r), "n_samples": r.get("config", {}).get("n_samples"),
           "alpha": guidance.get("alpha"), "lambda": guidance.get("lam"), "episodes": r["episodes"],
           "seed": r["seed"], "score": r["score"]["mean"], "score_se": r["score"]["se"],
           "strict": strict.get("mean"), "strict_se": strict.get("se"), "success": r.get("success_rate"),
           "artifacts": r.get("artifact_rate"), "artifacts_inflated": r.get("artifact_rate_inflated"),
           "collisions": r.get("collision_rate"), "latency_p50_ms": (r.get("latency_ms") or {}).get("p50")}
    for planner in PAIRED_BASELINES:
        base = None if r["planner"] == planner else _baseline(run, planner, runs)
        for key, name in (("score", "score"), ("score_strict", "strict")):
            d = None if base is None else paired_difference(base.episode_scores(key), run.episode_scores(key))
            col = f"paired_vs_{planner.replace('-', '_')}_{name}"
            row[col], row[col + "_se"] = (None, None) if d is None else d
        row[f"paired_vs_{planner.replace('-', '_')}_file"] = None if base is None else str(base.path.relative_to(root))
    return row


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4f}"
    return "" if v is None else v


def write_eval_summaries(root: Path) -> list[Path]:
    """One summary.csv per folder holding eval results; paired baselines are looked up under ``root``."""
    runs = load_eval_runs(root)
    by_folder: dict[Path, list[dict]] = {}
    for run in runs:
        by_folder.setdefault(run.path.parent, []).append(summary_row(run, runs, root))
    written = []
    for folder, rows in sorted(by_folder.items()):
        path = folder / SUMMARY_CSV
        with path.open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows({k: _fmt(v) for k, v in row.items()} for row in rows)
        written.append(path)
    return written


def write_plan_summaries(root: Path) -> list[Path]:
    """``<name>.summary.json`` beside every result JSON that lists per-plan records."""
    written = []
    for path in sorted(root.rglob("*.json")):
        if path.name.endswith(".summary.json"):
            continue
        try:
            r = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue
        if isinstance(r, dict) and isinstance(r.get(PER_PLAN_KEY), list) and PER_EPISODE_KEY not in r:
            out = path.with_name(path.stem + ".summary.json")
            out.write_text(json.dumps({k: v for k, v in r.items() if k != PER_PLAN_KEY}
                                      | {"per_plan_records": f"dropped: {len(r[PER_PLAN_KEY])} plans"}, indent=1))
            written.append(out)
    return written
