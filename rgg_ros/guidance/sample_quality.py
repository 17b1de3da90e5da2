"""Per-sample quality baselines (paper appendix "Other Metrics") and detection statistics.

Realism score (Kynkaanniemi et al. 2019) and rarity score (Han et al. 2022) judge a generated
plan by its place among k-NN hyperspheres of real data (eq:knn manifold); the paper uses k = 3 and
30,000 real samples. Feature space (the paper leaves it to the task): the flattened normalized
window, (K * dims,), the same space the diffusion model works in; ``features="positions"`` keeps
x, y only. Distances go through ``torch.cdist`` in chunks, so 2,000 x 30,000 stays in memory.

Also here: AUROC (rank-based, ties as halves), a stratified bootstrap interval, Spearman's rho.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from tqdm import tqdm

FEATURES = ("all", "positions")
POSITION_DIMS = 2


@dataclass(frozen=True)
class QualityConfig:
    """How realism and rarity are computed (JSON-serializable via ``to_dict``)."""

    k: int = 3                 # k-NN of the real hyperspheres (paper: 3)
    n_real: int = 30_000       # real windows approximating the manifold (paper: 30,000)
    features: str = "all"      # flattened normalized windows over "all" observation dims or "positions"
    real_seed: int = 0         # which real windows are drawn (fixed: the same manifold for every run)
    chunk_size: int = 1024     # query rows per cdist call (a 1024 x 30,000 float32 block = 120 MB)

    def __post_init__(self):
        if self.features not in FEATURES:
            raise ValueError(f"QualityConfig.features={self.features!r}; expected one of {FEATURES}")
        if self.k < 1 or self.n_real <= self.k or self.chunk_size < 1:
            raise ValueError(f"need k >= 1, n_real > k, chunk_size >= 1; "
                             f"got {self.k}, {self.n_real}, {self.chunk_size}")

    def to_dict(self) -> dict:
        return asdict(self)


def window_features(windows: np.ndarray | torch.Tensor, features: str = "all") -> torch.Tensor:
    """Normalized observation windows (N, K, D) -> flattened features (N, K * D') as float32."""
    x = torch.as_tensor(np.asarray(windows) if not isinstance(windows, torch.Tensor) else windows,
                        dtype=torch.float32)
    if features == "positions":
        x = x[..., :POSITION_DIMS]
    elif features != "all":
        raise ValueError(f"unknown features {features!r}; expected one of {FEATURES}")
    return x.reshape(x.shape[0], -1).contiguous()


def real_windows(sampler, normalizer, n: int, seed: int) -> np.ndarray:
    """n distinct real windows (normalized) from a WindowSampler, drawn without replacement."""
    rng = np.random.default_rng(seed)
    which = rng.choice(len(sampler), size=min(n, len(sampler)), replace=False)
    return normalizer.normalize(sampler.windows(np.sort(which)))


def _chunks(n: int, size: int, desc: str, progress: bool):
    return tqdm(range(0, n, size), desc=desc, unit="chunk", disable=not progress)


def knn_radii(real: torch.Tensor, k: int, chunk_size: int = 1024, progress: bool = False) -> torch.Tensor:
    """eq:knn manifold: ||phi_r - NN_k(phi_r, Phi_r)||_2 for every real feature, itself excluded."""
    radii = torch.empty(len(real))
    for s in _chunks(len(real), chunk_size, "k-NN radii", progress):
        d = torch.cdist(real[s:s + chunk_size], real)
        rows = torch.arange(d.shape[0])
        d[rows, rows + s] = float("inf")  # a point is not its own neighbour (duplicates still count)
        radii[s:s + chunk_size] = d.topk(k, dim=1, largest=False).values[:, -1]
    return radii


def realism_score(generated: torch.Tensor, real: torch.Tensor, radii: torch.Tensor,
                  chunk_size: int = 1024) -> torch.Tensor:
    """eq:realism score: max over real phi_r of radius_r / ||phi_g - phi_r||_2 (higher = more real)."""
    out = torch.empty(len(generated))
    for s in range(0, len(generated), chunk_size):
        d = torch.cdist(generated[s:s + chunk_size], real).clamp_min(torch.finfo(torch.float32).tiny)
        out[s:s + chunk_size] = (radii[None, :] / d).amax(dim=1)
    return out


def rarity_score(generated: torch.Tensor, real: torch.Tensor, radii: torch.Tensor,
                 chunk_size: int = 1024) -> tuple[torch.Tensor, torch.Tensor]:
    """eq:rarity score: the smallest radius_r whose hypersphere contains phi_g (higher = rarer).

    The equation is undefined for a plan that no real hypersphere contains (Han et al. drop such
    samples). Detection needs a score for every plan, and a plan off the real manifold is the rarest
    of all, so it gets max(radii) + its distance to the nearest sphere surface: above every plan on
    the manifold, ordered by how far off it lies. Returns (score, on_manifold).
    """
    score, inside = torch.empty(len(generated)), torch.empty(len(generated), dtype=torch.bool)
    max_radius = radii.max()
    for s in range(0, len(generated), chunk_size):
        d = torch.cdist(generated[s:s + chunk_size], real)
        contains = d <= radii[None, :]
        on = contains.any(dim=1)
        smallest = torch.where(contains, radii[None, :], torch.full_like(d, float("inf"))).amin(dim=1)
        outside = max_radius + (d - radii[None, :]).amin(dim=1)
        score[s:s + chunk_size] = torch.where(on, smallest, outside)
        inside[s:s + chunk_size] = on
    return score, inside


def knn_distance(generated: torch.Tensor, real: torch.Tensor, k: int, chunk_size: int = 1024) -> torch.Tensor:
    """Mean distance to the k nearest real features (a plain k-NN novelty score, not in the paper)."""
    out = torch.empty(len(generated))
    for s in range(0, len(generated), chunk_size):
        d = torch.cdist(generated[s:s + chunk_size], real)
        out[s:s + chunk_size] = d.topk(k, dim=1, largest=False).values.mean(dim=1)
    return out


class RealManifold:
    """The k-NN hyperspheres of real features, fitted once, scoring any number of plans."""

    def __init__(self, real_features: torch.Tensor, cfg: QualityConfig = QualityConfig(),
                 progress: bool = False):
        self.cfg = cfg
        self.real = real_features
        self.radii = knn_radii(real_features, cfg.k, cfg.chunk_size, progress)

    def scores(self, generated_features: torch.Tensor) -> dict[str, np.ndarray]:
        """realism, rarity (and whether on the manifold), knn_distance for each plan."""
        c = self.cfg.chunk_size
        rarity, on = rarity_score(generated_features, self.real, self.radii, c)
        return {"realism": realism_score(generated_features, self.real, self.radii, c).numpy(),
                "rarity": rarity.numpy(), "on_real_manifold": on.numpy(),
                "knn_distance": knn_distance(generated_features, self.real, self.cfg.k, c).numpy()}


# ------------------------------------------------------------------------------ statistics
def average_ranks(x: np.ndarray) -> np.ndarray:
    """Ranks 1..n with ties given the mean of the ranks they span."""
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(x, kind="mergesort")
    sorted_x = x[order]
    # first index of each run of equal values, and where each run ends
    starts = np.flatnonzero(np.r_[True, sorted_x[1:] != sorted_x[:-1]])
    ends = np.r_[starts[1:], len(x)]
    mean_rank = (starts + ends + 1) / 2.0  # mean of ranks starts+1 .. ends
    ranks = np.empty(len(x))
    ranks[order] = np.repeat(mean_rank, ends - starts)
    return ranks


def auroc(scores, labels) -> float:
    """P(score of a positive > score of a negative) + 0.5 P(tie), by the Mann-Whitney rank sum."""
    s = np.asarray(scores, dtype=np.float64)
    y = np.asarray(labels, dtype=bool)
    if s.shape != y.shape or s.ndim != 1:
        raise ValueError(f"scores {s.shape} and labels {y.shape} must be equal 1-D shapes")
    if not np.all(np.isfinite(s)):
        raise ValueError("scores must be finite")
    n_pos, n_neg = int(y.sum()), int((~y).sum())
    if n_pos == 0 or n_neg == 0:
        raise ValueError(f"AUROC needs both classes, got {n_pos} positives and {n_neg} negatives")
    rank_sum = average_ranks(s)[y].sum()
    return float((rank_sum - n_pos * (n_pos + 1) / 2.0) / (n_pos * n_neg))


def bootstrap_auroc_ci(scores, labels, n_boot: int = 1000, level: float = 0.95,
                       seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the AUROC, resampling positives and negatives apart
    (stratified, so every resample keeps both classes at their observed counts)."""
    s = np.asarray(scores, dtype=np.float64)
    y = np.asarray(labels, dtype=bool)
    pos, neg = np.flatnonzero(y), np.flatnonzero(~y)
    rng = np.random.default_rng(seed)
    values = np.empty(n_boot)
    for i in range(n_boot):
        idx = np.concatenate([rng.choice(pos, len(pos)), rng.choice(neg, len(neg))])
        values[i] = auroc(s[idx], y[idx])
    tail = (1.0 - level) / 2.0
    lo, hi = np.quantile(values, [tail, 1.0 - tail])
    return float(lo), float(hi)


def auroc_with_ci(scores, labels, n_boot: int = 1000, seed: int = 0) -> dict:
    """{"value", "ci95"} as the results JSON stores them."""
    return {"value": auroc(scores, labels), "ci95": list(bootstrap_auroc_ci(scores, labels, n_boot, seed=seed))}


def spearman(a, b) -> float:
    """Spearman's rank correlation (Pearson's r of the average ranks)."""
    ra, rb = average_ranks(a), average_ranks(b)
    return float(np.corrcoef(ra, rb)[0, 1])


def within_task_auroc(badness: np.ndarray, artifact: np.ndarray) -> float | None:
    """P(badness of an artifact > badness of a clean candidate of the same task) + 0.5 P(tie)."""
    wins = pairs = 0.0
    for b, a in zip(badness, artifact):
        pos, neg = b[a], b[~a]
        if len(pos) and len(neg):
            diff = pos[:, None] - neg[None, :]
            wins += float((diff > 0).sum() + 0.5 * (diff == 0).sum())
            pairs += diff.size
    return wins / pairs if pairs else None


# Scores where higher means more real (the realism score, a discriminator's log-odds); every other
# score (gaps, rarity, distances) already grows with how likely a plan is an artifact.
HIGHER_IS_REAL = ("realism", "discriminator")


def badness(name: str, scores) -> np.ndarray:
    """A score as a badness (higher = more likely an artifact; a selector keeps the lowest)."""
    s = np.asarray(scores, dtype=np.float64)
    return -s if name in HIGHER_IS_REAL else s
