"""Write a locomotion dataset as a Minari dataset, readable offline with ``minari.load_dataset(id)``.

Minari stores episodes (observations include the final one), so the rows are split at every fall
or time-out. The dataset is built under a hidden temporary root and renamed into place, so an
interrupted export leaves the previous dataset whole; Minari itself refuses to overwrite.
"""
from __future__ import annotations

import json
import os
import shutil
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from rgg_ros.tasks.locomotion_spec import locomotion_spec

MINARI_VERSION_SUFFIX = "-v0"
MINARI_ROOT_ENV = "MINARI_DATASETS_PATH"


def minari_id(name: str) -> str:
    return f"{name}{MINARI_VERSION_SUFFIX}"


def default_minari_root(out: str | os.PathLike) -> Path:
    """``$MINARI_DATASETS_PATH`` when set, else ``<out>/minari``."""
    root = os.environ.get(MINARI_ROOT_ENV)
    return Path(root) if root else Path(out) / "minari"


def episode_bounds(terminals: np.ndarray, timeouts: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) row ranges, end exclusive, one per episode; the last row must end one."""
    ends = np.flatnonzero(np.asarray(terminals) | np.asarray(timeouts))
    if len(ends) == 0 or ends[-1] != len(terminals) - 1:
        raise ValueError("the last row must end an episode (terminal or time-out)")
    starts = np.concatenate([[0], ends[:-1] + 1])
    return [(int(s), int(e) + 1) for s, e in zip(starts, ends)]


def episode_buffers(arrays: dict[str, np.ndarray]) -> list:
    from minari.data_collector import EpisodeBuffer

    out = []
    for i, (s, e) in enumerate(episode_bounds(arrays["terminals"], arrays["timeouts"])):
        obs = np.concatenate([arrays["observations"][s:e], arrays["next_observations"][e - 1:e]]).astype(np.float64)
        out.append(EpisodeBuffer(id=i, observations=obs, actions=arrays["actions"][s:e].astype(np.float32),
                                 rewards=arrays["rewards"][s:e].astype(np.float64).tolist(),
                                 terminations=arrays["terminals"][s:e].tolist(),
                                 truncations=arrays["timeouts"][s:e].tolist()))
    return out


@contextmanager
def _minari_root(root: Path):
    previous = os.environ.get(MINARI_ROOT_ENV)
    os.environ[MINARI_ROOT_ENV] = str(root)
    try:
        yield
    finally:
        if previous is None:
            os.environ.pop(MINARI_ROOT_ENV, None)
        else:
            os.environ[MINARI_ROOT_ENV] = previous


def write_minari_dataset(name: str, arrays: dict[str, np.ndarray], params: dict, root: str | os.PathLike) -> str:
    """Write ``<root>/<name>-v0`` (replacing an older one whole); returns the Minari dataset id."""
    import minari

    spec = locomotion_spec(params["env"])
    root = Path(root).resolve()   # Minari joins a relative datasets folder onto itself
    root.mkdir(parents=True, exist_ok=True)
    dataset_id = minari_id(name)
    staging = Path(tempfile.mkdtemp(prefix=f".{dataset_id}.", suffix=".tmp", dir=root))
    try:
        with _minari_root(staging), warnings.catch_warnings():
            # Minari's reminders about a code permalink and a contact e-mail (we have neither)
            warnings.filterwarnings("ignore", category=UserWarning, module="minari")
            minari.create_dataset_from_buffers(
                dataset_id=dataset_id, buffer=episode_buffers(arrays), env=spec.gym_id, eval_env=spec.gym_id,
                algorithm_name="SAC behaviour policy (rgg_ros, in-project)", author="rgg_ros",
                ref_min_score=spec.random_return, ref_max_score=spec.expert_return,
                description=f"{name}: D4RL-style data made in-project; generation params: "
                            f"{json.dumps(params, sort_keys=True, default=str)}")
        target = root / dataset_id
        old = None
        if target.exists():
            old = root / f".{dataset_id}.previous"
            shutil.rmtree(old, ignore_errors=True)
            os.replace(target, old)
        os.replace(staging / dataset_id, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return dataset_id


def load_minari_dataset(dataset_id: str, root: str | os.PathLike):
    """``minari.load_dataset(dataset_id)`` with ``root`` as the datasets folder."""
    import minari

    with _minari_root(Path(root).resolve()):
        return minari.load_dataset(dataset_id)
