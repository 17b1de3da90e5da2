"""Result JSONs as a markdown table, or the compact summaries that results/ keeps.

python scripts/results_table.py FILES...         markdown table of `rgg eval` results
python scripts/results_table.py --summary [DIR]  DIR (default results/): summary.csv per folder of
                                                 eval results (paired differences included) and
                                                 <name>.summary.json for per-plan result JSONs
"""
import argparse
import json
from pathlib import Path

from rgg_ros.research.result_summary import write_eval_summaries, write_plan_summaries

HEADER = ("| task | planner | sampler | score (D4RL) | strict-walls score | own score | success | artifacts | "
          "artifacts (inflated) | collisions | ms/plan | episodes |")


def row(path):
    r = json.load(open(path))
    s = r["score"]
    own = r.get("own_score") or {}
    task = ("Multi2D " if r["multi_task"] else "") + r["env"] + (" strict" if r["strict_walls"] else "")
    sampler = r.get("sampler") or {}
    samp = "-" if not sampler else sampler["sampler"] + (f"-{sampler['n_steps']}" if sampler.get("n_steps") else "")
    st = r.get("score_strict_walls", {"mean": float("nan"), "se": float("nan")})
    return (f"| {task} | {r['planner']} | {samp} | {s['mean']:.1f} +- {s['se']:.1f} | {st['mean']:.1f} +- {st['se']:.1f} | "
            f"{own.get('mean', float('nan')):.1f} | {100 * r['success_rate']:.0f}% | {100 * r['artifact_rate']:.1f}% | "
            f"{100 * r['artifact_rate_inflated']:.1f}% | {100 * r['collision_rate']:.1f}% | "
            f"{r['latency_ms']['p50']:.1f} | {r['episodes']} |")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--summary", nargs="?", const="results", metavar="DIR", help="write the compact summaries")
    p.add_argument("files", nargs="*")
    args = p.parse_args()
    if args.summary:
        root = Path(args.summary)
        for path in write_eval_summaries(root) + write_plan_summaries(root):
            print(f"wrote {path}")
        return
    print(HEADER)
    print("| --- " * (HEADER.count("|") - 1) + "|")
    for path in args.files:
        print(row(path))


if __name__ == "__main__":
    main()
