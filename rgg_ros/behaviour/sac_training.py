"""Train a locomotion behaviour policy with SAC (stable-baselines3), as D4RL's were made.

The run lives in ``runs/policy/<env>/``:

- ``sac.zip``: SB3's own checkpoint (networks, optimizers). It holds pickles, so it is only ever
  read back to resume *this* run and never leaves the folder;
- ``replay.npz``: the replay buffer's filled rows as plain arrays (the medium-replay data);
- ``checkpoints/step_<N>/``: the actor at each evaluation, as a plain policy folder;
- ``progress.json``: the config, the learning curve and the timing.

Every file is written to a temporary name and renamed into place, so a run killed at any moment
resumes from its last checkpoint. After each evaluation the policy nearest the medium target (a
third of D4RL's expert return) and the best policy so far are copied to
``<policies>/<env>-medium`` and ``<policies>/<env>-best`` with a ``results.json``.
"""
from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

PROGRESS_FILE = "progress.json"
SB3_CHECKPOINT = "sac.zip"
REPLAY_FILE = "replay.npz"
# Episodes seeded apart from the final assessment's seeds 0-9, so selecting a checkpoint on the
# training-time evaluation does not also choose the seeds it is reported on.
TRAIN_EVAL_SEED_BASE = 10_000
ASSESSMENT_SEEDS = tuple(range(10))
# The settings that make two runs the same run; total_steps and the time budget may change on resume.
RUN_IDENTITY = ("env", "seed", "hidden_sizes", "learning_rate", "batch_size", "learning_starts",
                "gamma", "tau", "replay_capacity", "eval_every", "eval_episodes")


@dataclass(frozen=True)
class SacRunConfig:
    env: str
    total_steps: int = 300_000
    seed: int = 0
    hidden_sizes: tuple[int, ...] = (256, 256)
    # stable-baselines3's SAC defaults (which reach a medium Hopper in ~90k steps here)
    learning_rate: float = 3e-4
    batch_size: int = 256
    learning_starts: int = 100
    gamma: float = 0.99
    tau: float = 0.005
    # the buffer never wraps, so the replay is the whole training history in order (medium-replay)
    replay_capacity: int = 1_000_000
    eval_every: int = 5_000
    eval_episodes: int = 10
    # None: a third of D4RL's expert reference return (D4RL's definition of "medium")
    medium_target_return: float | None = None

    def __post_init__(self):
        from rgg_ros.tasks.locomotion_spec import locomotion_spec

        locomotion_spec(self.env)
        for name in ("total_steps", "batch_size", "replay_capacity", "eval_every", "eval_episodes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
        for name in ("seed", "learning_starts"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be an integer >= 0, got {v!r}")
        for name in ("learning_rate", "tau"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and positive, got {v!r}")
        if not 0 < self.gamma <= 1:
            raise ValueError(f"gamma must lie in (0, 1], got {self.gamma!r}")
        if self.total_steps > self.replay_capacity:
            raise ValueError(f"total_steps ({self.total_steps}) exceeds replay_capacity ({self.replay_capacity}): "
                             f"the replay buffer would wrap and lose the medium-replay history")
        if not self.hidden_sizes or not all(isinstance(h, int) and h >= 1 for h in self.hidden_sizes):
            raise ValueError(f"hidden_sizes must be integers >= 1, got {self.hidden_sizes!r}")
        if self.medium_target_return is not None and not math.isfinite(self.medium_target_return):
            raise ValueError(f"medium_target_return must be finite, got {self.medium_target_return!r}")

    @property
    def target_return(self) -> float:
        from rgg_ros.tasks.locomotion_spec import locomotion_spec

        if self.medium_target_return is not None:
            return float(self.medium_target_return)
        return locomotion_spec(self.env).expert_return / 3.0


@dataclass
class CurvePoint:
    step: int
    seconds: float
    return_mean: float
    return_std: float
    train_return_recent: float | None  # mean of the last training episodes (stochastic policy)


@dataclass
class RunProgress:
    config: dict
    steps: int = 0
    seconds: float = 0.0
    curve: list[dict] = field(default_factory=list)
    resumes: int = 0


def _atomic_json(path: Path, obj) -> None:
    from sim_bridge.controllers.mlp_policy import write_json_atomic

    write_json_atomic(path, obj)


def _save_sb3(model, run_dir: Path) -> None:
    tmp = run_dir / f".{SB3_CHECKPOINT}.tmp.zip"   # SB3 appends .zip to a name without it
    model.save(tmp)
    os.replace(tmp, run_dir / SB3_CHECKPOINT)


def _save_replay(buffer, run_dir: Path) -> None:
    n = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {"observations": buffer.observations[:n, 0], "next_observations": buffer.next_observations[:n, 0],
              "actions": buffer.actions[:n, 0], "rewards": buffer.rewards[:n, 0],
              "dones": buffer.dones[:n, 0].astype(bool), "timeouts": buffer.timeouts[:n, 0].astype(bool)}
    tmp = run_dir / f".{REPLAY_FILE}.tmp"
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, run_dir / REPLAY_FILE)


def read_replay(run_dir: Path) -> dict[str, np.ndarray]:
    with np.load(Path(run_dir) / REPLAY_FILE, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def _load_replay(buffer, run_dir: Path) -> int:
    arrays = read_replay(run_dir)
    n = len(arrays["observations"])
    if n > buffer.buffer_size:
        raise ValueError(f"{run_dir / REPLAY_FILE}: {n} rows exceed the replay capacity {buffer.buffer_size}")
    buffer.observations[:n, 0] = arrays["observations"]
    buffer.next_observations[:n, 0] = arrays["next_observations"]
    buffer.actions[:n, 0] = arrays["actions"]
    buffer.rewards[:n, 0] = arrays["rewards"]
    buffer.dones[:n, 0] = arrays["dones"]
    buffer.timeouts[:n, 0] = arrays["timeouts"]
    if n:
        # the episode in flight when the run stopped is cut here: a time-out, never a fall
        buffer.dones[n - 1, 0] = 1.0
        buffer.timeouts[n - 1, 0] = 1.0
    buffer.pos, buffer.full = n % buffer.buffer_size, n == buffer.buffer_size
    return n


def read_progress(run_dir: Path) -> RunProgress | None:
    path = Path(run_dir) / PROGRESS_FILE
    if not path.is_file():
        return None
    d = json.loads(path.read_text())
    return RunProgress(**d)


def nearest_to_target(curve: list[dict], target: float) -> dict:
    return min(curve, key=lambda p: (abs(p["return_mean"] - target), p["step"]))


def best_point(curve: list[dict]) -> dict:
    return max(curve, key=lambda p: (p["return_mean"], -p["step"]))


def checkpoint_dir(run_dir: Path, step: int) -> Path:
    return Path(run_dir) / "checkpoints" / f"step_{step:07d}"


def publish_policies(run_dir: Path, policies_dir: Path, progress: RunProgress, cfg: SacRunConfig,
                     assess: bool = True) -> dict[str, dict]:
    """Copy the medium (nearest the target) and best checkpoints to ``<policies>/<env>-<role>``
    with a results.json (selection, learning curve, assessment on seeds 0-9)."""
    from sim_bridge.controllers.mlp_policy import MlpPolicy, copy_policy
    from sim_bridge.controllers.policy_evaluation import evaluate_policy

    chosen = {"medium": nearest_to_target(progress.curve, cfg.target_return), "best": best_point(progress.curve)}
    rules = {"medium": f"the evaluation return nearest {cfg.target_return:.1f} (a third of the expert reference "
                       f"return {3 * cfg.target_return:.1f})" if cfg.medium_target_return is None else
                       f"the evaluation return nearest {cfg.target_return:.1f}",
             "best": "the highest evaluation return reached in this run (not an expert)"}
    published = {}
    for role, point in chosen.items():
        dst = Path(policies_dir) / f"{cfg.env}-{role}"
        src = checkpoint_dir(run_dir, point["step"])
        results_path = dst / "results.json"
        previous = json.loads(results_path.read_text()) if results_path.is_file() else {}
        policy = copy_policy(src, dst)
        loaded = MlpPolicy.load(policy)
        assessment = previous.get("assessment") if previous.get("policy_sha256") == loaded.content_sha256 else None
        if assess and assessment is None:
            assessment = evaluate_policy(cfg.env, loaded.act, list(ASSESSMENT_SEEDS)).to_json()
        results = {
            "env": cfg.env, "role": role, "selection": rules[role], "selected_step": point["step"],
            "selected_eval_return": point["return_mean"], "policy_sha256": loaded.content_sha256,
            "assessment": assessment,
            "training": {"algorithm": "SAC (stable-baselines3 2.9.2)", "config": asdict(cfg),
                         "steps": progress.steps, "seconds": round(progress.seconds, 1),
                         "steps_per_second": round(progress.steps / max(progress.seconds, 1e-9), 2),
                         "resumes": progress.resumes},
            "learning_curve": [{"step": p["step"], "return": p["return_mean"], "return_std": p["return_std"],
                                "train_return_recent": p["train_return_recent"], "minutes": round(p["seconds"] / 60, 2)}
                               for p in progress.curve],
        }
        _atomic_json(results_path, results)
        published[role] = results
    return published


def publish_replay(run_dir: Path, policies_dir: Path, cfg: SacRunConfig) -> Path:
    """Write the replay buffer up to the published medium checkpoint beside that policy (the
    medium-replay data: it exists only in this run, so it is kept with the policy)."""
    from sim_bridge.data.locomotion_datasets import policy_folder, replay_from_buffer, save_replay

    results = json.loads((policy_folder(policies_dir, cfg.env, "medium") / "results.json").read_text())
    step = int(results["selected_step"])
    arrays = replay_from_buffer(read_replay(run_dir), step)
    params = {"env": cfg.env, "source": "SAC replay buffer (stable-baselines3), training order",
              "rows": step, "medium_step": step, "policy_sha256": results["policy_sha256"], "seed": cfg.seed}
    return save_replay(policies_dir, cfg.env, arrays, params)


def publish_run(run_dir: str | Path, policies_dir: str | Path, cfg: SacRunConfig) -> dict[str, dict]:
    """Publish the medium and best policies and the medium-replay buffer of an existing run."""
    run_dir, policies_dir = Path(run_dir), Path(policies_dir)
    progress = read_progress(run_dir)
    if progress is None or not progress.curve:
        raise FileNotFoundError(f"{run_dir}: no training run with an evaluated checkpoint there")
    published = publish_policies(run_dir, policies_dir, progress, cfg)
    publish_replay(run_dir, policies_dir, cfg)
    return published


def train_policy(cfg: SacRunConfig, run_dir: str | Path, policies_dir: str | Path | None,
                 time_budget_min: float | None = None, threads: int = 1, progress_bar: bool = True,
                 log=print) -> RunProgress:
    """Train (or resume) until ``total_steps`` or the time budget; returns the progress record."""
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from tqdm import tqdm

    from rgg_ros.behaviour.actor_export import export_actor
    from sim_bridge.controllers.mlp_policy import MlpPolicy
    from sim_bridge.controllers.policy_evaluation import evaluate_policy
    from sim_bridge.envs.locomotion import LocomotionEnv, make_gym_env

    if time_budget_min is not None and not (math.isfinite(time_budget_min) and time_budget_min > 0):
        raise ValueError(f"time_budget_min must be finite and positive, got {time_budget_min!r}")
    torch.set_num_threads(threads)
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    env = make_gym_env(cfg.env)
    progress = read_progress(run_dir)
    if progress is not None and (run_dir / SB3_CHECKPOINT).is_file():
        mismatch = [k for k in RUN_IDENTITY if progress.config.get(k) != json.loads(json.dumps(asdict(cfg)))[k]]
        if mismatch:
            raise ValueError(f"{run_dir}: the run there was made with other settings ({', '.join(mismatch)}); "
                             f"use another --run-dir or the same settings")
        model = SAC.load(run_dir / SB3_CHECKPOINT, env=env, device="cpu")  # this run's own file
        rows = _load_replay(model.replay_buffer, run_dir)
        if rows != model.num_timesteps or rows != progress.steps:
            raise ValueError(f"{run_dir}: replay rows {rows}, checkpoint steps {model.num_timesteps} and "
                             f"progress steps {progress.steps} disagree")
        progress.resumes += 1
        progress.config = asdict(cfg)
        log(f"resuming {run_dir} at step {progress.steps:,}")
    else:
        model = SAC("MlpPolicy", env, learning_rate=cfg.learning_rate, buffer_size=cfg.replay_capacity,
                    learning_starts=cfg.learning_starts, batch_size=cfg.batch_size, tau=cfg.tau, gamma=cfg.gamma,
                    policy_kwargs={"net_arch": list(cfg.hidden_sizes)}, seed=cfg.seed, device="cpu", verbose=0)
        progress = RunProgress(config=asdict(cfg))

    eval_env = LocomotionEnv(cfg.env)
    eval_seeds = [TRAIN_EVAL_SEED_BASE + i for i in range(cfg.eval_episodes)]
    bar = tqdm(total=cfg.total_steps, initial=progress.steps, desc=f"SAC {cfg.env}", unit="step",
               disable=not progress_bar, mininterval=2.0, smoothing=0.05)

    class _Bar(BaseCallback):
        def _on_step(self) -> bool:
            bar.update(1)
            return True

    started = time.perf_counter()
    seconds_before = progress.seconds
    chunk_seconds = 0.0
    try:
        while progress.steps < cfg.total_steps:
            elapsed_min = (time.perf_counter() - started) / 60
            if time_budget_min is not None and elapsed_min + chunk_seconds / 60 > time_budget_min:
                log(f"time budget of {time_budget_min} min reached at step {progress.steps:,}")
                break
            t0 = time.perf_counter()
            chunk = min(cfg.eval_every - progress.steps % cfg.eval_every, cfg.total_steps - progress.steps)
            model.learn(total_timesteps=chunk, reset_num_timesteps=False, callback=_Bar(), progress_bar=False)
            progress.steps = int(model.num_timesteps)
            folder = export_actor(model, cfg.env, checkpoint_dir(run_dir, progress.steps),
                                  {"algorithm": "SAC", "library": "stable-baselines3 2.9.2",
                                   "step": progress.steps, "seed": cfg.seed})
            evaluation = evaluate_policy(cfg.env, MlpPolicy.load(folder).act, eval_seeds, env=eval_env)
            recent = [e["r"] for e in list(model.ep_info_buffer)[-10:]]
            progress.seconds = seconds_before + time.perf_counter() - started
            progress.curve.append(asdict(CurvePoint(
                progress.steps, round(progress.seconds, 1), round(evaluation.return_mean, 3),
                round(float(np.std(evaluation.returns)), 3),
                round(float(np.mean(recent)), 3) if recent else None)))
            _save_replay(model.replay_buffer, run_dir)
            _save_sb3(model, run_dir)
            _atomic_json(run_dir / PROGRESS_FILE, asdict(progress))
            rate = progress.steps / max(progress.seconds, 1e-9)
            bar.write(f"step {progress.steps:,}: eval return {evaluation.return_mean:.1f} +- "
                      f"{np.std(evaluation.returns):.1f} ({cfg.eval_episodes} episodes), train recent "
                      f"{progress.curve[-1]['train_return_recent']}, {rate:.1f} steps/s overall")
            if policies_dir is not None:
                publish_policies(run_dir, Path(policies_dir), progress, cfg)
            chunk_seconds = time.perf_counter() - t0
    finally:
        bar.close()
        eval_env.close()
        env.close()
    if policies_dir is not None and progress.curve:
        publish_replay(run_dir, Path(policies_dir), cfg)
    return progress
