import pytest
import torch

from rgg_ros.diffusion import TemporalUNet, UNetConfig
from rgg_ros.diffusion.traced_inference import (MAX_TRACES, TRACE_AFTER_CALLS, _TRACES, eager_inference,
                                                set_traced_inference)
from rgg_ros.guidance.attribution import attribution_map
from rgg_ros.guidance.gap_predictor import GapPredictor
from rgg_ros.guidance.value_function import ValueFunction

UNET = UNetConfig(dim=8, dim_mults=(1, 2))


def traced_unet(seed=0):
    torch.manual_seed(seed)
    net = TemporalUNet(5, 16, UNET).eval()
    set_traced_inference(net)
    return net


def is_traced(module, batch) -> bool:
    return any(not isinstance(v, int) and k[0][0] == batch for k, v in _TRACES.get(module, {}).items())


def call_until_traced(net, x, t):
    for _ in range(TRACE_AFTER_CALLS):
        out = net(x, t)
    return out


def test_a_traced_unet_returns_exactly_the_eager_output_and_traces_each_batch_size_once_called_enough():
    net = traced_unet()
    x, t = torch.randn(4, 16, 5), torch.tensor([0, 3, 7, 9])
    with torch.no_grad():
        expected = net.forward_eager(x, t)
        net(x, t)
        assert not is_traced(net, 4)          # one call: no trace yet
        out = call_until_traced(net, x, t)
        assert is_traced(net, 4) and not is_traced(net, 2)
        assert torch.equal(out, expected)
        x2 = torch.randn(2, 16, 5)
        assert torch.equal(call_until_traced(net, x2, t[:2]), net.forward_eager(x2, t[:2]))
        assert is_traced(net, 2)


def test_a_trace_reads_the_modules_own_weights_so_an_update_in_place_is_seen():
    net = traced_unet()
    x, t = torch.randn(3, 16, 5), torch.tensor([1, 2, 3])
    with torch.no_grad():
        call_until_traced(net, x, t)
        before = net(x, t)
        net.final_conv[1].bias.add_(1.0)
        after = net(x, t)
    assert torch.equal(after, net.forward_eager(x, t)) and not torch.equal(before, after)


def test_gradients_through_a_traced_value_function_are_the_eager_ones():
    torch.manual_seed(0)
    value = ValueFunction(5, 16, UNET).eval().requires_grad_(False)
    set_traced_inference(value)
    x, t = torch.randn(3, 16, 5), torch.tensor([0, 4, 8])

    def grad(fn):
        xx = x.clone().requires_grad_(True)
        return torch.autograd.grad(fn(xx, t).sum(), xx)[0]

    for _ in range(TRACE_AFTER_CALLS):
        traced = grad(value)
    assert is_traced(value, 3)
    assert torch.equal(traced, grad(value.forward_eager))


def test_the_module_runs_eagerly_where_a_trace_cannot_stand_in():
    net = traced_unet()
    x, t = torch.randn(2, 16, 5), torch.tensor([1, 2])
    net.train()                                    # training: batch statistics, dropout, grads of weights
    call_until_traced(net, x, t)
    assert not is_traced(net, 2)
    net.eval()
    seen = []
    handle = net.mid_block1.register_forward_hook(lambda *_: seen.append(1))
    with torch.no_grad():
        call_until_traced(net, x, t)
    assert not is_traced(net, 2) and len(seen) == TRACE_AFTER_CALLS   # a hook below it runs every call
    handle.remove()
    with torch.no_grad(), eager_inference(net):
        call_until_traced(net, x, t)
    assert not is_traced(net, 2)
    set_traced_inference(net, False)
    with torch.no_grad():
        call_until_traced(net, x, t)
    assert not is_traced(net, 2)


def test_tracing_is_off_unless_switched_on():
    torch.manual_seed(0)
    net = TemporalUNet(5, 16, UNET).eval()
    with torch.no_grad():
        call_until_traced(net, torch.randn(2, 16, 5), torch.tensor([1, 2]))
    assert net not in _TRACES


@pytest.mark.parametrize("method", ["gradcam", "deeplift", "saliency"])
def test_attributions_of_a_traced_gap_predictor_are_the_eager_ones(method):
    """Grad-CAM reads an inner activation and DeepLIFT swaps nonlinearities by hooks: both need
    the module itself, and get it."""
    torch.manual_seed(0)
    unet = TemporalUNet(5, 16, UNET)
    predictor = GapPredictor(unet).eval().requires_grad_(False)
    x, t = torch.randn(3, 16, 5, requires_grad=True), torch.tensor([0, 1, 2])
    expected, gap = attribution_map(predictor, x, t, method)
    set_traced_inference(predictor)
    for _ in range(TRACE_AFTER_CALLS + 1):
        got, got_gap = attribution_map(predictor, x, t, method)
    torch.testing.assert_close(got, expected, rtol=0, atol=0)
    torch.testing.assert_close(got_gap, gap, rtol=0, atol=0)


def test_at_most_max_traces_are_kept_per_module_the_least_recently_used_dropped():
    net = traced_unet()
    t = torch.tensor([1])
    with torch.no_grad():
        for batch in range(1, MAX_TRACES + 2):        # one batch size more than are kept
            call_until_traced(net, torch.randn(batch, 16, 5), t.repeat(batch))
            if batch == 2:
                net(torch.randn(1, 16, 5), t)         # batch 1 used again: batch 2 is now the oldest
    kept = sorted(k[0][0] for k, v in _TRACES[net].items() if not isinstance(v, int))
    assert kept == [1] + list(range(3, MAX_TRACES + 2))
