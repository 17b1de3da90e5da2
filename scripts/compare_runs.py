#!/usr/bin/env python3
"""Do two sets of `rgg eval` result JSONs agree episode by episode?

usage: scripts/compare_runs.py BASE_DIR NEW_DIR
For every JSON in NEW_DIR with a namesake in BASE_DIR: how many episodes have the same return,
artifact and wall-contact flags and the same predicted gap (to 1e-5, where the base run had a gap
predictor loaded), and both summaries. Exits 1
when any episode differs, so a refactoring can be checked against results of the code before it.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

EPISODE_KEYS = ("return", "artifact", "artifact_inflated", "wall_contact", "contact_step",   # Maze2D
                "steps", "fell", "dynamic_error", "infeasible_plan_rate")                      # locomotion
GAP_TOLERANCE = 1e-5


def same_episode(a: dict, b: dict) -> bool:
    """Same outcome; the predicted gap must agree where both runs had a gap predictor loaded."""
    ga, gb = a.get("predicted_gap"), b.get("predicted_gap")
    gaps_agree = ga is None or (gb is not None and abs(ga - gb) < GAP_TOLERANCE)
    keys = [k for k in EPISODE_KEYS if k in a or k in b]
    return gaps_agree and all(a.get(k) == b.get(k) for k in keys)


def summary(d: dict) -> str:
    if "score_strict_walls" not in d:      # locomotion
        return f"score {d['score']['mean']:.2f}, falls {100 * d['fall_rate']:.1f}%"
    return (f"score {d['score']['mean']:.2f}, strict {d['score_strict_walls']['mean']:.2f}, "
            f"artifacts {100 * d['artifact_rate']:.1f}%, collisions {100 * d['collision_rate']:.1f}%")


def main(base_dir: str, new_dir: str) -> int:
    differ = 0
    for new in sorted(Path(new_dir).glob("*.json")):
        base = Path(base_dir) / new.name
        if not base.is_file():
            print(f"{new.name}: no namesake in {base_dir}")
            continue
        a, b = json.loads(base.read_text()), json.loads(new.read_text())
        same = sum(same_episode(x, y) for x, y in zip(a["per_episode"], b["per_episode"]))
        n = max(len(a["per_episode"]), len(b["per_episode"]))
        differ += n - same
        print(f"{new.name}: {same}/{n} episodes identical; before: {summary(a)}; after: {summary(b)}")
    return 1 if differ else 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    sys.exit(main(*sys.argv[1:]))
