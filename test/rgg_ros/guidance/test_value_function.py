import shutil

import pytest
import torch

from rgg_ros.bundle import BundleError
from rgg_ros.diffusion.guided_step import guided_update
from rgg_ros.diffusion.unet import UNetConfig
from rgg_ros.guidance.value_bundle import load_value_function, save_value_bundle
from rgg_ros.guidance.value_function import ValueConfig, ValueFunction
from rgg_ros.guidance.value_guidance import ValueGuide
from rgg_ros.planner_factory import load_diffusion_bundle
from rgg_ros.planner_config import GuidanceConfig

UNET = UNetConfig(dim=8, dim_mults=(1, 2))


def test_j_is_the_standardized_head_in_return_units_and_trains_its_whole_network():
    torch.manual_seed(0)
    v = ValueFunction(14, 8, UNET, ValueConfig(target_mean=300.0, target_std=20.0))
    x, t = torch.randn(3, 8, 14), torch.tensor([0, 3, 7])
    torch.testing.assert_close(v(x, t), 300.0 + 20.0 * v.standardized(x, t))
    assert all(p.requires_grad for p in v.parameters())   # Diffuser's J has no frozen part
    with pytest.raises(ValueError, match="target_std"):
        ValueConfig(target_std=0.0)


def test_one_guided_step_raises_j():
    torch.manual_seed(1)
    v = ValueFunction(14, 8, UNET).eval()
    guide = ValueGuide(v, GuidanceConfig(alpha=0.1, t_stopgrad=0, n_guide_steps=1))
    x, t = torch.randn(4, 8, 14), torch.full((4,), 5)
    before = v(x, t)
    x2, _ = guided_update(x, {0: x[:, 0, 3:]}, t, guide, torch.full((1, 1, 1), 0.05), action_dim=3)
    assert torch.all(v(x2, t) > before)
    torch.testing.assert_close(x2[:, 0, 3:], x[:, 0, 3:])        # the inpainted start never moves
    frozen, _ = guided_update(x, {}, torch.full((4,), 1), ValueGuide(v, GuidanceConfig(alpha=0.1, t_stopgrad=2)),
                              torch.ones(1, 1, 1), action_dim=3)
    torch.testing.assert_close(frozen, x)                          # below t_stopgrad: no guidance


def test_value_bundles_round_trip_and_refuse_another_plan_space(tiny_hopper_bundle, tmp_path):
    base = load_diffusion_bundle(tiny_hopper_bundle)
    value, vid = load_value_function(f"{tiny_hopper_bundle}-value", base)
    x = torch.randn(2, base.config.knots, base.config.transition_dim)
    assert value(x, torch.zeros(2, dtype=torch.long)).shape == (2,) and len(vid) == 64
    other = tmp_path / "other-value"
    save_value_bundle(other, value, "0" * 64, {"command": "test"})
    with pytest.raises(BundleError, match="another plan space"):
        load_value_function(other, base)
    shutil.copytree(tiny_hopper_bundle, tmp_path / "gapless")
    with pytest.raises(BundleError, match="not a value_function"):
        load_value_function(tmp_path / "gapless", base)
