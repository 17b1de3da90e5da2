"""The table ``rgg reproduce`` ends with: our Diffuser / RGG / RGG+ beside the paper's row, with
the preset, the episode seeds and every stage's hash, as markdown (printed) and JSON."""
from __future__ import annotations

import json
import os
from pathlib import Path

from rgg_ros.reproduce.budgets import Budget
from rgg_ros.reproduce.paper import PAPER_METHODS, paper_row
from rgg_ros.reproduce.records import StageRecord

LABELS = {"diffuser": "Diffuser", "rgg": "RGG", "rgg+": "RGG+"}


def method_summary(result: dict) -> dict:
    """What the table shows of one ``rgg eval`` result."""
    return {"score": result["score"], "fall_rate": result.get("fall_rate"),
            "dynamic_error": result.get("dynamic_error"), "episodes": result["episodes"],
            "seed": result.get("seed"), "mean_steps": (result.get("steps") or {}).get("mean"),
            "score_references": result.get("score_references")}


def table_record(env: str, budget: Budget, results: dict[str, dict], records: dict[str, StageRecord]) -> dict:
    first, last = budget.eval.seeds
    tuning = budget.eval.tuning_seeds
    return {
        "env": env, "preset": budget.name, "budget": budget.to_dict(),
        "episode_seeds": [first, last], "tuning_seeds": [tuning[0], tuning[1]],
        "paper": paper_row(env), "paper_source": "the RGG paper's locomotion table (D4RL normalized scores)",
        "ours": {m: method_summary(r) for m, r in results.items()},
        "stages": {name: {"output_sha256": r.output_sha256, "key": r.key, "command": r.command, "seconds": r.seconds}
                   for name, r in records.items() if r is not None},
    }


def fmt_score(summary: dict) -> str:
    s, falls, steps = summary["score"], summary.get("fall_rate"), summary.get("mean_steps")
    notes = ([] if falls is None else [f"{100 * falls:.0f}% falls"]) + ([] if steps is None else [f"{steps:.0f} steps"])
    return f"{s['mean']:.1f} +- {s['se']:.1f}" + (f" ({', '.join(notes)})" if notes else "")


def markdown(record: dict) -> str:
    methods = [m for m in PAPER_METHODS if m in record["ours"]]
    head = "| | " + " | ".join(LABELS[m] for m in methods) + " |"
    lines = [f"{record['env']}, preset `{record['preset']}`: episodes on seeds "
             f"{record['episode_seeds'][0]}-{record['episode_seeds'][1]} (settings chosen on seeds "
             f"{record['tuning_seeds'][0]}-{record['tuning_seeds'][1]})", "",
             head, "|" + " --- |" * (len(methods) + 1)]
    paper = record["paper"]
    lines.append("| paper | " + " | ".join("-" if paper is None else f"{paper[m]:.1f}" for m in methods) + " |")
    lines.append(f"| ours ({record['preset']}) | " + " | ".join(fmt_score(record["ours"][m]) for m in methods) + " |")
    lines += ["", "| stage | output sha256 | seconds |", "| --- | --- | --- |"]
    lines += [f"| {name} | {s['output_sha256'][:16]} | {s['seconds'] if s['seconds'] is not None else '-'} |"
              for name, s in record["stages"].items()]
    return "\n".join(lines) + "\n"


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_table(env: str, budget: Budget, layout, records: dict[str, StageRecord]) -> dict:
    results = {m: json.loads(layout.eval_result(m).read_text()) for m in PAPER_METHODS}
    record = table_record(env, budget, results, records)
    _write(layout.table_md, markdown(record))
    _write(layout.table_json, json.dumps(record, indent=1))
    return record
