"""D4RL-style locomotion datasets from the committed behaviour policies.

- ``<env>-medium``: ``steps`` samples rolled out from ``<env>-medium`` (the checkpoint whose return is
  nearest a third of D4RL's expert reference);
- ``<env>-medium-replay``: the SAC replay buffer up to that checkpoint, in training order (stored
  beside the policy as ``replay.npz``, since it cannot be regenerated without retraining);
- ``<env>-medium-expert``: the medium samples followed by ``steps`` samples of ``<env>-best``, the
  best policy the in-project training reached (not an expert: none is affordable here).

Arrays carry D4RL's keys plus ``next_observations``; the sidecar records the policy hashes.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim_bridge.controllers.mlp_policy import MlpPolicy, PolicyError
from sim_bridge.data.dataset_io import DatasetError, load_dataset, read_sidecar, save_dataset
from sim_bridge.data.locomotion_rollout import RolloutStats, rollout_policy
from sim_bridge.data.minari_export import episode_bounds
from rgg_ros.tasks.locomotion_spec import DATASET_KINDS, LOCOMOTION_SPECS, locomotion_spec, normalized_score, robot_of
from rgg_ros.tasks.mujoco_specs import MUJOCO_SPECS, mujoco_spec

LOCOMOTION_COLLECTOR_VERSION = 1
REPLAY_NAME = "replay"         # <policies>/<env>-medium/replay.npz (+ .json)
EXPERT_PART_STREAM = 1         # the medium-expert's second half draws from SeedSequence([seed, 1])


def locomotion_schema(env: str) -> dict[str, tuple[str, tuple[int, ...]]]:
    """The arrays of a dataset of body ``env`` (any of ``rgg_ros.tasks.mujoco_specs``)."""
    spec = mujoco_spec(env)
    o, a = (spec.observation_dim,), (spec.action_dim,)
    return {"observations": ("float32", o), "actions": ("float32", a), "rewards": ("float32", ()),
            "terminals": ("bool", ()), "timeouts": ("bool", ()), "next_observations": ("float32", o)}


def parse_dataset_name(name: str) -> tuple[str, str]:
    """``hopper-medium-replay`` -> ("hopper", "medium-replay"); anything else is refused by name."""
    try:
        env = robot_of(name)
    except ValueError:
        raise ValueError(f"unknown locomotion dataset {name!r}; expected <env>-<kind> with env one of "
                         f"{sorted(LOCOMOTION_SPECS)} and kind one of {list(DATASET_KINDS)}") from None
    return env, name.partition("-")[2]


def policy_folder(policies_dir: str | os.PathLike, env: str, role: str) -> Path:
    return Path(policies_dir) / f"{env}-{role}"


def load_role_policy(policies_dir: str | os.PathLike, env: str, role: str) -> MlpPolicy:
    folder = policy_folder(policies_dir, env, role)
    if not (folder / "policy.json").is_file():
        raise FileNotFoundError(f"{folder}: no {env} {role} policy; train one with "
                                f"`rgg data policy --env {env}` (it publishes {env}-medium and {env}-best)")
    policy = MlpPolicy.load(folder)
    if policy.config.env != env:
        raise PolicyError(f"{folder}: the policy is for {policy.config.env!r}, not {env!r}")
    return policy


def replay_from_buffer(buffer: dict[str, np.ndarray], rows: int) -> dict[str, np.ndarray]:
    """The first ``rows`` transitions of a SAC replay buffer (keys observations, next_observations,
    actions, rewards, dones, timeouts) as a dataset: a fall is a done that is not a time-out, and the
    last row is marked a time-out (the checkpoint cuts the episode in flight)."""
    n = len(buffer["observations"])
    if not 1 <= rows <= n:
        raise ValueError(f"rows must lie in [1, {n}], got {rows}")
    timeouts = np.asarray(buffer["timeouts"][:rows], bool).copy()
    terminals = np.asarray(buffer["dones"][:rows], bool) & ~timeouts
    if not terminals[-1]:
        timeouts[-1] = True
    return {"observations": np.asarray(buffer["observations"][:rows], np.float32),
            "actions": np.asarray(buffer["actions"][:rows], np.float32),
            "rewards": np.asarray(buffer["rewards"][:rows], np.float32).reshape(rows),
            "terminals": terminals, "timeouts": timeouts,
            "next_observations": np.asarray(buffer["next_observations"][:rows], np.float32)}


def save_replay(policies_dir: str | os.PathLike, env: str, arrays: dict[str, np.ndarray], params: dict) -> Path:
    return save_dataset(policy_folder(policies_dir, env, "medium"), REPLAY_NAME, arrays, params,
                        schema=locomotion_schema(env))


def load_locomotion_dataset(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict]:
    """Load and verify a dataset of a MuJoCo body (a locomotion robot, the pendulum); the body
    (hence the shapes) comes from its sidecar."""
    npz = Path(path)
    sidecar = npz.with_suffix(".json")
    if not sidecar.is_file():
        raise DatasetError(f"{npz}: sidecar {sidecar.name} with the content hash is missing")
    env = read_sidecar(sidecar)["params"].get("env")
    if env not in MUJOCO_SPECS:
        raise DatasetError(f"{sidecar}: sidecar 'params.env' is {env!r}, not a MuJoCo body "
                           f"({sorted(MUJOCO_SPECS)})")
    return load_dataset(npz, schema=locomotion_schema(env))


@dataclass
class LocomotionDatasetResult:
    name: str
    path: Path
    rows: int
    seconds: float
    parts: dict[str, dict] = field(default_factory=dict)
    minari_id: str | None = None

    def summary(self) -> str:
        lines = [f"wrote {self.path} ({self.rows:,} rows in {self.seconds:.1f} s)"]
        for part, s in self.parts.items():
            lines.append(f"  {part}: " + ", ".join(f"{k} {v}" for k, v in s.items()))
        if self.minari_id:
            lines.append(f"  minari dataset {self.minari_id!r}")
        return "\n".join(lines)


def _concat(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def _policy_record(policy: MlpPolicy) -> dict:
    return {"sha256": policy.content_sha256, "source": policy.config.source}


def replay_stats(env: str, arrays: dict[str, np.ndarray]) -> dict:
    """Rows, episodes and their mean return and normalized score: what the replay data holds, as
    a rollout's statistics say what its policy did (the buffer's last row ends an episode)."""
    bounds = episode_bounds(arrays["terminals"], arrays["timeouts"])
    mean_return = float(np.mean([arrays["rewards"][s:e].sum() for s, e in bounds]))
    return {"rows": len(arrays["observations"]), "episodes_ended": len(bounds),
            "return_mean": round(mean_return, 3), "normalized_score_mean": round(float(normalized_score(env, mean_return)), 3)}


def build_locomotion_dataset(name: str, steps: int, seed: int, policies_dir: str | os.PathLike,
                             sample: bool = True, progress: bool = True, rollout=rollout_policy
                             ) -> tuple[dict[str, np.ndarray], dict, dict[str, RolloutStats | dict]]:
    """The arrays, the generation params and per-part statistics of one locomotion dataset.
    ``rollout`` (``rollout_policy``'s signature) may collect a part in segments (``segments``)."""
    env, kind = parse_dataset_name(name)
    params = {"env": env, "kind": kind, "gym_id": locomotion_spec(env).gym_id, "seed": seed,
              "collector_version": LOCOMOTION_COLLECTOR_VERSION, "sampled_actions": bool(sample)}
    if kind == "medium-replay":
        replay_path = policy_folder(policies_dir, env, "medium") / f"{REPLAY_NAME}.npz"
        if not replay_path.is_file():
            raise FileNotFoundError(f"{replay_path}: no replay buffer beside the {env} medium policy; "
                                    f"`rgg data policy --env {env} --publish-only` writes it from the run folder")
        arrays, meta = load_locomotion_dataset(replay_path)
        medium = load_role_policy(policies_dir, env, "medium")
        params.update(source="SAC replay buffer up to the medium checkpoint", replay_sha256=meta["content_sha256"],
                      replay_params=meta["params"], policy=_policy_record(medium))
        params.pop("seed")
        params.pop("sampled_actions")
        return arrays, params, {"replay": replay_stats(env, arrays)}
    medium = load_role_policy(policies_dir, env, "medium")
    arrays, medium_stats = rollout(env, medium.act, steps, seed, sample, progress, f"{name}: medium")
    params.update(steps=steps, policy=_policy_record(medium))
    stats: dict = {"medium": medium_stats}
    if kind == "medium-expert":
        best = load_role_policy(policies_dir, env, "best")
        expert_seed = int(np.random.SeedSequence([seed, EXPERT_PART_STREAM]).generate_state(1)[0])
        expert_arrays, expert_stats = rollout(env, best.act, steps, expert_seed, sample, progress, f"{name}: best")
        arrays = _concat([arrays, expert_arrays])
        params.update(expert_policy=_policy_record(best), expert_part_seed=expert_seed,
                      expert_part="rollouts of the best policy reached in training (not a D4RL-level expert)")
        stats["best"] = expert_stats
    return arrays, params, stats


def generate_locomotion_dataset(name: str, steps: int, seed: int, out: str | os.PathLike,
                                policies_dir: str | os.PathLike, sample: bool = True,
                                minari_dir: str | os.PathLike | bool | None = None,
                                progress: bool = True, rollout=rollout_policy) -> LocomotionDatasetResult:
    """Build and save ``<out>/<name>.npz`` (+ .json); with ``minari_dir`` also a Minari dataset
    (``True``: ``$MINARI_DATASETS_PATH``, else ``<out>/minari``)."""
    import time

    t0 = time.perf_counter()
    env, _ = parse_dataset_name(name)
    arrays, params, stats = build_locomotion_dataset(name, steps, seed, policies_dir, sample, progress, rollout)
    parts = {k: (v.to_json() if isinstance(v, RolloutStats) else v) for k, v in stats.items()}
    params["collection"] = parts
    path = Path(save_dataset(out, name, arrays, params, schema=locomotion_schema(env)))
    result = LocomotionDatasetResult(name, path, len(arrays["observations"]), 0.0, parts)
    if minari_dir is not None and minari_dir is not False:
        from sim_bridge.data.minari_export import default_minari_root, write_minari_dataset

        root = default_minari_root(out) if minari_dir is True else Path(minari_dir)
        result.minari_id = write_minari_dataset(name, arrays, params, root)
    result.seconds = time.perf_counter() - t0
    return result
