"""A learned, time-conditioned classifier of the stacked block pairs, and the goal objective J it gives.

The reference guides conditional stacking with a time-conditioned MLP of one state: sinusoidal
time embedding (128), three hidden layers of 128, 12 logits, one per ordered pair (upper i on
lower j, i != j, upper block outer: index 0 is block 0 on block 1). Ours is that network, with:

- labels: the task's own criterion ``kuka_stacking.stacked_on`` at the final knot of a training
  window, the classifier reading that knot of the noisy plan x_t (``config.knot``);
- J = log sigmoid(logit of the next goal pair) at the plan's final knot: log p(upper on lower |
  x_t, t), the pair being the first of the goal order not stacked at the plan's first knot (the
  inpainted current state, as the exact objective ``stacking_goal.GoalPairValue`` picks it); J = 0
  once the whole order stands. (The reference sums the raw logit over the second half of the
  plan and adds an xy pull between the two blocks; here the classifier is the only term.)

J follows the goals bound per plan (``bind_goals``), and plugs in where the exact objective does
(value guidance, and the candidate with the highest J is kept). The bundle is bound to the plan
space it reads (env, horizon, stride, normalizer, T: ``value_bundle.plan_space_hash``), so beside
another diffusion model's plans it is refused by name.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from rgg_ros.bundle import CONFIG_NAME, HASH_FIELD, BundleError, load_weights_into, read_config, resolve_bundle, save_bundle
from rgg_ros.bundle_schema import PAIR_CLASSIFIER_KIND
from rgg_ros.diffusion.unet_blocks import SinusoidalPosEmb
from rgg_ros.domains.stacking_goal import GoalBoundValue
from rgg_ros.guidance.value_bundle import check_plan_space
from rgg_ros.tasks.stacking_spec import N_BLOCKS, STATE_DIM, StackingConfig, stacked_on

PAIRS = tuple((i, j) for i in range(N_BLOCKS) for j in range(N_BLOCKS) if i != j)   # (upper, lower)
N_PAIRS = len(PAIRS)
PAIR_INDEX = np.full((N_BLOCKS, N_BLOCKS), -1, dtype=np.int64)                      # [upper, lower]
for _k, (_u, _l) in enumerate(PAIRS):
    PAIR_INDEX[_u, _l] = _k
PAIRS_SUFFIX = "-pairs"   # shipped naming: the classifier of kuka-stacking is kuka-stacking-pairs


def pair_labels(states: np.ndarray, task: StackingConfig = StackingConfig()) -> np.ndarray:
    """(..., 12) float32 labels of (..., 39) world-unit states: pair k = PAIRS[k] is stacked."""
    on = stacked_on(states, task)                                  # (..., 4 upper, 4 lower)
    return np.stack([on[..., u, lo] for u, lo in PAIRS], axis=-1).astype(np.float32)


@dataclass(frozen=True)
class PairClassifierConfig:
    state_dim: int = STATE_DIM
    hidden_dims: tuple = (128, 128, 128)   # the reference's
    time_dim: int = 128                    # the reference's
    knot: int = -1                         # the plan knot it reads; labels are stacked_on there

    def __post_init__(self):
        object.__setattr__(self, "hidden_dims", tuple(int(h) for h in self.hidden_dims))
        if self.state_dim < 1 or not self.hidden_dims or min(self.hidden_dims) < 1:
            raise ValueError(f"state_dim and every hidden width must be >= 1, got {self}")
        if self.time_dim < 4 or self.time_dim % 2:
            raise ValueError(f"time_dim must be even and >= 4, got {self.time_dim}")

    @classmethod
    def from_dict(cls, d: dict) -> "PairClassifierConfig":
        return cls(**d)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden_dims"] = list(self.hidden_dims)
        return d


class PairClassifier(nn.Module):
    """logits (B, 12) of one normalized (noisy) state (B, state_dim) at diffusion step t (B,)."""

    def __init__(self, cfg: PairClassifierConfig = PairClassifierConfig()):
        super().__init__()
        self.cfg = cfg
        self.time_mlp = nn.Sequential(SinusoidalPosEmb(cfg.time_dim), nn.Linear(cfg.time_dim, cfg.time_dim * 2),
                                      nn.Mish(), nn.Linear(cfg.time_dim * 2, cfg.time_dim))
        layers, width = [], cfg.state_dim + cfg.time_dim
        for h in cfg.hidden_dims:
            layers += [nn.Linear(width, h), nn.Mish()]
            width = h
        layers.append(nn.Linear(width, N_PAIRS))
        self.mlp = nn.Sequential(*layers)

    def forward(self, states: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        return self.mlp(torch.cat([states, self.time_mlp(t)], dim=-1))

    def plan_logits(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        """(B, 12) logits of normalized plans (B, K, state_dim) at their configured knot."""
        return self(x[:, self.cfg.knot], t)


class PairGoalValue(GoalBoundValue):
    """J(tau, t) = log p(next goal pair stacked | tau_t at the classifier's knot), 0 once the order
    stands; for a batch of plans whose goal orders were given by ``bind_goals``."""

    def __init__(self, classifier: PairClassifier, normalizer, task: StackingConfig = StackingConfig()):
        super().__init__(normalizer, task)
        self.classifier = classifier

    def forward(self, x: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        lower, upper, done = self.next_pairs(x)
        k = torch.as_tensor(PAIR_INDEX[upper.numpy(), lower.numpy()])
        logits = self.classifier.plan_logits(x, t)
        j = nn.functional.logsigmoid(logits[torch.arange(len(x)), k])
        return torch.where(done, torch.zeros_like(j), j)


# ---------------------------------------------------------------------- bundles
def default_pair_bundle(diffusion_bundle_name: str) -> str:
    return f"{diffusion_bundle_name}{PAIRS_SUFFIX}"


def save_pair_bundle(out_dir, classifier: PairClassifier, plan_space_sha256: str, training: dict,
                     metrics: dict | None = None, dtype: torch.dtype = torch.float32):
    model = {"pair_classifier": classifier.cfg.to_dict(), "plan_space_sha256": plan_space_sha256}
    return save_bundle(out_dir, PAIR_CLASSIFIER_KIND, model, classifier.state_dict(), training=training,
                       metrics=metrics, dtype=dtype)


def load_pair_classifier(name_or_path, base, allowed_roots=None) -> tuple[PairClassifier, str]:
    """The pair classifier for ``base``'s plans (a LoadedDiffusion): (net, its bundle's identity hash)."""
    path = resolve_bundle(name_or_path, allowed_roots)
    raw = read_config(path)
    if raw["kind"] != PAIR_CLASSIFIER_KIND:
        raise BundleError(f"{path}: a {raw['kind']!r} bundle, not a {PAIR_CLASSIFIER_KIND}")
    m = raw["model"]
    check_plan_space(path, m, base, "pair classifier", "rgg train pair-classifier --bundle ...")
    try:
        cfg = PairClassifierConfig.from_dict(m["pair_classifier"])
        if cfg.state_dim != base.config.transition_dim:
            raise ValueError(f"it reads {cfg.state_dim}-dim states, the plans have {base.config.transition_dim}")
        classifier = PairClassifier(cfg)
    except (TypeError, ValueError) as e:
        raise BundleError(f"{path / CONFIG_NAME}: model.pair_classifier does not build ({e})") from None
    load_weights_into(path, classifier, raw)
    return classifier.eval().requires_grad_(False), raw[HASH_FIELD]


def load_pair_goal_value(name_or_path, base, normalizer, task: StackingConfig = StackingConfig(),
                         allowed_roots=None) -> tuple[PairGoalValue, str]:
    """J of the classifier bundle for ``base``'s plans: (PairGoalValue, its value id)."""
    classifier, bundle_id = load_pair_classifier(name_or_path, base, allowed_roots)
    return PairGoalValue(classifier, normalizer, task), f"pair-classifier:{bundle_id}"
