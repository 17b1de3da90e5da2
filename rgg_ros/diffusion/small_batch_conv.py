"""1-D convolutions with kernels chosen for small batches, for the planner's inference.

On CPU, oneDNN (PyTorch's default convolution) handles a batch of a few short sequences at several
times the cost of one sequence: at a control step's sizes (8 candidates x 32 knots, 16-128
channels) the U-Net's convolutions run 2-3x slower than the same arithmetic laid out otherwise.
Where a module allows it (``set_small_batch_kernels``), a convolution of a batch of more than one
takes
- without gradient (the denoiser, the rankings), up to ``SMALL_BATCH_POSITIONS`` batch x length
  positions: oneDNN on the batch laid out as one 2-D image whose rows are the sequences, with a
  kernel of height 1;
- with gradient (the guide gradients), up to ``IM2COL_CHANNELS`` channels over sequences of at
  least ``IM2COL_MIN_LENGTH`` and up to ``IM2COL_POSITIONS`` positions: PyTorch's own im2col +
  GEMM kernel, which there runs forward and backward in about half oneDNN's time (wider layers,
  shorter sequences and larger batches are slower with it, and keep oneDNN);
and the standard convolution everywhere else, the crossovers measured on 2 CPU cores. Same weights
and parameter names; results equal up to float rounding (~1e-6). A tensor on any other device
(CUDA, MPS) always takes the standard convolution.
"""
from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

# The crossovers, as `rgg bench conv` measures them (kernel 5, one thread): the image layout takes
# 0.41-0.93 of the standard time at batch 8 over 4-32 knots, 0.89 at 32 x 32 positions, 1.17x at
# 64 x 32; im2col forward + backward 0.51-0.65 of it at 14-32 channels over 16-32 knots, but 2.2x at
# 64 channels, 5.5x at 128, no gain over 4 knots, and about even from 512 to 1024 positions
SMALL_BATCH_POSITIONS = 1024
IM2COL_CHANNELS = 32
IM2COL_MIN_LENGTH = 16
IM2COL_POSITIONS = 512


def set_small_batch_kernels(module: nn.Module, on: bool = True) -> None:
    """Allow (or forbid) the small-batch kernels in every convolution of ``module``."""
    for m in module.modules():
        if isinstance(m, (Conv1d, ConvTranspose1d)):
            m.small_batch_kernels = bool(on)


def _as_image(x: torch.Tensor) -> torch.Tensor:
    """(B, C, L) -> (1, C, B, L): the batch becomes the image's rows."""
    return x.transpose(0, 1).unsqueeze(0)


def _from_image(y: torch.Tensor) -> torch.Tensor:
    return y[0].transpose(0, 1)


def image_conv1d(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None, stride: int = 1,
                 padding: int = 0, dilation: int = 1, groups: int = 1) -> torch.Tensor:
    """conv1d of (B, C, L) as one (1, C, B, L) image with a kernel of height 1."""
    y = F.conv2d(_as_image(x), weight.unsqueeze(2), bias, (1, stride), (0, padding), (1, dilation), groups)
    return _from_image(y)


def im2col_conv1d(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None, stride: int = 1,
                  padding: int = 0) -> torch.Tensor:
    """conv1d by PyTorch's own im2col + GEMM kernel (differentiable; no groups or dilation)."""
    return torch.ops.aten.thnn_conv2d(x.unsqueeze(2), weight.unsqueeze(2), (1, weight.shape[-1]), bias,
                                      (1, stride), (0, padding)).squeeze(2)


def _small_batch(conv, x: torch.Tensor) -> bool:
    # CPU only: the crossovers are oneDNN's, and thnn_conv2d is a CPU kernel
    return (conv.small_batch_kernels and x.dim() == 3 and x.shape[0] > 1 and x.device.type == "cpu"
            and conv.padding_mode == "zeros" and not isinstance(conv.padding, str))


def _image_layout_applies(conv, x: torch.Tensor) -> bool:
    return _small_batch(conv, x) and not torch.is_grad_enabled() and x.shape[0] * x.shape[2] <= SMALL_BATCH_POSITIONS


def _im2col_applies(conv, x: torch.Tensor) -> bool:
    return (_small_batch(conv, x) and torch.is_grad_enabled() and conv.groups == 1 and conv.dilation[0] == 1
            and max(conv.in_channels, conv.out_channels) <= IM2COL_CHANNELS
            and IM2COL_MIN_LENGTH <= x.shape[2] and x.shape[0] * x.shape[2] <= IM2COL_POSITIONS)


class Conv1d(nn.Conv1d):
    """nn.Conv1d with the small-batch kernels where they apply."""

    small_batch_kernels: bool = False   # off by default: training and tests see the standard convolution

    def _conv_forward(self, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
        if _image_layout_applies(self, x):
            return image_conv1d(x, weight, bias, self.stride[0], self.padding[0], self.dilation[0], self.groups)
        if _im2col_applies(self, x):
            return im2col_conv1d(x, weight, bias, self.stride[0], self.padding[0])
        return super()._conv_forward(x, weight, bias)


class ConvTranspose1d(nn.ConvTranspose1d):
    """nn.ConvTranspose1d with the image layout where it applies (the U-Net's up path runs without
    gradient in planning)."""

    small_batch_kernels: bool = False

    def forward(self, x: torch.Tensor, output_size=None) -> torch.Tensor:
        if output_size is not None or not _image_layout_applies(self, x):
            return super().forward(x, output_size)
        y = F.conv_transpose2d(_as_image(x), self.weight.unsqueeze(2), self.bias, (1, self.stride[0]),
                               (0, self.padding[0]), (0, self.output_padding[0]), self.groups,
                               (1, self.dilation[0]))
        return _from_image(y)
