"""A small, exact-resume training loop shared by the diffusion model and the gap predictor.

Adam, an EMA copy of the weights (Diffuser: decay 0.995, updated every 10 steps, copied outright
before step 2000), a tqdm bar with the loss, an atomic checkpoint every ``checkpoint_every`` steps
and at the end. Resuming restores weights, EMA, optimizer and both RNG streams (numpy for batch
indices, torch for diffusion noise), so an interrupted run ends with the same weights as an
uninterrupted one.

Inside a torch.distributed process group (``rgg_ros.scale.ddp``: ``rgg train ... --nproc N`` or
torchrun) the model is wrapped in DistributedDataParallel: each of the N ranks draws ``batch_size /
N`` samples from its own streams (numpy ``[seed, rank]``, torch ``seed + rank``), the gradients are
averaged, the logged loss is the mean over ranks, and rank 0 alone writes the checkpoint, holding
every rank's RNG state; a checkpoint resumes on the same number of ranks only.

Devices: ``device`` (default: ``rgg_ros.device.current_device()``, CPU unless a ``using_device``
block says otherwise) holds the model, its EMA copy and the torch.Generator of the diffusion noise;
batches come from numpy on the CPU and are moved there. Checkpoints hold CPU tensors whatever the
device, and load onto the device of the run that resumes them: a run checkpointed on CUDA resumes
on CPU and the other way round, with weights, EMA, optimizer and the numpy stream exact. The torch
noise stream is device-specific (a CUDA generator's state is no CPU generator's): resumed on
another kind of device it is reseeded from (seed, rank, step), with a warning. Several processes
(DDP, gloo) train on CPU only.
"""
from __future__ import annotations

import copy
import math
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch
from tqdm import tqdm

from rgg_ros.device import check_processes, current_device, resolve_device, to_device
from rgg_ros.training.checkpoint import (CheckpointError, load_checkpoint, optimizer_from_tensors,
                                         optimizer_to_tensors, save_checkpoint)

CHECKPOINT_NAME = "checkpoint.safetensors"
# Checkpoints are split into files of at most this size, so a run fits a repository that caps files
# at 15 MB and a later machine resumes it from what was committed (the cap leaves room for metadata)
MAX_CHECKPOINT_FILE_BYTES = 12 * 2**20
# the command-line flag of each field `rgg train` sets, so a refusal names what the user typed
FLAGS = {"steps": "--steps", "batch_size": "--batch-size", "learning_rate": "--lr",
         "checkpoint_every": "--checkpoint-every", "seed": "--seed"}


class TrainingDiverged(ValueError):
    """The loss became NaN or infinite; nothing from that step on is saved."""


@dataclass
class TrainConfig:
    steps: int = 20_000
    batch_size: int = 64
    learning_rate: float = 2e-4
    ema_decay: float = 0.995
    ema_every: int = 10
    ema_start: int = 2_000
    checkpoint_every: int = 1_000
    seed: int = 0

    def __post_init__(self):
        def name(key: str) -> str:
            return f"{FLAGS[key]} ({key})" if key in FLAGS else key

        for key, minimum in (("steps", 1), ("batch_size", 1), ("checkpoint_every", 1), ("ema_every", 1),
                             ("ema_start", 0), ("seed", 0)):
            v = getattr(self, key)
            if not isinstance(v, int) or isinstance(v, bool) or v < minimum:
                raise ValueError(f"{name(key)} must be an integer >= {minimum}, got {v!r}")
        if not (isinstance(self.learning_rate, (int, float)) and math.isfinite(self.learning_rate)
                and self.learning_rate > 0):
            raise ValueError(f"{name('learning_rate')} must be a finite number > 0, got {self.learning_rate!r}")
        if not (isinstance(self.ema_decay, (int, float)) and 0.0 <= self.ema_decay <= 1.0):
            raise ValueError(f"{name('ema_decay')} must be in [0, 1], got {self.ema_decay!r}")

    @classmethod
    def from_dict(cls, d: dict) -> "TrainConfig":
        return cls(**d)


@dataclass
class TrainResult:
    step: int
    finished: bool
    seconds: float                      # wall time of all sessions of this run together
    losses: list[float] = field(default_factory=list)  # mean loss per logging window

    @property
    def final_loss(self) -> float:
        return self.losses[-1] if self.losses else float("nan")


SampleBatch = Callable[[int, np.random.Generator], object]
LossFn = Callable[[torch.nn.Module, object, torch.Generator], torch.Tensor]


class _LossModule(torch.nn.Module):
    """The loss as a module's forward, so DistributedDataParallel sees the pass it synchronizes."""

    def __init__(self, model: torch.nn.Module, loss_fn: LossFn):
        super().__init__()
        self.model, self.loss_fn = model, loss_fn

    def forward(self, batch, gen: torch.Generator) -> torch.Tensor:
        return self.loss_fn(self.model, batch, gen)


def _process_group():
    import torch.distributed as dist

    return dist if dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1 else None


class Trainer:
    """Train ``model`` on ``loss_fn(model, sample_batch(batch_size, rng), gen)``."""

    LOG_EVERY = 100

    def __init__(self, model: torch.nn.Module, loss_fn: LossFn, sample_batch: SampleBatch,
                 cfg: TrainConfig, run_dir: str | Path, desc: str = "train",
                 device: str | torch.device | None = None):
        """``device``: where the model trains (moved there in place); default ``current_device()``."""
        self.device = current_device() if device is None else resolve_device(device)
        self.dist = _process_group()
        self.rank, self.world = (self.dist.get_rank(), self.dist.get_world_size()) if self.dist else (0, 1)
        check_processes(self.device, self.world, what=f"{self.world} training processes")
        self.model, self.loss_fn, self.sample_batch, self.cfg = model.to(self.device), loss_fn, sample_batch, cfg
        self.run_dir = Path(run_dir)
        self.desc = desc
        self.params = [p for p in model.parameters() if p.requires_grad]
        self.optimizer = torch.optim.Adam(self.params, lr=cfg.learning_rate)
        self.ema = copy.deepcopy(model).requires_grad_(False)
        if cfg.batch_size % self.world:
            raise ValueError(f"--batch-size {cfg.batch_size} must be a multiple of the {self.world} processes")
        self.local_batch = cfg.batch_size // self.world
        self.rng = np.random.default_rng(cfg.seed if self.dist is None else [cfg.seed, self.rank])
        self.gen = torch.Generator(device=self.device).manual_seed(cfg.seed + self.rank)
        if self.dist is None:
            self.forward = lambda batch, gen: self.loss_fn(self.model, batch, gen)
        else:
            from torch.nn.parallel import DistributedDataParallel

            self.forward = DistributedDataParallel(_LossModule(model, loss_fn))
        self.step = 0
        self.seconds = 0.0
        self.losses: list[float] = []

    @property
    def checkpoint_path(self) -> Path:
        return self.run_dir / CHECKPOINT_NAME

    # ------------------------------------------------------------------ checkpoints
    def _gather_rng(self) -> list:
        """Every rank's (numpy, torch) RNG state, on every rank (one collective)."""
        mine = (self.rng.bit_generator.state, self.gen.get_state())
        if self.dist is None:
            return [mine]
        states = [None] * self.world
        self.dist.all_gather_object(states, mine)
        return states

    def save(self) -> None:
        states = self._gather_rng()
        if self.rank != 0:
            self.dist.barrier()   # rank 0 writes; everyone goes on once the file is in place
            return
        self._write(states)
        if self.dist is not None:
            self.dist.barrier()

    def _write(self, states: list) -> None:
        opt_tensors, opt_meta = optimizer_to_tensors(self.optimizer)
        tensors = {f"model.{k}": v for k, v in self.model.state_dict().items()}
        tensors |= {f"ema.{k}": v for k, v in self.ema.state_dict().items()}
        tensors |= opt_tensors
        tensors["torch_rng"] = self.gen.get_state()
        meta = {"step": self.step, "seconds": self.seconds, "losses": self.losses,
                "numpy_rng": self.rng.bit_generator.state, "optimizer": opt_meta,
                "train_config": asdict(self.cfg), "torch_rng_device": self.gen.device.type}
        if self.world > 1:
            meta["world_size"] = self.world
            meta["rank_numpy_rng"] = [s[0] for s in states]
            tensors |= {f"torch_rng.rank{r}": s[1] for r, s in enumerate(states)}
        save_checkpoint(self.checkpoint_path, tensors, meta, max_file_bytes=MAX_CHECKPOINT_FILE_BYTES)

    def start_from(self, weights: dict[str, torch.Tensor], step: int, seconds: float, losses: list[float]) -> None:
        """Seed a new run with trained weights (model and EMA both), at the step count they were
        trained for, and checkpoint it: a warm start where the original run's optimizer state is
        gone (Adam's moments start afresh; the batches are new draws)."""
        self.model.load_state_dict(weights)
        self.ema.load_state_dict(weights)
        self.step, self.seconds, self.losses = int(step), float(seconds), list(losses)
        self.save()

    def load(self) -> None:
        """Restore the run from its checkpoint, refusing one that is damaged or of another run."""
        tensors, meta = load_checkpoint(self.checkpoint_path)  # content hash verified there
        try:
            self._restore(tensors, meta)
        except (KeyError, TypeError, RuntimeError) as e:  # a hash-consistent file of another model
            raise CheckpointError(f"{self.checkpoint_path}: checkpoint does not fit this run "
                                  f"({type(e).__name__}: {e})") from None

    def _restore(self, tensors: dict, meta: dict) -> None:
        # The step target may change (extend or shorten a run); everything else must match.
        saved, now = dict(meta["train_config"]), asdict(self.cfg)
        saved.pop("steps"), now.pop("steps")
        if saved != now:
            raise ValueError(f"{self.checkpoint_path}: checkpoint was written with training config "
                             f"{meta['train_config']}, not {asdict(self.cfg)}; resume with the same settings")
        if meta["step"] > self.cfg.steps:
            raise ValueError(f"{self.checkpoint_path}: checkpoint is at step {meta['step']}, past --steps {self.cfg.steps}")
        # the file holds CPU tensors: weights go to this run's device here; the optimizer's moments
        # follow their parameters in Optimizer.load_state_dict (its step counts stay on CPU, as
        # Adam keeps them); generator states stay CPU byte tensors, what Generator.set_state takes
        on_device = {k: v.to(self.device) for k, v in tensors.items() if k.startswith(("model.", "ema."))}
        self.model.load_state_dict({k[6:]: v for k, v in on_device.items() if k.startswith("model.")})
        self.ema.load_state_dict({k[4:]: v for k, v in on_device.items() if k.startswith("ema.")})
        saved_world = meta.get("world_size", 1)
        if saved_world != self.world:
            raise ValueError(f"{self.checkpoint_path}: checkpoint was written by {saved_world} training "
                             f"process(es); resume it with --nproc {saved_world}, not {self.world}")
        optimizer_from_tensors(self.optimizer, tensors, meta["optimizer"])
        if self.world > 1:
            self._restore_torch_rng(tensors[f"torch_rng.rank{self.rank}"], meta)
            self.rng.bit_generator.state = meta["rank_numpy_rng"][self.rank]
        else:
            self._restore_torch_rng(tensors["torch_rng"], meta)
            self.rng.bit_generator.state = meta["numpy_rng"]
        self.step, self.seconds, self.losses = meta["step"], meta["seconds"], meta["losses"]

    def _restore_torch_rng(self, state: torch.Tensor, meta: dict) -> None:
        """The noise generator's saved state; from another kind of device (whose state this
        generator cannot take) a reseed from (seed, rank, step) instead, said in a warning."""
        saved = meta.get("torch_rng_device", "cpu")    # checkpoints before devices: CPU generators
        if saved == self.gen.device.type:
            self.gen.set_state(state.cpu())
            return
        seed = int(np.random.SeedSequence([self.cfg.seed, self.rank, int(meta["step"])]).generate_state(1)[0])
        self.gen.manual_seed(seed)
        warnings.warn(f"{self.checkpoint_path}: checkpoint was written on {saved}, this run trains on "
                      f"{self.gen.device.type}: weights, EMA, optimizer and batch order resume exactly, the "
                      f"diffusion noise continues from a fresh seed (a {saved} generator's state does not "
                      f"transfer)", stacklevel=3)

    # ------------------------------------------------------------------ ranks agree
    def _all_ranks_finite(self, loss: torch.Tensor) -> bool:
        finite = bool(torch.isfinite(loss.detach()).all())
        return finite if self.dist is None else not self._any_rank(not finite)

    def _any_rank(self, flag: bool) -> bool:
        if self.dist is None:
            return bool(flag)
        t = torch.tensor([float(flag)])
        self.dist.all_reduce(t, op=self.dist.ReduceOp.MAX)
        return bool(t.item() > 0)

    def _mean_over_ranks(self, value: float) -> float:
        if self.dist is None:
            return value
        t = torch.tensor([value], dtype=torch.float64)
        self.dist.all_reduce(t)
        return float(t.item() / self.world)

    # ------------------------------------------------------------------ the loop
    def _update_ema(self) -> None:
        if self.step < self.cfg.ema_start:
            self.ema.load_state_dict(self.model.state_dict())
            return
        with torch.no_grad():
            for e, p in zip(self.ema.parameters(), self.model.parameters()):
                e.mul_(self.cfg.ema_decay).add_(p, alpha=1.0 - self.cfg.ema_decay)

    def train(self, resume: bool = False, stop_at: int | None = None, time_budget_s: float | None = None,
              progress: bool = True) -> TrainResult:
        """Run to ``cfg.steps`` (or ``stop_at`` / ``time_budget_s`` seconds of this call, checkpointing
        there)."""
        if resume and self.checkpoint_path.exists():
            self.load()
        target = self.cfg.steps if stop_at is None else min(stop_at, self.cfg.steps)
        t0 = time.perf_counter()
        seconds_at_start = self.seconds
        window: list[float] = []
        self.model.train()
        bar = tqdm(total=self.cfg.steps, initial=self.step, desc=self.desc, disable=not progress,
                   mininterval=1.0, unit="step")
        while self.step < target:
            batch = to_device(self.sample_batch(self.local_batch, self.rng), self.device)
            loss = self.forward(batch, self.gen)
            if not self._all_ranks_finite(loss):
                bar.close()
                raise TrainingDiverged(f"{self.desc}: loss is {loss.item()} at step {self.step + 1}; stopped "
                                       f"without saving it (the last checkpoint in {self.run_dir} is kept); "
                                       f"try a lower --lr")
            self.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.optimizer.step()
            self.step += 1
            window.append(loss.item())
            if self.step % self.cfg.ema_every == 0:
                self._update_ema()
            if self.step % self.LOG_EVERY == 0:
                self.losses.append(self._mean_over_ranks(float(np.mean(window))))
                window = []
                bar.set_postfix(loss=f"{self.losses[-1]:.4f}")
            bar.update(1)
            self.seconds = seconds_at_start + time.perf_counter() - t0
            # the budget is this invocation's: a resumed run (or one warm-started from a bundle)
            # carries its earlier seconds in self.seconds
            out_of_time = time_budget_s is not None and self._any_rank(self.seconds - seconds_at_start >= time_budget_s)
            if self.step % self.cfg.checkpoint_every == 0 or self.step == target or out_of_time:
                self.save()
            if out_of_time:
                break
        bar.close()
        self.model.eval()
        return TrainResult(self.step, self.step >= self.cfg.steps, self.seconds, list(self.losses))
