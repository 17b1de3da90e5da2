import shutil

import pytest
import torch

from rgg_ros.bundle import BundleError, save_bundle
from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.guidance.gap_bundle import load_gap_predictor, save_gap_bundle
from rgg_ros.guidance.gap_predictor import GapPredictor
from rgg_ros.planner import Planner


def test_gap_predictor_round_trip_and_refusal_beside_another_diffusion_bundle(tiny_bundle, make_tiny_config, tmp_path):
    planner = Planner.from_bundle(tiny_bundle)
    torch.manual_seed(0)
    predictor = GapPredictor(planner.diffusion.model)
    gap_dir = save_gap_bundle(tmp_path / "tiny-umaze-gap", predictor, planner.bundle_id, {"command": "test"})
    loaded, _ = load_gap_predictor(gap_dir, planner)
    x = torch.randn(2, planner.config.knots, 4)
    t = torch.zeros(2, dtype=torch.long)
    torch.testing.assert_close(loaded(x, t), predictor(x, t))
    # by default the planner looks for <bundle>-gap beside the bundle
    shutil.copytree(tiny_bundle, tmp_path / "tiny-umaze")
    rgg = Planner.from_bundle(tmp_path / "tiny-umaze", method="rgg")
    assert rgg.gap_predictor is not None and rgg.plan([-1, -1, 0, 0], [1, 1]).predicted_gap is not None

    cfg = make_tiny_config()
    torch.manual_seed(99)  # another diffusion model of the same shape
    other = save_bundle(tmp_path / "other", "diffuser", cfg.to_dict(), build_diffusion(cfg).state_dict())
    with pytest.raises(BundleError, match="belongs to diffusion bundle"):
        Planner.from_bundle(other, method="rgg", gap_bundle=gap_dir)
