"""``rgg research gap-options``: every combination of the restoration gap's open options, scored by AUROC.

One restore per (t_hat, restoring sampler) with the largest sample count; every other option (the
first n samples, dims, distance, units, reduction) is a different reading of the same restored
plans, so the whole grid costs a few restores. Each fast restore is also ranked against the full
DDPM restore of the same options (Spearman's rho), when that is part of the grid.
"""
from __future__ import annotations

import itertools
import time
from dataclasses import replace

import numpy as np
import torch

from rgg_ros.evaluation.gap_detection import conditions_of
from rgg_ros.guidance.restoration_gap import (DIMS, DISTANCES, REDUCTIONS, UNITS, GapConfig, plan_distances,
                                              reduce_samples, restore_samples)
from rgg_ros.guidance.sample_quality import auroc_with_ci, spearman

RESTORE_SPEC_HELP = "comma list of restoring samplers, ddpm or ddim:<steps> (e.g. ddim:8,ddpm)"
READING_FIELDS = ("n_samples", "dims", "distance", "units", "reduction")


def parse_restore_specs(text: str) -> list[tuple[str, int | None]]:
    """"ddim:8,ddpm" -> [("ddim", 8), ("ddpm", None)]."""
    specs = []
    for item in text.split(","):
        name, _, steps = item.strip().partition(":")
        if name not in ("ddpm", "ddim") or (name == "ddpm" and steps):
            raise ValueError(f"bad restore sampler {item!r}; {RESTORE_SPEC_HELP}")
        specs.append((name, int(steps) if steps else None))
    return specs


def option_grid(planner, x: torch.Tensor, artifact: np.ndarray, base: GapConfig, t_hats: list[float],
                specs: list[tuple[str, int | None]], counts: list[int], gap_seed: int, n_boot: int,
                boot_seed: int, progress: bool = False) -> tuple[list[dict], list[dict]]:
    """(rows sorted by AUROC, restore timings); a row holds the options, the AUROC with its
    interval and rho against the DDPM restore of the same options (None without one)."""
    counts = sorted(counts)
    cond = conditions_of(x, planner.config.action_dim)
    rows, gaps, timing = [], {}, []
    for t_hat, (sampler, steps) in itertools.product(t_hats, specs):
        cfg = replace(base, t_hat=t_hat, sampler=sampler, n_steps=steps, n_samples=counts[-1])
        t0 = time.perf_counter()
        gen = torch.Generator().manual_seed(gap_seed)
        restored = restore_samples(planner.diffusion, x, cond, cfg, gen, progress)
        timing.append({"t_hat": t_hat, "sampler": sampler, "n_steps": steps, "n_samples": counts[-1],
                       "plans_per_s": len(x) / (time.perf_counter() - t0)})
        for dims, distance, units in itertools.product(DIMS, DISTANCES, UNITS):
            variant = replace(cfg, dims=dims, distance=distance, units=units)
            d = plan_distances(x, restored, variant, planner.config.action_dim, planner.normalizer)
            for n, reduction in itertools.product(counts, REDUCTIONS):
                g = reduce_samples(d[:, :n], reduction).numpy().astype(np.float64)
                row = {"t_hat": t_hat, "sampler": sampler, "n_steps": steps, "n_samples": n, "dims": dims,
                       "distance": distance, "units": units, "reduction": reduction}
                gaps[_key(row)] = g
                rows.append(row | {"auroc": auroc_with_ci(g, artifact, n_boot, boot_seed)})
    for r in rows:
        full = gaps.get(_key(r | {"sampler": "ddpm", "n_steps": None}))
        r["spearman_vs_ddpm"] = None if full is None else spearman(gaps[_key(r)], full)
    rows.sort(key=lambda r: -r["auroc"]["value"])
    return rows, timing


def _key(row: dict) -> tuple:
    return (row["t_hat"], row["sampler"], row["n_steps"]) + tuple(row[f] for f in READING_FIELDS)
