"""On the shipped gap predictors whose RGG+ row uses saliency: the finite-difference TV gradient is
the exact one (the TV term of the guide's gradient to 1%), at noisy plans and steps the sampler guides."""
from dataclasses import replace

import pytest
import torch

from rgg_ros.bundle import shipped_bundles
from rgg_ros.guidance.rgg_guidance import RGGGuide

SALIENCY_ROWS = ["hopper-medium", "walker2d-medium-replay"]


@pytest.mark.parametrize("bundle", SALIENCY_ROWS)
def test_the_finite_difference_guide_gradient_is_the_exact_one(bundle):
    if bundle not in shipped_bundles() or f"{bundle}-gap" not in shipped_bundles():
        pytest.skip(f"shipped bundles {bundle} / {bundle}-gap are absent")
    from rgg_ros.domains import domain_for
    from rgg_ros.planner_factory import make_planner

    planner = make_planner(bundle, domain_for(bundle).planner_defaults("rgg+"))
    cfg = planner.guidance
    assert cfg.attribution == "saliency"
    torch.manual_seed(0)
    x = torch.randn(4, planner.config.knots, planner.config.transition_dim)
    for step in (3, 9, 15):
        t = torch.full((4,), step)
        out = [RGGGuide(planner.guide.predictor, replace(cfg, tv_mode=mode), cfg.lambda_,
                        value_function=planner.guide.value_function).gradients(x, {}, t)
               for mode in ("exact", "finite_difference", "first_order", "forward_difference")]
        torch.testing.assert_close(out[1][0], out[0][0])
        # first-order TV of a saliency map has no gradient: exact - first order is the TV term alone
        tv_term = (out[0][1] - out[2][1]).norm()
        assert tv_term > 0 and ((out[1][1] - out[0][1]).norm() / tv_term).item() < 1e-2
        assert ((out[3][1] - out[0][1]).norm() / tv_term).item() < 1e-2
