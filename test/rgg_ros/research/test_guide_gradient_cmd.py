"""`rgg research guide-gradient` end to end on the tiny bundle and its gap predictor."""
import re

from rgg_ros.cli.main import main
from rgg_ros.research.guide_gradient_cmd import diffusion_and_gap_bundles


def test_every_attribution_steers_by_the_true_gap_gradient_as_lambda_vanishes(tiny_bundle_with_gap, capsys):
    gap = f"{tiny_bundle_with_gap}-gap"
    assert diffusion_and_gap_bundles(gap) == (str(tiny_bundle_with_gap), gap)
    assert main(["research", "guide-gradient", "--bundle", gap, "--plans", "4"]) == 0
    out = capsys.readouterr().out
    cosines = [float(c) for c in re.findall(r"lambda -> 0: cosine ([0-9.]+)", out)]
    assert len(cosines) == 12        # 5 maps x (first order, exact) + saliency's two finite differences
    assert min(cosines) >= 0.9999
    assert main(["research", "guide-gradient", "--bundle", str(tiny_bundle_with_gap), "--attribution",
                 "deeplift", "--plans", "2"]) == 0
    assert capsys.readouterr().out.count("deeplift ") == 2
