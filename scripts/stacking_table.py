"""Kuka stacking: Diffuser / RGG / RGG+ on the held-out seeds beside the seeds-0-99 table.

python scripts/stacking_table.py [--results results/stacking] [--seed 1000]

For each task and method, three runs of the shipped model (100 episodes each, the same seeds for
every method of a column): the held-out seeds (``<env>-<m>-seed<SEED>.json``, the default
configuration: the paper's alpha rescaled to the same total push under our sampler), the same
seeds at the paper's alpha unscaled (``<env>-<m>-paper-alpha-seed<SEED>.json``), and the earlier
table on seeds 0-99 at the paper's alpha (``<env>-<m>-32k.json``). Then each method against
Diffuser, paired by seed, on the held-out seeds.
"""
import argparse
import json
from pathlib import Path

from paired_diff import mean_se       # scripts/ is the script's own folder on sys.path

TASKS = {"kuka-stacking": "unconditional", "kuka-stacking-conditional": "conditional"}
METHODS = ("diffuser", "rgg", "rgg+", "gap-rank")
PAPER = {("kuka-stacking", "diffuser"): 53.3, ("kuka-stacking", "rgg"): 63.3, ("kuka-stacking", "rgg+"): 65.3,
         ("kuka-stacking-conditional", "diffuser"): 44.3, ("kuka-stacking-conditional", "rgg"): 53.0,
         ("kuka-stacking-conditional", "rgg+"): 56.7}
ARTIFACTS = ("arm_collision", "block_overlap", "block_drift", "grasp_reach")


def load(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.exists() else None


def score(r: dict | None) -> str:
    return "-" if r is None else f"{r['score']['mean']:.1f} +- {r['score']['se']:.1f}"


def paired(base: dict | None, other: dict | None) -> str:
    """mean(other - base) +- SE over the episodes both ran, by seed."""
    if base is None or other is None:
        return "-"
    a = {e["seed"]: e["score"] for e in base["per_episode"]}
    d = [e["score"] - a[e["seed"]] for e in other["per_episode"] if e["seed"] in a]
    if len(d) < 2:
        return "-"
    mean, se = mean_se(d)
    return f"{mean:+.1f} +- {se:.1f}"


def alpha(r: dict | None) -> str:
    if r is None:
        return "-"
    g = r.get("guidance") or {}
    return f"{g['alpha']:.3g}" if g.get("alpha") is not None else "-"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--results", default="results/stacking")
    p.add_argument("--seed", type=int, default=1000, help="first held-out episode seed")
    args = p.parse_args()
    res, s = Path(args.results), args.seed
    print(f"| task | method | paper | seeds {s}-{s + 99}: default (alpha) | - Diffuser, paired | "
          f"paper's alpha (alpha) | - Diffuser, paired | seeds 0-99, paper's alpha | tower height | "
          + " | ".join(a.replace("_", " ") for a in ARTIFACTS) + " |")
    print("| --- " * (9 + len(ARTIFACTS)) + "|")
    for env, task in TASKS.items():
        held = {m: load(res / f"{env}-{m}-seed{s}.json") for m in METHODS}
        paper_alpha = {m: load(res / f"{env}-{m}-paper-alpha-seed{s}.json") for m in METHODS}
        # a method the guide scale does not reach ran once: its default run is its paper-alpha run
        for m in METHODS:
            if paper_alpha[m] is None and held[m] is not None and alpha(held[m]) in ("-", "0"):
                paper_alpha[m] = held[m]
        for m in METHODS:
            h, old = held[m], load(res / f"{env}-{m}-32k.json")
            if h is None and old is None:
                continue
            cells = [task, m, f"{PAPER[(env, m)]:.1f}" if (env, m) in PAPER else "",
                     f"{score(h)} ({alpha(h)})", paired(held["diffuser"], h) if m != "diffuser" else "",
                     f"{score(paper_alpha[m])} ({alpha(paper_alpha[m])})",
                     paired(paper_alpha["diffuser"], paper_alpha[m]) if m != "diffuser" else "", score(old),
                     "-" if h is None else f"{h['tower_height']['mean']:.2f}"]
            cells += ["-" if h is None else f"{100 * h[f'{a}_rate']:.0f}%" for a in ARTIFACTS]
            print("| " + " | ".join(cells) + " |")
    print(f"\n(100 episodes each, mean +- SE; the shipped rgg_ros/models/kuka-stacking and its -gap; "
          f"artifact columns: episodes with at least one plan of that kind, on seeds {s}-{s + 99} at the "
          "default; seeds 0-99 were the earlier table's, and no setting was chosen on the held-out seeds)")


if __name__ == "__main__":
    main()
