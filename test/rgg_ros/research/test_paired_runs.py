import json

import pytest

from rgg_ros.research.paired_runs import paired_table


def run(path, scores, contacts, seed0=0):
    eps = [{"seed": seed0 + i, "score": s, "wall_contact": c} for i, (s, c) in enumerate(zip(scores, contacts))]
    mean = sum(scores) / len(scores)
    path.write_text(json.dumps({"per_episode": eps, "score": {"mean": mean, "se": 0.0}}))
    return path


def test_paired_differences_are_per_shared_episode(tmp_path):
    base = run(tmp_path / "base.json", [10.0, 20.0, 30.0], [False, True, False])
    other = run(tmp_path / "other.json", [11.0, 22.0, 33.0], [False, False, False])
    text = paired_table([base, other])
    row = next(line for line in text.splitlines() if line.startswith("other"))
    assert "+2.00 +-  0.58" in row and "-0.333 +- 0.333" in row and "0.000" in row


def test_runs_on_other_episodes_are_refused(tmp_path):
    base = run(tmp_path / "base.json", [1.0, 2.0], [False, False])
    other = run(tmp_path / "other.json", [1.0, 2.0], [False, False], seed0=100)
    with pytest.raises(ValueError, match="shares fewer than two episode seeds"):
        paired_table([base, other])
