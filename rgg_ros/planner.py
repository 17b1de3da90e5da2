"""The one planning facade: ``Planner.from_bundle(name).plan(start, goal) -> Plan``.

Nodes, the CLI, evaluation and benchmarks all plan through this class, so input checks, samplers
and timing are the same everywhere. Pure torch/numpy: no ROS here.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch

from rgg_ros.bundle import BundleError, bundle_hash, load_weights_into, read_config, resolve_bundle
from rgg_ros.diffuser_model import build_diffusion
from rgg_ros.diffusion.gaussian_diffusion import SAMPLERS
from rgg_ros.diffusion.normalizers import normalizer_from_dict
from rgg_ros.model_config import DiffuserConfig
from rgg_ros.guidance.attribution import attribution_map, per_transition
from rgg_ros.guidance.discriminator_guidance import DiscriminatorGuide
from rgg_ros.guidance.rgg_guidance import RGGConfig, RGGGuide
from sim_bridge.controllers.waypoint_tracking import controller_actions, interpolate_waypoints
from sim_bridge.envs.geometry import MazeGeometry

# dg: discriminator guidance; realism / rarity: unguided samples ranked by that score of the real
# data manifold (the appendix's selection baselines, they need the dataset at planning time);
# knn: the same by the mean distance to the k nearest real windows; gap-rank: unguided samples
# ranked by their measured restoration gap (no predictor, no data); batch-gap: ranked by the gap
# at t_hat = 1 read against the other candidates (free: no network call)
METHODS = ("diffuser", "rgg", "rgg+", "dg", "realism", "rarity", "knn", "gap-rank", "batch-gap")
RANKING_METHODS = ("realism", "rarity", "knn", "gap-rank", "batch-gap")


RGG_PLUS_DEFAULT_LAMBDA = 3.0  # the paper's lambda for Maze2D Large and U-Maze


class PlanningInputError(ValueError):
    """A start or goal the planner cannot plan for (NaN, wrong size, outside the map, in a wall)."""


@dataclass
class SamplerConfig:
    """How plans are drawn: the paper's DDPM over all T steps, or DDIM over ``n_steps``."""

    sampler: str = "ddpm"
    n_steps: int | None = None   # ddim only; None = every step

    def __post_init__(self):
        if self.sampler not in SAMPLERS:
            raise ValueError(f"unknown sampler {self.sampler!r}; expected one of {SAMPLERS}")


@dataclass
class Plan:
    """One plan in world units. Knot h is the state planned for simulator step ``h * stride``."""

    states: np.ndarray            # (K, 4) planned knots (x, y, vx, vy)
    waypoints: np.ndarray         # (horizon - stride + 1, 4) per-step states the controller follows
    actions: np.ndarray           # (len(waypoints) - 1, 2) Diffuser-controller actions along them
    stride: int
    method: str = "diffuser"
    predicted_gap: float | None = None
    attribution: np.ndarray | None = None   # (K - 1,) one value per transition, when available
    wall_crossings: np.ndarray | None = None  # (K - 1,) transitions that cross a wall (evaluation)
    timings: dict = field(default_factory=dict)  # milliseconds
    candidates: np.ndarray | None = None  # (N, K, 4) all samples, when asked for

    @property
    def is_artifact(self) -> bool:
        return bool(self.wall_crossings is not None and self.wall_crossings.any())


class Planner:
    """A Diffuser bundle ready to plan in its maze, optionally with a gap predictor.

    ``method`` "diffuser" samples without guidance and returns the first candidate; "rgg" guides
    with the gap predictor (eq. rgg) and "rgg+" adds the attribution TV term (eq. rgg+); both
    return the candidate with the lowest predicted gap. Whenever a gap predictor is loaded, every
    plan carries its predicted gap and attribution map, whatever the method.
    """

    def __init__(self, config: DiffuserConfig, diffusion, bundle_id: str = "",
                 sampler: SamplerConfig = SamplerConfig(), gap_predictor=None,
                 guidance: RGGConfig | None = None, method: str = "diffuser", gap_bundle_id: str | None = None,
                 discriminator=None, ranker=None):
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; expected one of {METHODS}")
        if method in ("rgg", "rgg+") and gap_predictor is None:
            raise ValueError(f"method {method!r} needs a gap predictor bundle")
        if method == "dg" and discriminator is None:
            raise ValueError("method 'dg' needs a discriminator bundle")
        if method in RANKING_METHODS and (ranker is None or ranker.score != method):
            raise ValueError(f"method {method!r} needs a ranker scoring {method!r}")
        guidance = guidance or RGGConfig(lam=RGG_PLUS_DEFAULT_LAMBDA if method == "rgg+" else 0.0)
        if method == "rgg+" and guidance.lam <= 0:
            raise ValueError("method 'rgg+' needs lambda > 0 (lambda 0 is plain RGG)")
        if method == "rgg" and guidance.lam > 0:
            raise ValueError(f"method 'rgg' has no attribution term; lambda={guidance.lam} means 'rgg+'")
        self.config = config
        self.diffusion = diffusion.eval().requires_grad_(False)
        self.normalizer = normalizer_from_dict(config.normalizer)
        self.geometry = MazeGeometry(config.env)
        self.bundle_id = bundle_id
        self.sampler = sampler
        self.method = method
        self.gap_predictor = gap_predictor
        self.gap_bundle_id = gap_bundle_id
        self.guidance = guidance
        self.discriminator = discriminator
        self.ranker = ranker
        self.guide = (RGGGuide(gap_predictor, guidance, self.diffusion) if method in ("rgg", "rgg+") else
                      DiscriminatorGuide(discriminator, guidance.alpha, guidance.n_guide_steps, guidance.t_stopgrad)
                      if method == "dg" else None)

    @classmethod
    def from_bundle(cls, name_or_path, sampler: SamplerConfig | None = None, method: str = "diffuser",
                    gap_bundle=None, guidance: RGGConfig | None = None, data=None) -> "Planner":
        """Load a Diffuser bundle and, when given (or needed by the method), its gap predictor;
        the ranking methods fit the real manifold of ``data`` (default data/<env>.npz)."""
        from rgg_ros.guidance.gap_bundle import (DISCRIMINATOR_KIND, default_discriminator_bundle,
                                                 default_gap_bundle, load_gap_predictor)

        base = cls._load_diffuser(name_or_path, sampler)
        predictor = gap_id = discriminator = None
        if gap_bundle is not None or method in ("rgg", "rgg+"):
            predictor, gap_id = load_gap_predictor(gap_bundle or default_gap_bundle(str(name_or_path)), base)
        if method == "dg":
            discriminator, _ = load_gap_predictor(default_discriminator_bundle(str(name_or_path)), base,
                                                  kind=DISCRIMINATOR_KIND)
        ranker = cls._fit_ranker(base, method, data) if method in RANKING_METHODS else None
        if predictor is None and discriminator is None and ranker is None:
            return base
        return cls(base.config, base.diffusion, base.bundle_id, base.sampler, predictor, guidance, method, gap_id,
                   discriminator, ranker)

    @staticmethod
    def _fit_ranker(base: "Planner", method: str, data):
        from rgg_ros.guidance.ranking import (BATCH_GAP_RANKING, GAP_RANKING, BatchGapRanker, GapRanker,
                                              QualityRanker, fit_real_manifold)
        from sim_bridge.data.dataset_io import load_dataset

        if method == GAP_RANKING:
            return GapRanker(base.diffusion, normalizer=base.normalizer)
        if method == BATCH_GAP_RANKING:
            return BatchGapRanker(action_dim=base.config.action_dim)
        arrays, _ = load_dataset(data or f"data/{base.config.env}.npz")
        manifold = fit_real_manifold(arrays, base.config.knots, base.config.stride, base.normalizer)
        return QualityRanker(manifold, method, base.config.action_dim)

    @classmethod
    def _load_diffuser(cls, name_or_path, sampler: SamplerConfig | None) -> "Planner":
        path = resolve_bundle(name_or_path)
        raw = read_config(path)
        if raw["kind"] != "diffuser":
            raise BundleError(f"{path}: a {raw['kind']!r} bundle, not a diffuser bundle")
        try:
            config = DiffuserConfig.from_dict(raw["model"])
        except (TypeError, ValueError) as e:
            raise BundleError(f"{path}: invalid model config ({e})") from None
        diffusion = build_diffusion(config)
        load_weights_into(path, diffusion, raw)
        return cls(config, diffusion, bundle_hash(path), sampler or SamplerConfig())

    # ------------------------------------------------------------------ input checks
    def check_start(self, start) -> np.ndarray:
        s = np.asarray(start, dtype=np.float64).reshape(-1)
        if s.shape != (self.config.observation_dim,):
            raise PlanningInputError(f"start must have {self.config.observation_dim} values "
                                     f"(x, y, vx, vy), got {s.size}")
        if not np.all(np.isfinite(s)):
            raise PlanningInputError(f"start contains NaN or inf: {s.tolist()}")
        self._check_position("start", s[:2])
        return s

    def check_goal(self, goal) -> np.ndarray:
        g = np.asarray(goal, dtype=np.float64).reshape(-1)
        if g.shape not in ((2,), (self.config.observation_dim,)):
            raise PlanningInputError(f"goal must have 2 values (x, y) or {self.config.observation_dim}, got {g.size}")
        if not np.all(np.isfinite(g)):
            raise PlanningInputError(f"goal contains NaN or inf: {g.tolist()}")
        self._check_position("goal", g[:2])
        return np.concatenate([g[:2], np.zeros(2)])  # Diffuser's goal condition: at rest

    def _check_position(self, what: str, xy: np.ndarray) -> None:
        if not self.geometry.in_map(xy):
            xmin, xmax, ymin, ymax = self.geometry.bounds
            raise PlanningInputError(f"{what} {xy.tolist()} is outside the map of {self.config.env} "
                                     f"(x in ({xmin}, {xmax}), y in ({ymin}, {ymax}))")
        if self.geometry.in_wall(xy, radius=0.0):
            raise PlanningInputError(f"{what} {xy.tolist()} is inside a wall of {self.config.env} "
                                     f"(cell {tuple(int(v) for v in self.geometry.world_to_cell(xy))})")

    # ------------------------------------------------------------------ planning
    def conditions(self, starts: np.ndarray, goals: np.ndarray) -> dict[int, torch.Tensor]:
        s = torch.from_numpy(self.normalizer.normalize(starts.astype(np.float32)))
        g = torch.from_numpy(self.normalizer.normalize(goals.astype(np.float32)))
        return {0: s, self.config.knots - 1: g}

    def sample_normalized(self, cond, batch_size: int, generator: torch.Generator, guide=None):
        """Run the configured sampler; returns normalized plans (B, K, C) and the guide's values."""
        return self.diffusion.sample(cond, batch_size, sampler=self.sampler.sampler,
                                     n_steps=self.sampler.n_steps, generator=generator,
                                     guide=guide, return_values=True)

    def plan_batch(self, starts, goals, seed: int = 0, n_samples: int = 1,
                   keep_candidates: bool = False) -> list[Plan]:
        """One plan per (start, goal) pair; with n_samples > 1 the first sample is returned
        (Diffuser has no criterion to choose among them; guided planners override ``select``)."""
        t0 = time.perf_counter()
        starts = np.stack([self.check_start(s) for s in np.atleast_2d(starts)])
        goals = np.stack([self.check_goal(g) for g in np.atleast_2d(goals)])
        if len(starts) != len(goals):
            raise PlanningInputError(f"{len(starts)} starts but {len(goals)} goals")
        n = len(starts)
        cond = self.conditions(np.repeat(starts, n_samples, 0), np.repeat(goals, n_samples, 0))
        gen = torch.Generator().manual_seed(int(seed))
        t1 = time.perf_counter()
        x, _ = self.sample_normalized(cond, n * n_samples, gen, guide=self.guide)
        t2 = time.perf_counter()
        gaps, attributions = self.score_candidates(x)
        realness = self.discriminator_logits(x)
        # one candidate needs no ranking (for gap-rank it would cost a whole restoration)
        badness = None if self.ranker is None or n_samples == 1 else self.ranker.badness(x, n_samples)
        world = self.normalizer.unnormalize(x.numpy()).reshape(n, n_samples, self.config.knots, -1)
        world = world.astype(np.float64)
        plans = []
        for i in range(n):
            rows = slice(i * n_samples, (i + 1) * n_samples)
            k = self.select(None if gaps is None else gaps[rows], None if realness is None else realness[rows],
                            None if badness is None else badness[rows])
            plan = self._make_plan(world[i, k], world[i] if keep_candidates else None)
            if gaps is not None:
                plan.predicted_gap = float(gaps[rows][k])
                plan.attribution = attributions[rows][k]
            plans.append(plan)
        t3 = time.perf_counter()
        for p in plans:
            p.timings = {"total_ms": 1e3 * (t3 - t0), "sample_ms": 1e3 * (t2 - t1),
                         "per_plan_ms": 1e3 * (t3 - t0) / n, "batch": n, "n_samples": n_samples}
        return plans

    def plan(self, start, goal, seed: int = 0, n_samples: int = 1, keep_candidates: bool = False) -> Plan:
        return self.plan_batch(np.asarray(start)[None], np.asarray(goal)[None], seed, n_samples, keep_candidates)[0]

    @property
    def gap_threshold(self) -> float | None:
        """The calibrated b of the loaded gap predictor (from its bundle), if there is one."""
        return getattr(self.gap_predictor, "calibrated_threshold", None)

    def score_candidates(self, x: torch.Tensor):
        """Predicted gaps G(tau^0, 0) (N,) and per-transition attributions (N, K-1), if a gap
        predictor is loaded; (None, None) otherwise."""
        if self.gap_predictor is None:
            return None, None
        t0 = torch.zeros(len(x), dtype=torch.long)
        with torch.enable_grad():
            xg = x.detach().requires_grad_(True)
            m, gaps = attribution_map(self.gap_predictor, xg, t0, self.guidance.attribution)
        return gaps.detach().numpy().astype(np.float64), per_transition(m.detach()).numpy().astype(np.float64)

    def discriminator_logits(self, x: torch.Tensor):
        if self.discriminator is None:
            return None
        with torch.no_grad():
            return self.discriminator(x, torch.zeros(len(x), dtype=torch.long)).numpy()

    def select(self, gaps, realness=None, badness=None) -> int:
        """Diffuser has no criterion and keeps the first sample; RGG keeps the lowest predicted
        gap; DG the sample its classifier finds most real; realism / rarity the best-ranked one."""
        if self.method in ("rgg", "rgg+") and gaps is not None:
            return int(np.argmin(gaps))
        if self.method == "dg" and realness is not None:
            return int(np.argmax(realness))
        if self.method in RANKING_METHODS and badness is not None:
            return int(np.argmin(badness))
        return 0

    def _make_plan(self, states, candidates) -> Plan:
        waypoints = interpolate_waypoints(states, self.config.stride)
        crossings = self.geometry.plan_crossings(states)
        return Plan(states=states, waypoints=waypoints, actions=controller_actions(waypoints),
                    stride=self.config.stride, method=self.method, wall_crossings=crossings,
                    candidates=candidates)
