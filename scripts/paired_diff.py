"""Paired difference of two `rgg eval` results on the same episode seeds:
python scripts/paired_diff.py BASE.json OTHER.json [KEY]   (KEY: score (default), score_strict)
Either side may be several results joined by commas (e.g. seeds 0-14 and 15-29), pooled by seed.

Prints each side's mean +- SE over the shared episodes, then mean(OTHER - BASE) +- its standard
error, and how many SE that is: the same seeds make the paired SE much smaller than the two unpaired SEs suggest. It covers the
seeds' spread, not a rerun's: in a closed loop the same configuration rerun on another machine
can differ by more (docs/locomotion-planning.md, walker2d-medium)."""
import json
import math
import sys


def episodes(paths):
    """Each episode of the comma-separated results in ``paths``, by its seed."""
    by_seed = {}
    for path in paths.split(","):
        for e in json.load(open(path))["per_episode"]:
            if e["seed"] in by_seed:
                sys.exit(f"seed {e['seed']} appears twice in {paths}")
            by_seed[e["seed"]] = e
    return by_seed


def mean_se(values):
    """Mean and standard error of the mean (nan below two values)."""
    n = len(values)
    mean = sum(values) / n
    return mean, (math.sqrt(sum((x - mean) ** 2 for x in values) / (n - 1) / n) if n > 1 else float("nan"))


def main(base_path, other_path, key="score"):
    base, other = episodes(base_path), episodes(other_path)
    seeds = sorted(set(base) & set(other))
    if not seeds:
        sys.exit(f"no shared episode seeds between {base_path} and {other_path}")
    for name, side in ((base_path, base), (other_path, other)):
        m, s = mean_se([side[seed][key] for seed in seeds])
        print(f"{key}: {name} = {m:.1f} +- {s:.1f}")
    mean, se = mean_se([other[s][key] - base[s][key] for s in seeds])
    n = len(seeds)
    print(f"{key}: {other_path} - {base_path} = {mean:+.1f} +- {se:.1f} over {n} shared episodes "
          f"({mean / se if se > 0 else float('nan'):+.1f} SE)")


if __name__ == "__main__":
    main(*sys.argv[1:])
