"""The planner's device: CPU by default with the same plans as before, numpy in and out, and the
CPU-only inference measures (traces, small-batch kernels) stepping aside off the CPU."""
import numpy as np
import pytest
import torch

from rgg_ros.diffusion.inference_mode import resolve_inference_mode
from rgg_ros.planner_factory import load_planner
from rgg_ros.planner_config import PlannerConfig, SamplerConfig

START, GOAL = np.array([-1.0, -1.0, 0.1, -0.2]), np.array([1.0, 1.0])   # U-Maze cells (3, 1), (1, 3)


def test_a_planner_on_device_cpu_plans_what_the_default_plans_bit_for_bit(tiny_bundle):
    default = load_planner(tiny_bundle, SamplerConfig("ddim", 4))
    on_cpu = load_planner(tiny_bundle, SamplerConfig("ddim", 4), device="cpu")
    assert default.device == on_cpu.device == torch.device("cpu")
    assert {p.device.type for p in on_cpu.diffusion.parameters()} == {"cpu"}
    a, b = default.plan(START, GOAL, seed=5), on_cpu.plan(START, GOAL, seed=5)
    assert isinstance(b.states, np.ndarray) and b.states.dtype == np.float64
    np.testing.assert_array_equal(a.states, b.states)
    np.testing.assert_array_equal(a.waypoints, b.waypoints)


def test_a_gap_planner_on_device_cpu_scores_what_the_default_scores(tiny_bundle_with_gap):
    cfg = PlannerConfig(method="rgg", sampler=SamplerConfig("ddim", 4))
    default, on_cpu = load_planner(tiny_bundle_with_gap, cfg), load_planner(tiny_bundle_with_gap, cfg,
                                                                                         device="cpu")
    a, b = default.plan(START, GOAL, seed=2), on_cpu.plan(START, GOAL, seed=2)
    np.testing.assert_array_equal(a.states, b.states)
    assert a.predicted_gap == b.predicted_gap and np.array_equal(a.attribution, b.attribution)
    assert {p.device.type for p in on_cpu.gap_predictor.parameters()} == {"cpu"}


def test_an_unavailable_device_is_refused_by_name(tiny_bundle, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ValueError, match="--device cuda: torch reports no CUDA device on this machine"):
        load_planner(tiny_bundle, device="cuda")


def test_the_noise_of_a_seed_is_drawn_on_the_cpu_whatever_the_model_device():
    from rgg_ros.diffusion.noise import standard_normal

    like = torch.zeros(1, device="meta")            # a model on another device
    z = standard_normal((2, 3), like, torch.Generator().manual_seed(4))
    assert z.device.type == "meta"
    np.testing.assert_array_equal(standard_normal((2, 3), torch.zeros(1), torch.Generator().manual_seed(4)).numpy(),
                                  torch.randn((2, 3), generator=torch.Generator().manual_seed(4)).numpy())


@pytest.mark.parametrize("mode", ["auto", "fast", "eager"])
def test_every_inference_mode_is_eager_off_the_cpu(mode):
    assert resolve_inference_mode(mode, True, torch.device("cuda")) == "eager"
    assert resolve_inference_mode(mode, False, "mps") == "eager"
    assert resolve_inference_mode(mode, True, torch.device("cpu")) == resolve_inference_mode(mode, True)


def test_the_small_batch_kernels_step_aside_for_a_tensor_off_the_cpu():
    from rgg_ros.diffusion.small_batch_conv import Conv1d, _image_layout_applies, set_small_batch_kernels

    conv = Conv1d(8, 8, 5, padding=2)
    set_small_batch_kernels(conv, True)
    with torch.no_grad():
        assert _image_layout_applies(conv, torch.zeros(4, 8, 16))
        assert not _image_layout_applies(conv, torch.zeros(4, 8, 16, device="meta"))
        meta = Conv1d(8, 8, 5, padding=2, device="meta")
        set_small_batch_kernels(meta, True)
        assert meta(torch.zeros(4, 8, 16, device="meta")).shape == (4, 8, 16)   # the standard convolution


def test_traces_step_aside_for_an_input_off_the_cpu():
    from torch import nn

    from rgg_ros.diffusion.traced_inference import _TRACES, TRACE_AFTER_CALLS, TracedInference, set_traced_inference

    class Double(TracedInference, nn.Module):
        def forward_eager(self, x, t):
            return 2 * x + t[:, None]

    m = Double().eval()
    set_traced_inference(m, True)
    for _ in range(TRACE_AFTER_CALLS + 1):
        m(torch.zeros(2, 3, device="meta"), torch.zeros(2, dtype=torch.long, device="meta"))
    assert not _TRACES.get(m)        # never counted, never traced
    for _ in range(TRACE_AFTER_CALLS):
        m(torch.zeros(2, 3), torch.zeros(2, dtype=torch.long))
    assert any(not isinstance(v, int) for v in _TRACES[m].values())   # on the CPU it is traced as before
