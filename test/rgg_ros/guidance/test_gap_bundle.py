import shutil

import pytest
import torch

from rgg_ros.bundle import BundleError, save_bundle
from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.guidance.gap_bundle import load_gap_predictor, save_gap_bundle
from rgg_ros.guidance.gap_predictor import GapPredictor
from rgg_ros.planner_factory import load_planner
from rgg_ros.planner_config import PlannerConfig


def test_gap_predictor_round_trip_and_refusal_beside_another_diffusion_bundle(tiny_bundle, make_tiny_config, tmp_path):
    planner = load_planner(tiny_bundle)
    torch.manual_seed(0)
    predictor = GapPredictor(planner.diffusion.model)
    gap_dir = save_gap_bundle(tmp_path / "tiny-umaze-gap", predictor, planner.bundle_id, {"command": "test"})
    loaded, _ = load_gap_predictor(gap_dir, planner)
    x = torch.randn(2, planner.config.knots, 4)
    t = torch.zeros(2, dtype=torch.long)
    torch.testing.assert_close(loaded(x, t), predictor(x, t))
    # by default the planner looks for <bundle>-gap beside the bundle
    shutil.copytree(tiny_bundle, tmp_path / "tiny-umaze")
    rgg = load_planner(tmp_path / "tiny-umaze", PlannerConfig(method="rgg"))
    assert rgg.gap_predictor is not None and rgg.plan([-1, -1, 0, 0], [1, 1]).predicted_gap is not None

    cfg = make_tiny_config()
    torch.manual_seed(99)  # another diffusion model of the same shape
    other = save_bundle(tmp_path / "other", "diffuser", cfg.to_dict(), build_diffusion(cfg).state_dict())
    with pytest.raises(BundleError, match="belongs to diffusion bundle"):
        load_planner(other, PlannerConfig(method="rgg"), gap_bundle=gap_dir)


def test_a_gap_predictor_is_refused_beside_the_same_weights_under_another_config(tiny_bundle, tmp_path):
    """The diffusion bundle's identity covers its config: its weights re-labelled for another map
    are another model, and the gap predictor trained for the first is refused beside it."""
    import json

    from safetensors.torch import load_file

    planner = load_planner(tiny_bundle)
    torch.manual_seed(0)
    gap_dir = save_gap_bundle(tmp_path / "g", GapPredictor(planner.diffusion.model), planner.bundle_id, {})
    cfg = json.loads((tiny_bundle / "config.json").read_text())
    cfg["model"]["env"] = "maze2d-medium"
    relabelled = save_bundle(tmp_path / "medium", "diffuser", cfg["model"], load_file(str(tiny_bundle / "model.safetensors")))
    with pytest.raises(BundleError, match="belongs to diffusion bundle"):
        load_gap_predictor(gap_dir, load_planner(relabelled))


def test_gap_predictor_fields_that_do_not_fit_the_model_are_refused_by_name(tiny_bundle, tmp_path):
    import json

    from rgg_ros.bundle import config_content_hash

    planner = load_planner(tiny_bundle)
    gap_dir = save_gap_bundle(tmp_path / "g", GapPredictor(planner.diffusion.model), planner.bundle_id, {})
    for divisors, named in (([0, 4], r"model\.gap_predictor\.mid_divisors\[0\]"),
                            ([4096, 4], "model.gap_predictor does not fit")):
        cfg = json.loads((gap_dir / "config.json").read_text())
        cfg["model"]["gap_predictor"]["mid_divisors"] = divisors
        cfg["content_sha256"] = config_content_hash(cfg)
        (gap_dir / "config.json").write_text(json.dumps(cfg))
        with pytest.raises(BundleError, match=named):
            load_gap_predictor(gap_dir, planner)
