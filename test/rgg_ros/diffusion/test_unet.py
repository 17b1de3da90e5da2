import json
from dataclasses import asdict

import pytest
import torch

from rgg_ros.diffusion import TemporalUNet, UNetConfig


@pytest.mark.parametrize("horizon,dim_mults", [
    (16, (1, 2)), (16, (1, 2, 4)), (32, (1, 2, 4)), (32, (1, 4, 8)), (24, (1, 2, 4, 8)), (18, (1,)),
])
def test_forward_keeps_shape(horizon, dim_mults):
    torch.manual_seed(0)
    net = TemporalUNet(transition_dim=6, horizon=horizon, cfg=UNetConfig(dim=8, dim_mults=dim_mults))
    x = torch.randn(3, horizon, 6)
    t = torch.tensor([0, 5, 9])
    out = net(x, t)
    assert out.shape == (3, horizon, 6)
    assert torch.isfinite(out).all()


def test_output_depends_on_time_step():
    torch.manual_seed(0)
    net = TemporalUNet(4, 16, UNetConfig(dim=8, dim_mults=(1, 2)))
    x = torch.randn(1, 16, 4).repeat(2, 1, 1)
    out = net(x, torch.tensor([0, 40]))
    assert not torch.allclose(out[0], out[1])


def test_bad_horizon_names_the_numbers():
    with pytest.raises(ValueError, match=r"horizon 18 .*= 4"):
        TemporalUNet(4, 18, UNetConfig(dim=8, dim_mults=(1, 2, 4)))


def test_groups_must_divide_channels():
    with pytest.raises(ValueError, match="groups"):
        UNetConfig(dim=12, groups=8)


def test_diffuser_attribute_names():
    net = TemporalUNet(4, 16, UNetConfig(dim=8, dim_mults=(1, 2, 4)))
    for name in ("time_mlp", "downs", "mid_block1", "mid_block2", "ups", "final_conv"):
        assert hasattr(net, name)
    assert len(net.downs) == 3 and len(net.ups) == 2
    assert isinstance(net.downs[-1][2], torch.nn.Identity)


def test_encode_returns_what_enters_the_mid_block():
    torch.manual_seed(0)
    cfg = UNetConfig(dim=8, dim_mults=(1, 2, 4))
    net = TemporalUNet(4, 32, cfg)
    x, t = torch.randn(2, 32, 4), torch.tensor([1, 7])
    seen = {}
    net.mid_block1.register_forward_pre_hook(lambda mod, args: seen.update(h=args[0], t=args[1]))
    net(x, t)
    h, t_emb = net.encode(x, t)
    assert h.shape == (2, 8 * 4, 32 // 4)
    assert t_emb.shape == (2, 8)
    assert torch.equal(h, seen["h"]) and torch.equal(t_emb, seen["t"])


def test_config_json_round_trip():
    cfg = UNetConfig(dim=16, dim_mults=(1, 4, 8), kernel_size=3, groups=4)
    d = json.loads(json.dumps(asdict(cfg)))
    assert d["dim_mults"] == [1, 4, 8]
    assert UNetConfig.from_dict(d) == cfg
