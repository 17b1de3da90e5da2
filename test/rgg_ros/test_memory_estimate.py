"""The memory estimate: exact parameter counts, an upper bound within 4x of a measured peak, and a
configuration over the limit refused by name before anything is built."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from rgg_ros.memory_estimate import (HeadShape, MemoryLimitError, UNetShape, Workload, check_memory,
                                     default_memory_limit_mb, estimate_memory, head_parameters, resolve_limit_mb,
                                     unet_parameters)

SHAPES = [UNetShape(8, 4, 8, (1, 2), 5), UNetShape(96, 4, 32, (1, 2, 4), 5), UNetShape(32, 11, 16, (1, 2, 4, 8), 5),
          UNetShape(32, 39, 64, (1, 2, 4), 3)]
# the factor the estimate may lie above the measured peak (and never below it)
BOUND_FACTOR = 4.0


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: f"K{s.knots}-d{s.dim}-L{len(s.dim_mults)}")
def test_parameter_counts_are_the_networks_own(shape):
    from rgg_ros.diffusion.unet import TemporalUNet, UNetConfig
    from rgg_ros.guidance.gap_predictor import GapPredictor, GapPredictorConfig

    net = TemporalUNet(shape.transition_dim, shape.knots, UNetConfig(shape.dim, shape.dim_mults, shape.kernel_size))
    assert unet_parameters(shape) == sum(p.numel() for p in net.parameters())
    for head in (HeadShape(), HeadShape((1, 2), 4)):
        gap = GapPredictor(net, GapPredictorConfig(head.mid_divisors, head.head_hidden_div))
        assert head_parameters(shape, head) == sum(p.numel() for p in gap.parameters())


def test_the_gap_head_grows_with_the_square_of_the_knots():
    small, large = (UNetShape(k, 4, 32, (1, 2, 4), 5) for k in (1024, 4096))
    head_small, head_large = head_parameters(small, HeadShape()), head_parameters(large, HeadShape())
    assert head_large > 10 * head_small   # 4x the knots: ~16x the fully connected head


def test_guidance_gradients_and_more_candidates_need_more():
    shape = SHAPES[1]
    plain = estimate_memory(shape, Workload(candidates=8))
    guided = estimate_memory(shape, Workload(candidates=8, guide_gap=True, gap_net=HeadShape()))
    more = estimate_memory(shape, Workload(candidates=64))
    restored = estimate_memory(shape, Workload(candidates=8, restorations=10))
    assert guided.planning > plain.planning and more.planning == pytest.approx(8 * plain.planning, rel=0.01)
    assert restored.phases["restoration"] > plain.phases["sampling"]
    with pytest.raises(ValueError, match="gap_net"):
        Workload(candidates=1, guide_gap=True)


def test_an_estimate_over_the_limit_is_refused_naming_both():
    est = estimate_memory(UNetShape(4096, 39, 512, (1, 2, 4, 8), 5), Workload(candidates=64))
    with pytest.raises(MemoryLimitError, match=r"the big one needs an estimated [\d,]+ MB .* more than max_memory_mb 2,048"):
        check_memory(est, 2048, "the big one")
    check_memory(est, est.total_mb + 1, "the big one")


def test_the_default_limit_is_half_of_the_available_memory(tmp_path):
    meminfo = tmp_path / "meminfo"
    meminfo.write_text("MemTotal:       8000000 kB\nMemFree:        1000 kB\nMemAvailable:   4096000 kB\n")
    assert default_memory_limit_mb(str(meminfo)) == pytest.approx(2000.0)
    assert default_memory_limit_mb(str(tmp_path / "missing")) > 0      # physical memory, from sysconf
    assert resolve_limit_mb(0) == resolve_limit_mb(None) > 0
    assert resolve_limit_mb(512) == 512.0
    with pytest.raises(ValueError, match="max_memory_mb must be a finite number > 0"):
        resolve_limit_mb(-1)


# The child builds a random-weight Maze2D bundle of the given shape, plans once with the same
# method at 2 candidates (imports and torch's one-off caches), then reads its resident memory,
# builds the planner anew and plans with the measured candidates: the growth of its peak (VmHWM)
# over the resident memory before is the planner's. VmHWM counts pages touched, so it is robust to
# a loaded machine: only the time changes.
MEASURE = r"""
import json, re, sys, tempfile
from pathlib import Path
import torch
from rgg_ros.bundle import bundle_hash, save_bundle
from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
from rgg_ros.diffusion.normalizers import LimitsNormalizer
from rgg_ros.diffusion.unet import UNetConfig
from rgg_ros.guidance.gap_bundle import default_gap_bundle, save_gap_bundle
from rgg_ros.guidance.gap_predictor import GapPredictor
from rgg_ros.model_config import DiffuserConfig
from rgg_ros.planner_config import PlannerConfig, SamplerConfig, SelectionConfig
from rgg_ros.planner_factory import make_planner, memory_budget

def status_mb(key):
    return int(re.search(key + r":\s+(\d+) kB", open("/proc/self/status").read()).group(1)) / 1024

spec = json.loads(sys.argv[1])
norm = LimitsNormalizer(mins=[-1.5, -1.5, -5, -5], maxs=[1.5, 1.5, 5, 5])
cfg = DiffuserConfig(env="maze2d-umaze", horizon=spec["knots"], stride=1, unet=UNetConfig(dim=32, dim_mults=(1, 2, 4)),
                     diffusion=DiffusionConfig(n_timesteps=8), normalizer=norm.to_dict())
torch.manual_seed(0)
model = build_diffusion(cfg)
bundle = save_bundle(Path(tempfile.mkdtemp()) / "b", "diffuser", cfg.to_dict(), model.state_dict(), training={})
gap = None
if spec["gap"]:
    gap = default_gap_bundle(str(bundle))
    save_gap_bundle(gap, GapPredictor(model.model), bundle_hash(bundle), {})
del model
sampler = SamplerConfig("ddim", 2)
config = PlannerConfig(method=spec["method"], sampler=sampler, selection=SelectionConfig(n_samples=spec["n"]))
warm = PlannerConfig(method=spec["method"], sampler=sampler, selection=SelectionConfig(n_samples=2))
start, goal = [-1.0, -1.0, 0.0, 0.0], [-1.0, 1.0]
make_planner(bundle, warm, gap_bundle=gap, inference="eager").plan(start, goal)
estimate = memory_budget(bundle, config, gap_bundle=gap).estimate().total_mb
before = status_mb("VmRSS")
make_planner(bundle, config, gap_bundle=gap, inference="eager").plan(start, goal)
print(json.dumps({"measured_mb": status_mb("VmHWM") - before, "estimate_mb": estimate}))
"""


@pytest.mark.parametrize("spec", [{"method": "gap-rank", "n": 48, "knots": 256, "gap": False},
                                  {"method": "rgg", "n": 64, "knots": 256, "gap": True}], ids=lambda s: s["method"])
def test_the_estimate_bounds_the_measured_peak_within_a_factor_of_four(spec):
    out = subprocess.run([sys.executable, "-c", MEASURE, json.dumps(spec)], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["measured_mb"] > 100, r     # big enough that the planner's own memory dominates the reading
    assert r["measured_mb"] <= r["estimate_mb"] <= BOUND_FACTOR * r["measured_mb"], r


def _forged_horizon(tiny_bundle, tmp_path) -> Path:
    """The tiny bundle told it plans 4,096 knots (its hash recomputed): every field within the
    limits the schema serves, and its convolutions load whatever the horizon."""
    import shutil

    from rgg_ros.bundle import config_content_hash

    b = Path(shutil.copytree(tiny_bundle, tmp_path / "forged"))
    cfg = json.loads((b / "config.json").read_text())
    cfg["model"]["horizon"] = 4096 * cfg["model"]["stride"]
    cfg["content_sha256"] = config_content_hash(cfg)
    (b / "config.json").write_text(json.dumps(cfg))
    return b


def test_a_forged_horizon_within_the_limits_is_refused_by_its_estimate_before_any_network(tiny_bundle, tmp_path,
                                                                                        monkeypatch):
    import rgg_ros.planner_factory as factory
    from rgg_ros.planner_config import PlannerConfig, SelectionConfig

    forged = _forged_horizon(tiny_bundle, tmp_path)
    monkeypatch.setattr(factory, "load_diffusion_bundle", lambda *a, **k: pytest.fail("built before the check"))
    with pytest.raises(MemoryLimitError, match=r"with 64 candidates of 4096 knots needs an estimated [\d,]+ MB .*"
                                               r"more than max_memory_mb 64"):
        factory.make_planner(forged, PlannerConfig(method="gap-rank", selection=SelectionConfig(n_samples=64)),
                             gap_bundle=None, max_memory_mb=64)


def test_a_plan_drawing_more_candidates_than_fit_is_refused(tiny_bundle):
    from rgg_ros.planner import PlanningInputError
    from rgg_ros.planner_config import PlannerConfig
    from rgg_ros.planner_factory import make_planner, memory_budget

    config = PlannerConfig(method="diffuser")
    budget = memory_budget(tiny_bundle, config)
    one, many = budget.estimate(1).total_mb, budget.estimate(64).total_mb
    assert many > 2 * one      # the tiny model's weights are small beside 64 plans' activations
    planner = make_planner(tiny_bundle, config, gap_bundle=None, max_memory_mb=(one + many) / 2)
    assert planner.plan([-1.0, -1.0, 0.0, 0.0], [-1.0, 1.0], n_samples=1).states.shape[0] == 8
    with pytest.raises(PlanningInputError, match="with 64 candidates .* more than max_memory_mb") as e:
        planner.plan([-1.0, -1.0, 0.0, 0.0], [-1.0, 1.0], n_samples=64)
    assert e.value.code == "INVALID_INPUT"
