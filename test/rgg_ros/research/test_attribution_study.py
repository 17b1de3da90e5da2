"""Attribution localization: hand-checked metrics and the `rgg research attribution` command end to end."""
import json

import numpy as np
import pytest

from rgg_ros.cli.main import main
from rgg_ros.research.attribution_study import localization, near_crossing
from sim_bridge.data.collect import collect_maze2d
from sim_bridge.data.dataset_io import save_dataset


def test_near_crossing_widens_by_the_tolerance():
    c = np.zeros((1, 7), dtype=bool)
    c[0, 3] = True
    assert near_crossing(c, 0).nonzero()[1].tolist() == [3]
    assert near_crossing(c, 2).nonzero()[1].tolist() == [1, 2, 3, 4, 5]


def test_localization_by_hand():
    crossings = np.zeros((3, 6), dtype=bool)
    crossings[0, 2] = crossings[1, 4] = True   # plan 2 crosses nothing: left out
    maps = np.array([[0, 1, 5, 1, 0, 0],       # peak on the crossing: a hit, crossing ranked first
                     [9, 0, 0, 0, 1, 0],       # peak far away: a miss, crossing ranked 2nd of 6
                     [0, 0, 0, 0, 0, 0]], dtype=float)
    r = localization(maps, crossings, tolerance=0)
    assert r["artifact_plans"] == 2
    assert r["pointing_hit_rate"] == pytest.approx(0.5)
    assert r["pointing_chance"] == pytest.approx(1 / 6)
    # pooled, per-plan scaled values: positives 1.0 and 1/9; 10 negatives
    neg = np.array([0, 0.2, 0.2, 0, 0, 1.0, 0, 0, 0, 0])
    expected = (np.sum(1.0 > neg) + 0.5 * np.sum(1.0 == neg) + np.sum(1 / 9 > neg)) / 20
    assert r["transition_auroc"] == pytest.approx(expected)
    assert localization(maps, np.zeros_like(crossings))["transition_auroc"] is None


def test_attribution_command_writes_json_and_figures(tiny_bundle_with_gap, tmp_path):
    arrays, _, params = collect_maze2d("maze2d-umaze", 2000, seed=0, progress=False)
    data = save_dataset(tmp_path, "maze2d-umaze", arrays, params)
    out = tmp_path / "attr" / "umaze.json"
    assert main(["research", "attribution", "--bundle", str(tiny_bundle_with_gap), "--plans", "40", "--seed", "1",
                 "--data", str(data), "--methods", "gradcam,saliency", "--out", str(out)]) == 0
    res = json.loads(out.read_text())
    assert res["plans"] == 40 and set(res["methods"]) == {"gradcam", "saliency"}
    assert (tmp_path / "attr" / "umaze_gradcam.png").is_file()
    assert main(["research", "attribution", "--bundle", str(tiny_bundle_with_gap), "--plans", "4", "--methods", "cam",
                 "--data", str(data), "--out", str(out)]) == 2
