"""The ``--budget`` presets of ``rgg reproduce``: what each stage computes with.

``smoke`` runs in minutes on a laptop CPU (the tests run it): tiny data, a tiny model, tens of
training steps, a few labels, short episodes; its scores mean nothing. ``cpu`` is what the shipped
hopper-medium bundles were made with on a CPU (their ``config.json`` records it) and the protocol
they were reported on. ``reference`` is the paper's: U-Net width 32, 1M diffusion steps, DDPM over
all T = 20 steps, 64 candidates and Diffuser's two guide steps: a GPU's work.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, field

# the settings of every preset were chosen on seeds 0-14; results are reported on seeds 100-114
TUNING_SEED = 0
TUNING_EPISODES = 15
REPORT_SEED = 100


@dataclass(frozen=True)
class DataBudget:
    steps: int                      # rows `rgg data <env>` rolls out (D4RL's 1M)
    seed: int = 0


@dataclass(frozen=True)
class DiffuserBudget:
    steps: int
    dim: int                        # U-Net width
    batch_size: int = 32
    horizon: int | None = None      # None: the domain's (locomotion 32)
    n_timesteps: int | None = None  # diffusion steps T; None: the domain's (locomotion 20)
    checkpoint_every: int = 1000
    seed: int = 0


@dataclass(frozen=True)
class ValueBudget:
    steps: int
    batch_size: int = 32
    checkpoint_every: int = 1000
    seed: int = 0


@dataclass(frozen=True)
class LabelBudget:
    plans: int
    chunk_size: int                 # plans per resumable chunk
    batch_size: int = 100
    gap_reading: str = "fast"       # the domain's named gap reading the labels are made with
    seed: int = 0


@dataclass(frozen=True)
class GapBudget:
    steps: int
    batch_size: int = 32
    checkpoint_every: int = 500
    seed: int = 0


@dataclass(frozen=True)
class EvalBudget:
    episodes: int
    seed: int = REPORT_SEED            # first episode seed: the held-out ones
    tuning_seed: int = TUNING_SEED     # where the planner settings were chosen (recorded, not run)
    max_steps: int | None = None       # None: the 1,000-step time limit
    n_samples: int | None = None       # candidates per control step; None: the domain's (CPU 8)
    sampler: str | None = None         # None: the domain's (CPU DDIM-5); "ddpm": every diffusion step
    reference_guidance: bool = False   # Diffuser's two guide steps even where the domain trades one for latency
    batch_size: int = 50               # episodes per lockstep chunk (a Ray task with --workers)

    @property
    def seeds(self) -> tuple[int, int]:
        return self.seed, self.seed + self.episodes - 1

    @property
    def tuning_seeds(self) -> tuple[int, int]:
        return self.tuning_seed, self.tuning_seed + TUNING_EPISODES - 1


@dataclass(frozen=True)
class Budget:
    name: str
    data: DataBudget
    diffuser: DiffuserBudget
    value: ValueBudget
    labels: LabelBudget
    gap: GapBudget
    eval: EvalBudget
    note: str = field(default="", compare=False)

    def to_dict(self) -> dict:
        return asdict(self)


SMOKE = Budget(
    name="smoke",
    data=DataBudget(steps=3_000),
    diffuser=DiffuserBudget(steps=40, dim=8, checkpoint_every=20),
    value=ValueBudget(steps=40, checkpoint_every=20),
    labels=LabelBudget(plans=60, chunk_size=20, batch_size=20),
    gap=GapBudget(steps=40, batch_size=8, checkpoint_every=20),
    eval=EvalBudget(episodes=2, max_steps=12, n_samples=2),
    note="minutes on a laptop CPU; checks that every stage runs, its scores mean nothing")

# the shipped rgg_ros/models/hopper-medium{,-value,-gap}: their config.json's training records
CPU = Budget(
    name="cpu",
    data=DataBudget(steps=1_000_000),
    diffuser=DiffuserBudget(steps=38_980, dim=16),
    value=ValueBudget(steps=22_909),
    labels=LabelBudget(plans=12_000, chunk_size=500),
    gap=GapBudget(steps=20_000),
    eval=EvalBudget(episodes=15),
    note="the shipped hopper-medium bundles' settings and protocol (one CPU core: hours)")

REFERENCE = Budget(
    name="reference",
    data=DataBudget(steps=1_000_000),
    diffuser=DiffuserBudget(steps=1_000_000, dim=32, checkpoint_every=10_000),
    value=ValueBudget(steps=200_000, checkpoint_every=10_000),
    labels=LabelBudget(plans=500_000, chunk_size=5_000, gap_reading="official"),
    gap=GapBudget(steps=200_000, checkpoint_every=10_000),
    eval=EvalBudget(episodes=15, n_samples=64, sampler="ddpm", reference_guidance=True),
    note="the paper's settings (width 32, 1M steps, DDPM over T 20, 64 candidates): for a GPU")

PRESETS: dict[str, Budget] = {b.name: b for b in (SMOKE, CPU, REFERENCE)}


def budget_named(name: str) -> Budget:
    if name not in PRESETS:
        raise ValueError(f"no budget preset {name!r}; expected one of {', '.join(PRESETS)}")
    return PRESETS[name]
