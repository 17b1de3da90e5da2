"""The restoration gap (paper sec. 3, eqs. perturb / restore / restoration gap) and Proposition 1.

A finished plan is perturbed to t_hat, restored by reverse diffusion under the same inpainting
conditions, and compared with itself: feasible plans come back close, infeasible ones do not.

Our diffusion is VP (DDPM), the paper writes VE. The two agree up to the scale alpha_t = sqrt(abar_t):
the VP sample x_t = alpha_t * tau + sqrt(1 - abar_t) * eps = alpha_t * (tau + sigma_t * eps), with
the VE noise scale sigma_t = sqrt(1 - abar_t) / alpha_t (``NoiseSchedule.sigma``). Restoration ends
at t = 0 where alpha = 1, so the gap is measured in the data space in both views.

Open choices of the paper, each a named field of ``GapConfig``: which dimensions enter the
distance, the whole plan or its worst transition, normalized or world units, the reduction over
Monte Carlo samples (the paper's mean L2 or the official code's minimum squared distance), and the
restoring sampler (the paper's DDPM or DDIM with fewer steps). The defaults are the ones we ship,
chosen by ``rgg gaps select`` on Maze2D-Large seeds kept apart from the report (results/gaps/README.md):
the paper's t_hat, sample count and mean L2, read over positions at the worst transition, restored
by 8 DDIM steps (AUROC 0.855 vs 0.821 for the paper's whole-plan reading and 0.795 for the DDPM
restore on the selection set, at 8x the DDPM restore's speed). World units scored 0.01 higher,
within the noise of the estimate; normalized units need no normalizer, so the
``restoration_gap(diffusion, x0, cond, cfg, generator)`` call works for every caller.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Sequence

import torch
from tqdm import tqdm

from rgg_ros.diffusion.conditioning import Conditions
from rgg_ros.diffusion.noise import standard_normal

REDUCTIONS = ("mean_l2", "min_sq", "median_l2")
DIMS = ("all", "positions")
DISTANCES = ("whole", "worst_transition", "worst_step")
UNITS = ("normalized", "world")
SAMPLERS = ("ddpm", "ddim")
SCORE_AT = ("clean", "perturbed")
# What steers the restoration: "none", the plain reverse diffusion of eq. restore; "planner", the
# guide the plans were drawn with (the official locomotion labels restore with the value-guided
# pipeline, so J's gradient also acts on the restored plan)
RESTORE_GUIDES = ("none", "planner")
POSITION_DIMS = 2  # Maze2D observations are (x, y, vx, vy): positions come first


@dataclass(frozen=True)
class GapConfig:
    """How the restoration gap of a plan is measured (JSON-serializable via ``to_dict``)."""

    t_hat: float = 0.9            # perturbation level as a fraction of T (paper: 0.9)
    n_samples: int = 10           # Monte Carlo samples of eps (paper: 10 for Maze2D, 64 locomotion)
    sampler: str = "ddim"         # restoring sampler: "ddpm" (the paper's reverse SDE) or "ddim"
    n_steps: int | None = 8       # ddim steps from t_hat to 0 (None: every step); ddpm takes all
    reduction: str = "mean_l2"    # "mean_l2": E||.||_2 (paper eq.); "min_sq": min ||.||^2 (code);
                                  # "median_l2": the median, robust to one odd restoration
    dims: str = "positions"       # "positions" (x, y) only, or "all" observation dims (paper)
    distance: str = "worst_transition"  # max over h of the L2 over knots (h, h+1), or "whole" plan
                                        # (paper): wall jumps are local, the whole-plan sum dilutes them;
                                        # "worst_step": max over h of the error of the displacement
                                        # tau_{h+1} - tau_h (a jump the restoration smooths away)
    units: str = "normalized"     # "normalized" (the model's [-1, 1]) or "world" (needs normalizer)
    include_actions: bool = False  # planned actions enter the distance too (locomotion plans them)
    restore_guide: str = "none"   # see RESTORE_GUIDES
    chunk_size: int = 512         # plans x samples restored per denoise call (bounds memory)

    def __post_init__(self):
        for name, allowed in (("reduction", REDUCTIONS), ("dims", DIMS), ("distance", DISTANCES),
                              ("units", UNITS), ("sampler", SAMPLERS), ("restore_guide", RESTORE_GUIDES)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"GapConfig.{name}={getattr(self, name)!r}; expected one of {allowed}")
        if not 0.0 < self.t_hat <= 1.0:
            raise ValueError(f"t_hat must be in (0, 1], got {self.t_hat}")
        if self.n_samples < 1 or self.chunk_size < 1:
            raise ValueError(f"n_samples and chunk_size must be >= 1, got {self.n_samples}, {self.chunk_size}")
        if self.sampler == "ddpm" and self.n_steps is not None:
            raise ValueError("ddpm restores with every step from t_hat; n_steps needs sampler='ddim'")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "GapConfig":
        known = {f.name for f in fields(cls)}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown GapConfig fields {sorted(unknown)}")
        return cls(**d)


# ------------------------------------------------------------------------------ the equations
def t_hat_step(n_timesteps: int, t_hat: float) -> int:
    """The discrete step of the continuous time t_hat in [0, 1]: round(t_hat * (T - 1))."""
    return int(round(t_hat * (n_timesteps - 1)))


def perturb(diffusion, x0: torch.Tensor, step: int, noise: torch.Tensor) -> torch.Tensor:
    """eq:perturb, tau + sigma_t_hat * eps, in VP form: q_sample at ``step``.

    VP returns alpha_t * (tau + sigma_t * eps) with alpha_t = sqrt(abar_t) and the VE scale
    sigma_t = sqrt(1 - abar_t) / alpha_t: the paper's VE perturbation up to the scale alpha_t,
    which the VP denoiser expects as its input.
    """
    t = torch.full((x0.shape[0],), step, dtype=torch.long, device=x0.device)
    return diffusion.schedule.q_sample(x0, t, noise)


def restore_timesteps(diffusion, step: int, cfg: GapConfig) -> list[int]:
    """The reverse-diffusion steps from ``step`` down to 0 that ``restore`` walks."""
    if cfg.sampler == "ddpm":
        return list(range(step, -1, -1))
    n_steps = step + 1 if cfg.n_steps is None else cfg.n_steps
    return diffusion.ddim_timesteps(min(n_steps, step + 1), step)


def restore(diffusion, x_t: torch.Tensor, cond: Conditions, step: int, cfg: GapConfig,
            generator: torch.Generator | None = None, guide=None) -> torch.Tensor:
    """eq:restore, reverse diffusion from t_hat to 0 with the same inpainting conditions.

    ddpm is the paper's reverse SDE discretized by DDPM ancestral steps; ddim (eta = 0) follows
    the deterministic DDIM path in ``cfg.n_steps`` steps (the fast option). ``guide``: the planner's
    guide, for ``cfg.restore_guide = "planner"`` (required there, refused otherwise).
    """
    if (cfg.restore_guide == "planner") != (guide is not None):
        raise ValueError("GapConfig.restore_guide='planner' restores with the planner's guide: pass it"
                         if guide is None else "a guide was given but GapConfig.restore_guide is 'none'")
    return diffusion.denoise(x_t, cond, restore_timesteps(diffusion, step, cfg),
                             sampler=cfg.sampler, generator=generator, guide=guide)


def restoration_gap(diffusion, x0: torch.Tensor, cond: Conditions, cfg: GapConfig = GapConfig(),
                    generator: torch.Generator | None = None, normalizer=None,
                    progress: bool = False) -> torch.Tensor:
    """eq:restoration gap, E_eps ||tau - restore(perturb(tau))||_2 by Monte Carlo; (B,) tensor.

    x0: normalized plans (B, K, C), actions first when the diffusion has any; cond: the inpainting
    dict the plans were drawn with. ``cfg.reduction = "min_sq"`` gives the official code's variant.
    ``normalizer`` (observation dims) is needed only for ``cfg.units = "world"``.
    """
    restored = restore_samples(diffusion, x0, cond, cfg, generator, progress)
    d = plan_distances(x0, restored, cfg, diffusion.action_dim, normalizer)
    return reduce_samples(d, cfg.reduction)


def batch_restoration_gap(x0: torch.Tensor, cfg: GapConfig = GapConfig(), action_dim: int = 0,
                          normalizer=None) -> torch.Tensor:
    """eq:restoration gap at t_hat = 1, the batch's other plans standing in for the restorations; (B,).

    At t_hat = 1 the perturbation is pure noise, so restore(perturb(tau)) is a fresh sample for
    tau's start and goal: exactly what the other candidates of one planning call are. Reading the
    gap against them (B - 1 Monte Carlo samples) costs no network call. All plans of x0 must share
    their start and goal (one task's candidates); cfg.t_hat, n_samples and sampler do not apply.
    """
    if x0.dim() != 3 or x0.shape[0] < 2:
        raise ValueError(f"need (B >= 2, K, C) candidates of one task, got shape {tuple(x0.shape)}")
    b = x0.shape[0]
    others = torch.stack([x0[torch.arange(b) != i] for i in range(b)])  # (B, B - 1, K, C)
    return reduce_samples(plan_distances(x0, others, cfg, action_dim, normalizer), cfg.reduction)


# ------------------------------------------------------------------------------ the parts
def _repeat_conditions(cond: Conditions, n_plans: int, n_samples: int) -> Conditions:
    """Conditions for plans repeated n_samples times each (row b * n_samples + s)."""
    out = {}
    for index, value in cond.items():
        if value.shape[0] == n_plans:
            out[index] = value.repeat_interleave(n_samples, dim=0)
        elif value.shape[0] == 1:
            out[index] = value  # one condition for every plan broadcasts as it is
        else:
            raise ValueError(f"condition at index {index} has {value.shape[0]} rows for {n_plans} plans")
    return out


def _slice_conditions(cond: Conditions, rows: slice, n_rows: int) -> Conditions:
    return {i: (v[rows] if v.shape[0] == n_rows else v) for i, v in cond.items()}


@torch.no_grad()
def restore_samples(diffusion, x0: torch.Tensor, cond: Conditions, cfg: GapConfig = GapConfig(),
                    generator: torch.Generator | None = None, progress: bool = False, guide=None) -> torch.Tensor:
    """restore(perturb(x0)) for n_samples eps per plan: (B, n_samples, K, C).

    All perturbation noise is drawn first, in one call, so with the deterministic ddim restore the
    result does not depend on chunk_size; ddpm draws its step noise chunk by chunk.
    """
    if x0.dim() != 3:
        raise ValueError(f"x0 must be (B, K, C), got shape {tuple(x0.shape)}")
    n_plans, n_samples = x0.shape[0], cfg.n_samples
    step = t_hat_step(diffusion.n_timesteps, cfg.t_hat)
    rows = x0.repeat_interleave(n_samples, dim=0)
    noise = standard_normal(rows.shape, rows, generator)
    cond_rows = _repeat_conditions(cond, n_plans, n_samples)
    out = torch.empty_like(rows)
    starts = range(0, len(rows), cfg.chunk_size)
    for s in tqdm(starts, desc="restoration gap", unit="chunk", disable=not progress):
        sl = slice(s, min(s + cfg.chunk_size, len(rows)))
        x_t = perturb(diffusion, rows[sl], step, noise[sl])
        out[sl] = restore(diffusion, x_t, _slice_conditions(cond_rows, sl, len(rows)), step, cfg, generator, guide)
    return out.reshape(n_plans, n_samples, *x0.shape[1:])


def _distance_view(x: torch.Tensor, cfg: GapConfig, action_dim: int, normalizer) -> torch.Tensor:
    """The dims the distance is measured over (observations, and actions where included), in the
    configured units."""
    if cfg.include_actions and action_dim:
        if cfg.units == "world" or cfg.dims != "all":
            raise ValueError("GapConfig.include_actions needs dims='all' and normalized units")
        return x
    obs = x[..., action_dim:]
    if cfg.units == "world":
        if normalizer is None:
            raise ValueError("GapConfig.units='world' needs the plan's normalizer")
        obs = normalizer.unnormalize(obs)
    return obs[..., :POSITION_DIMS] if cfg.dims == "positions" else obs


def plan_distances(x0: torch.Tensor, restored: torch.Tensor, cfg: GapConfig, action_dim: int = 0,
                   normalizer=None) -> torch.Tensor:
    """||tau - restored||_2 per plan and sample, (B, S), over the whole plan or its worst transition."""
    view = _distance_view(x0, cfg, action_dim, normalizer).unsqueeze(1)
    err = _distance_view(restored, cfg, action_dim, normalizer) - view
    per_knot = err.pow(2).sum(-1)  # (B, S, K)
    if cfg.distance == "whole":
        return per_knot.sum(-1).sqrt()
    if cfg.distance == "worst_step":
        step_err = err[..., 1:, :] - err[..., :-1, :]  # (restored - plan) displacement per transition
        return step_err.pow(2).sum(-1).amax(-1).sqrt()
    # a transition h -> h+1 is wrong when either of its knots is: L2 over both, worst transition
    return (per_knot[..., 1:] + per_knot[..., :-1]).amax(-1).sqrt()


def reduce_samples(distances: torch.Tensor, reduction: str) -> torch.Tensor:
    """Over the Monte Carlo samples: mean of the L2 (paper) or minimum of its square (official code)."""
    if reduction == "mean_l2":
        return distances.mean(dim=1)
    if reduction == "min_sq":
        return distances.pow(2).amin(dim=1)
    if reduction == "median_l2":
        return distances.median(dim=1).values
    raise ValueError(f"unknown reduction {reduction!r}; expected one of {REDUCTIONS}")


# ------------------------------------------------------------------------------ Proposition 1
def chi_tail_radius(d: int, delta: float) -> float:
    """sqrt(d + 2 sqrt(-d log delta) - 2 log delta): P(||eps||_2 >= it) <= delta (Laurent-Massart)."""
    log_delta = math.log(delta)
    return math.sqrt(d + 2.0 * math.sqrt(-d * log_delta) - 2.0 * log_delta)


def proposition1(d: int, sigma_t_hat: float, C: float, delta: float) -> tuple[float, float]:
    """Proposition 1: (b, min_Delta) so that the test gap > b errs with probability <= 2 delta.

    b = sigma (C sigma + sqrt(d) + r) and min_Delta = (2 sqrt(d) + 2 r) / sigma, with
    r = chi_tail_radius(d, delta): when artifact scores exceed C + Delta with Delta >= min_Delta,
    both error types are at most 2 delta. sigma is the VE noise scale at t_hat.
    """
    if d < 1:
        raise ValueError(f"d must be >= 1, got {d}")
    if not 0.0 < delta < 1.0:
        raise ValueError(f"delta must be in (0, 1), got {delta}")
    if sigma_t_hat <= 0.0 or C < 0.0:
        raise ValueError(f"need sigma_t_hat > 0 and C >= 0, got {sigma_t_hat}, {C}")
    r = chi_tail_radius(d, delta)
    b = sigma_t_hat * (C * sigma_t_hat + math.sqrt(d) + r)
    min_delta = (2.0 * math.sqrt(d) + 2.0 * r) / sigma_t_hat
    return b, min_delta


def free_knots(n_knots: int, cond: Conditions) -> torch.Tensor:
    """Boolean (K,) mask of the knots that inpainting leaves free (the rest never move)."""
    mask = torch.ones(n_knots, dtype=torch.bool)
    mask[list(cond)] = False
    return mask


def proposition1_dimension(n_knots: int, cond: Conditions, cfg: GapConfig, observation_dim: int) -> int:
    """d of Proposition 1 for this gap: free knots x the dims the distance uses."""
    n_dims = POSITION_DIMS if cfg.dims == "positions" else observation_dim
    return int(free_knots(n_knots, cond).sum()) * n_dims


@torch.no_grad()
def score_norms(diffusion, x0: torch.Tensor, cond: Conditions, cfg: GapConfig = GapConfig(),
                at: str = "clean", generator: torch.Generator | None = None) -> torch.Tensor:
    """||s_theta(tau, t_hat)||_2 per plan (B,), the VE score Proposition 1 bounds by C.

    VP score of x = alpha tau~: -eps_theta(x, t) / sqrt(1 - abar_t). The VE variable tau~ = x / alpha
    has the score alpha times that, s_VE(tau~, t) = -eps_theta(alpha tau~, t) / sigma_t, which is
    what we return. eps_theta comes from the (clipped) x0 prediction the sampler uses. tau~ is the
    plan itself (at="clean", the proposition's literal s_theta(tau, t_hat)) or its perturbation
    tau + sigma eps (at="perturbed"). Only the free knots and the gap's dims count.
    """
    if at not in SCORE_AT:
        raise ValueError(f"unknown at={at!r}; expected one of {SCORE_AT}")
    step = t_hat_step(diffusion.n_timesteps, cfg.t_hat)
    t = torch.full((x0.shape[0],), step, dtype=torch.long, device=x0.device)
    noise = standard_normal(x0.shape, x0, generator) if at == "perturbed" else torch.zeros_like(x0)
    x_t = diffusion.apply_conditioning(perturb(diffusion, x0, step, noise), cond)
    norms = []
    for s in range(0, len(x_t), cfg.chunk_size):
        xs, ts = x_t[s:s + cfg.chunk_size], t[s:s + cfg.chunk_size]
        eps = diffusion.schedule.predict_noise_from_start(xs, ts, diffusion.predict_start(xs, ts))
        score = -eps / diffusion.schedule.sigma(step)
        view = score[..., diffusion.action_dim:]
        view = view[..., :POSITION_DIMS] if cfg.dims == "positions" else view
        view = view[:, free_knots(x0.shape[1], cond).to(view.device)]
        norms.append(view.pow(2).sum((-1, -2)).sqrt())
    return torch.cat(norms)


def estimate_score_bound(norms: torch.Tensor, quantile: float = 1.0) -> float:
    """C of Proposition 1 from the score norms of plans judged normal: max (quantile 1) or a quantile."""
    if not 0.0 < quantile <= 1.0:
        raise ValueError(f"quantile must be in (0, 1], got {quantile}")
    if norms.numel() == 0:
        raise ValueError("no normal plans to estimate C from")
    return float(norms.max()) if quantile == 1.0 else float(torch.quantile(norms.double(), quantile))


def threshold_errors(gaps: Sequence[float], artifact: Sequence[bool], b: float) -> dict:
    """Empirical errors of the test gap > b: type I on normal plans, type II on artifacts."""
    g = torch.as_tensor(gaps, dtype=torch.float64)
    a = torch.as_tensor(artifact, dtype=torch.bool)
    flagged = g > b
    n_normal, n_artifact = int((~a).sum()), int(a.sum())
    return {"type_I": float(flagged[~a].double().mean()) if n_normal else None,
            "type_II": float((~flagged[a]).double().mean()) if n_artifact else None,
            "n_normal": n_normal, "n_artifact": n_artifact}
