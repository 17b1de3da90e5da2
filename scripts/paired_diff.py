"""Paired difference of two `rgg eval` results on the same episode seeds:
python scripts/paired_diff.py BASE.json OTHER.json [KEY]   (KEY: score (default), score_strict)

Prints mean(OTHER - BASE) +- its standard error over the shared episodes, and how many SE that
is: the same seeds make the paired SE much smaller than the two unpaired SEs suggest."""
import json
import math
import sys


def episodes(path):
    r = json.load(open(path))
    return {e["seed"]: e for e in r["per_episode"]}


def main(base_path, other_path, key="score"):
    base, other = episodes(base_path), episodes(other_path)
    seeds = sorted(set(base) & set(other))
    if not seeds:
        sys.exit(f"no shared episode seeds between {base_path} and {other_path}")
    d = [other[s][key] - base[s][key] for s in seeds]
    n = len(d)
    mean = sum(d) / n
    se = math.sqrt(sum((x - mean) ** 2 for x in d) / (n - 1) / n) if n > 1 else float("nan")
    print(f"{key}: {other_path} - {base_path} = {mean:+.1f} +- {se:.1f} over {n} shared episodes "
          f"({mean / se if se > 0 else float('nan'):+.1f} SE)")


if __name__ == "__main__":
    main(*sys.argv[1:])
