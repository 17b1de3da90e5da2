import pytest
import torch
from torch import nn

from rgg_ros.diffusion import TemporalUNet, UNetConfig
from rgg_ros.diffusion.small_batch_conv import (IM2COL_CHANNELS, IM2COL_MIN_LENGTH, IM2COL_POSITIONS,
                                               SMALL_BATCH_POSITIONS, Conv1d, ConvTranspose1d, _im2col_applies,
                                               set_small_batch_kernels)


def pair(cls, base, *args, **kwargs):
    torch.manual_seed(0)
    ours = cls(*args, **kwargs)
    ref = base(*args, **kwargs)
    ref.load_state_dict(ours.state_dict())   # the same parameter names and shapes as torch's
    set_small_batch_kernels(ours)
    return ours, ref


@pytest.mark.parametrize("cls,base,args,kwargs", [
    (Conv1d, nn.Conv1d, (6, 8, 5), {"padding": 2}),
    (Conv1d, nn.Conv1d, (8, 8, 3), {"stride": 2, "padding": 1}),
    (Conv1d, nn.Conv1d, (8, 3, 1), {}),
    (ConvTranspose1d, nn.ConvTranspose1d, (8, 8, 4), {"stride": 2, "padding": 1}),
])
def test_the_image_layout_computes_the_standard_convolution(cls, base, args, kwargs):
    ours, ref = pair(cls, base, *args, **kwargs)
    x = torch.randn(5, args[0], 16)
    with torch.no_grad():
        torch.testing.assert_close(ours(x), ref(x), rtol=1e-5, atol=1e-5)


def test_the_image_layout_is_taken_only_without_gradient_for_small_batches_of_more_than_one(monkeypatch):
    ours, ref = pair(Conv1d, nn.Conv1d, 4, 4, 3, padding=1)
    calls = []
    real = torch.nn.functional.conv2d
    monkeypatch.setattr(torch.nn.functional, "conv2d", lambda *a, **k: calls.append(1) or real(*a, **k))
    with torch.no_grad():
        ours(torch.randn(4, 4, 8))
        assert len(calls) == 1
        ours(torch.randn(1, 4, 8))                                    # one sequence: standard
        ours(torch.randn(2, 4, SMALL_BATCH_POSITIONS))                # too many positions: standard
        set_small_batch_kernels(ours, False)
        ours(torch.randn(4, 4, 8))                                    # switched off: standard
    assert len(calls) == 1
    set_small_batch_kernels(ours)
    x = torch.randn(4, 4, 8, requires_grad=True)
    g_ours = torch.autograd.grad(ours(x).sum(), x)[0]                 # with gradient: another kernel
    assert len(calls) == 1
    torch.testing.assert_close(g_ours, torch.autograd.grad(ref(x).sum(), x)[0])


@pytest.mark.parametrize("stride,padding,kernel", [(1, 2, 5), (2, 1, 3), (1, 0, 1)])
def test_with_gradient_narrow_layers_take_im2col_and_give_the_standard_gradient(stride, padding, kernel):
    ours, ref = pair(Conv1d, nn.Conv1d, 6, IM2COL_CHANNELS, kernel, stride=stride, padding=padding)
    x = torch.randn(4, 6, 16, requires_grad=True)
    assert _im2col_applies(ours, x)
    torch.testing.assert_close(ours(x), ref(x), rtol=1e-5, atol=1e-5)
    go = torch.randn_like(ref(x))
    torch.testing.assert_close(torch.autograd.grad(ours(x), x, go)[0], torch.autograd.grad(ref(x), x, go)[0],
                               rtol=1e-5, atol=1e-5)
    wide, _ = pair(Conv1d, nn.Conv1d, 6, IM2COL_CHANNELS + 1, kernel, stride=stride, padding=padding)
    assert not _im2col_applies(wide, x)                 # oneDNN is faster there
    assert not _im2col_applies(ours, x[:1])             # one sequence: the standard kernel is fast
    assert not _im2col_applies(ours, torch.randn(4, 6, IM2COL_MIN_LENGTH // 2, requires_grad=True))
    assert not _im2col_applies(ours, torch.randn(IM2COL_POSITIONS // 16 + 1, 6, 16, requires_grad=True))
    with torch.no_grad():
        assert not _im2col_applies(ours, x)             # without gradient: the image layout


def test_a_unet_with_the_image_layout_predicts_what_it_predicts_without():
    torch.manual_seed(0)
    net = TemporalUNet(5, 32, UNetConfig(dim=8, dim_mults=(1, 2, 4))).eval()
    x, t = torch.randn(8, 32, 5), torch.arange(8)
    with torch.no_grad():
        standard = net(x, t)
        set_small_batch_kernels(net)
        torch.testing.assert_close(net(x, t), standard, rtol=1e-5, atol=1e-5)
