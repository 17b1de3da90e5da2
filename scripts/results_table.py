"""Print a markdown table of results JSON files (rgg eval output): python scripts/results_table.py FILES..."""
import json
import sys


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


print("| task | planner | sampler | score (D4RL) | strict-walls score | own score | success | artifacts | artifacts (inflated) | collisions | ms/plan | episodes |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for p in sys.argv[1:]:
    print(row(p))
