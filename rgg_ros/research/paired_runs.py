"""Two or more ``rgg eval`` results on the same episodes, side by side with their paired differences.

``python -m rgg_ros.research.paired_runs BASE.json OTHER.json ...``: for each run its score +- SE,
wall-contact rate, and the paired differences (score, wall contact) against BASE over the episode
seeds they share, each with its standard error; refused when a run shares no episodes with BASE.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from rgg_ros.research.result_summary import PER_EPISODE_KEY, paired_difference


def _per_episode(result: dict, key: str) -> dict[int, float]:
    return {int(e["seed"]): float(e[key]) for e in result[PER_EPISODE_KEY]}


def paired_table(paths: list[Path]) -> str:
    """The comparison as text, the first run the baseline (ValueError naming a run it cannot pair)."""
    runs = [(Path(p), json.loads(Path(p).read_text())) for p in paths]
    base = runs[0][1]
    lines = [f"{'run':28s} {'episodes':>8s} {'score':>14s} {'wall contact':>12s} {'score - base':>16s} "
             f"{'contact - base':>16s}"]
    for path, r in runs:
        scores = paired_difference(_per_episode(base, "score"), _per_episode(r, "score"))
        contacts = paired_difference(_per_episode(base, "wall_contact"), _per_episode(r, "wall_contact"))
        if scores is None or contacts is None:
            raise ValueError(f"{path} shares fewer than two episode seeds with {runs[0][0]}: nothing to pair")
        contact_rate = sum(bool(e["wall_contact"]) for e in r[PER_EPISODE_KEY]) / len(r[PER_EPISODE_KEY])
        lines.append(f"{path.stem:28s} {len(r[PER_EPISODE_KEY]):8d} {r['score']['mean']:7.1f} +- {r['score']['se']:4.1f} "
                     f"{contact_rate:12.3f} {scores[0]:+7.2f} +- {scores[1]:5.2f} {contacts[0]:+7.3f} +- {contacts[1]:5.3f}")
    lines.append(f"(paired over the episode seeds each run shares with {runs[0][0].name}; SE of the mean difference)")
    return "\n".join(lines)


if __name__ == "__main__":
    if len(sys.argv) < 3:
        sys.exit("usage: python -m rgg_ros.research.paired_runs BASE.json OTHER.json ...")
    print(paired_table([Path(a) for a in sys.argv[1:]]))
