"""The planner's command-line flags, the same for every command that plans, and the one
PlannerConfig they make (defaults: ``PlannerConfig()``, shown in each flag's help)."""
from __future__ import annotations

import argparse

from rgg_ros.methods.registry import method_names
from rgg_ros.planner_config import (ATTRIBUTIONS, DEFAULT_INFERENCE, GRAD_AT, INFERENCE_MODES, ON_REJECTION, PICKS,
                                    PRESETS, SAMPLERS, TV_KNOTS, TV_MODES, PlannerConfig, preset_config)

_D = PlannerConfig()

# flag -> (PlannerConfig flat name, type, choices, help)
FLAGS = {
    "--sampler": ("sampler", str, SAMPLERS, f"denoising sampler (default {_D.sampler.sampler})"),
    "--n-steps": ("n_steps", int, None, f"ddim steps, 0 = every diffusion step (default {_D.sampler.n_steps}; "
                                        "ddpm: 0)"),
    "--alpha": ("alpha", float, None, f"guidance scale (default {_D.guidance.alpha})"),
    "--beta": ("beta", float, None, f"weight of the restoration gap term (default {_D.guidance.beta})"),
    "--lambda": ("lambda_", float, None, f"RGG+: weight of the attribution TV (default {_D.guidance.lambda_})"),
    "--attribution": ("attribution", str, ATTRIBUTIONS, f"RGG+ attribution map (default {_D.guidance.attribution})"),
    "--tv-mode": ("tv_mode", str, TV_MODES, "RGG+: first-order TV gradient (official code), exact, or exact by a central / one-sided "
                                         "finite difference (saliency)"),
    "--tv-knots": ("tv_knots", str, TV_KNOTS, "RGG+: TV over all knots (paper) or the free (not inpainted) ones"),
    "--grad-at": ("grad_at", str, GRAD_AT, "RGG: G at the noisy plan (paper) or at the denoiser's x0 estimate"),
    "--pick": ("pick", str, PICKS, "RGG / RGG+: keep the lowest -J + beta G + lambda TV (official) or leave lambda TV "
                                   "out of the pick"),
    "--n-guide-steps": ("n_guide_steps", int, None, f"gradient steps before each denoising step (default "
                                                    f"{_D.guidance.n_guide_steps}, Diffuser's)"),
    "--t-stopgrad": ("t_stopgrad", int, None, f"no guidance at diffusion steps below this (default "
                                              f"{_D.guidance.t_stopgrad}; e.g. 40 with DDIM-8: steps 63, 54, 45)"),
    "--n-samples": ("n_samples", int, None, "candidates per plan (default: the method's, 1 for diffuser, 8 else)"),
    "--gap-threshold": ("gap_threshold", float, None, "b on the plan's gap (default: the gap bundle's calibrated b)"),
    "--max-replans": ("max_replans", int, None, "draw a plan again up to this many times while its gap exceeds b "
                                                f"(default {_D.selection.max_replans}: off)"),
    "--on-rejection": ("on_rejection", str, ON_REJECTION, "after the last replan: warn (serve the best) or refuse"),
    "--restorations": ("restorations", int, None, "gap-rank: restorations per candidate (default: the domain's, "
                                                  "Maze2D 10)"),
    "--restoration-steps": ("restoration_steps", int, None, "gap-rank: DDIM steps of each restoration (default: the "
                                                            "domain's, Maze2D 8)"),
}


def add_preset_argument(p: argparse.ArgumentParser) -> None:
    """``--preset``: named planner settings over the domain's defaults (the node's ``preset``)."""
    p.add_argument("--preset", choices=tuple(PRESETS), default=None,
                   help="; ".join(f"{q.name}: {q.purpose}" for q in PRESETS.values()) +
                        " (flags given beside it win)")


def add_memory_argument(p: argparse.ArgumentParser) -> None:
    """``--max-memory-mb``: the planner's memory limit (``rgg_ros.memory_estimate``), as the node's
    ``max_memory_mb`` parameter; a configuration estimated above it is refused before it is built."""
    p.add_argument("--max-memory-mb", type=int, default=None,
                   help="refuse a planner whose estimated memory exceeds this many MB, before anything is "
                        "allocated (default: half of the memory this machine has available)")


def add_planner_arguments(p: argparse.ArgumentParser, method_flag: str = "--planner", extra_methods=()) -> None:
    p.add_argument(method_flag, dest="method", default=None, choices=method_names() + tuple(extra_methods),
                   help=f"planning method (default {_D.method})")
    p.add_argument("--gap-bundle", help="gap predictor bundle (default: <bundle>-gap when the method needs one)")
    p.add_argument("--inference", choices=INFERENCE_MODES, default=DEFAULT_INFERENCE,
                   help="how the networks run: fast (traced, small-batch convolution kernels), eager (plain "
                        "modules, as the results recorded without an 'inference' key ran) or auto (default: "
                        "fast where the domain replans every control step, eager where it plans once per goal)")
    add_memory_argument(p)
    add_preset_argument(p)
    for flag, (dest, typ, choices, help_) in FLAGS.items():
        p.add_argument(flag, dest=f"planner_{dest}", type=typ, choices=choices, default=None, help=help_)


def planner_config_from_args(args, method: str | None = None, base: PlannerConfig | None = None) -> PlannerConfig:
    """PlannerConfig from the flags that were given; the rest keep ``base``'s values (a domain's
    ``planner_defaults()``; default ``PlannerConfig()``)."""
    given = {dest: getattr(args, f"planner_{dest}") for dest, *_ in FLAGS.values()
             if getattr(args, f"planner_{dest}", None) is not None}
    if given.get("sampler") == "ddpm" and "n_steps" not in given:
        given["n_steps"] = 0       # ddpm walks every step
    base = preset_config(getattr(args, "preset", None) or "", base or PlannerConfig())
    return base.with_flat(method=method or args.method or base.method, **given)
