"""The convolution kernels of fast inference against PyTorch's default, at the shapes a planner meets.

For each 1-D convolution shape (batch, channels in / out, length; kernel 5, as the U-Net's), the
median microseconds of the standard convolution (oneDNN), of the batch-as-image layout without
gradient and of PyTorch's im2col kernel forward + backward to the input (a guide gradient), each
timed at every shape whichever the rule picks, and which one ``small_batch_conv`` picks. This is
what the crossover constants there were read from, and what to rerun on another CPU.
"""
from __future__ import annotations

import statistics
import time
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from rgg_ros.diffusion.small_batch_conv import (Conv1d, _im2col_applies, _image_layout_applies, im2col_conv1d,
                                               image_conv1d, set_small_batch_kernels)

KERNEL = 5
# (batch, in channels, out channels, length): a control step's U-Net levels at 8 candidates
# (width 16, dim_mults 1, 2, 4, 8), one candidate, and lockstep evaluation's larger batches
SHAPES = ((8, 14, 16, 32), (8, 16, 16, 32), (8, 32, 32, 16), (8, 32, 32, 4), (8, 64, 64, 8), (8, 128, 128, 4),
          (1, 16, 16, 32), (32, 16, 16, 32), (64, 16, 16, 32), (120, 32, 32, 16))


@dataclass
class KernelRow:
    shape: tuple
    no_grad_us: tuple       # (standard, image layout)
    no_grad_pick: str       # "image" or "standard"
    grad_us: tuple          # (standard, im2col), forward + backward to the input
    grad_pick: str          # "im2col" or "standard"


def _median_us(fn, repeats: int) -> float:
    for _ in range(3):
        fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(1e6 * (time.perf_counter() - t0))
    return statistics.median(times)


def bench_conv_kernels(shapes=SHAPES, repeats: int = 200) -> list[KernelRow]:
    rows = []
    pad = KERNEL // 2
    for batch, c_in, c_out, length in shapes:
        torch.manual_seed(0)
        w, b = torch.randn(c_out, c_in, KERNEL), torch.randn(c_out)
        x = torch.randn(batch, c_in, length)
        xg, go = x.clone().requires_grad_(True), torch.randn(batch, c_out, length)
        rule = Conv1d(c_in, c_out, KERNEL, padding=pad)
        set_small_batch_kernels(rule)
        with torch.no_grad():
            no_grad = (_median_us(lambda: F.conv1d(x, w, b, padding=pad), repeats),
                       _median_us(lambda: image_conv1d(x, w, b, padding=pad), repeats))
            no_grad_pick = "image" if _image_layout_applies(rule, x) else "standard"

        def standard():
            torch.autograd.grad(F.conv1d(xg, w, b, padding=pad), xg, go)

        def im2col():
            torch.autograd.grad(im2col_conv1d(xg, w, b, padding=pad), xg, go)

        grad = (_median_us(standard, repeats), _median_us(im2col, repeats))
        rows.append(KernelRow((batch, c_in, c_out, length), no_grad, no_grad_pick, grad,
                              "im2col" if _im2col_applies(rule, xg) else "standard"))
    return rows


def format_rows(rows: list[KernelRow]) -> str:
    lines = [f"{'batch, in, out, length':24s} | {'standard':>8s} {'image':>7s} {'x':>5s} {'picked':>9s} | "
             f"{'standard':>8s} {'im2col':>7s} {'x':>5s} {'picked':>9s}"]
    for r in rows:
        (s0, i0), (s1, i1) = r.no_grad_us, r.grad_us
        lines.append(f"{str(r.shape):24s} | {s0:8.0f} {i0:7.0f} {i0 / s0:5.2f} {r.no_grad_pick:>9s} | "
                     f"{s1:8.0f} {i1:7.0f} {i1 / s1:5.2f} {r.grad_pick:>9s}")
    return "\n".join(lines)
