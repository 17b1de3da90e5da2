"""Block-stacking demonstrations: scripted four-block towers, collected in resumable chunks.

Demonstration j of a run with ``seed`` draws its block placement, tower order and script noise
from ``(seed, j)`` alone, and chunk i holds demonstrations ``i * per_chunk ...``: the same command
always gives the same bytes, chunk by chunk, however often it was interrupted. Chunks are written
atomically under ``<out>/<name>.chunks/``; a re-run skips every finished chunk and then writes the
assembled ``<name>.npz`` with its sidecar (``sim_bridge.data.dataset_io``).

Each demonstration is one episode of ``3 x move_steps`` control steps (a timeout closes it): the
tower order is the episode's goal (``infos/goal_order``, bottom first), so one dataset serves the
unconditional task (any tower) and the conditional one (a given order).
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sim_bridge.controllers.stacking_script import HOME, ScriptConfig, StackingScript, run_tower
from sim_bridge.data.dataset_io import save_dataset
from rgg_ros.tasks.stacking_spec import N_BLOCKS, N_JOINTS, STATE_DIM, StackingConfig
from sim_bridge.envs.kuka_stacking import KukaStackingEnv

COLLECTOR_VERSION = 2   # 2: a fresh simulator per chunk (1 shared one across chunks: not reproducible per chunk)
DATASET_NAME = "kuka-stacking"
ACTION_DIM = N_JOINTS + N_BLOCKS   # joint position targets, then attach values
SCHEMA = {
    "observations": ("float32", (STATE_DIM,)),
    "actions": ("float32", (ACTION_DIM,)),
    "rewards": ("float32", ()),
    "terminals": ("bool", ()),
    "timeouts": ("bool", ()),
    "infos/goal_order": ("float32", (N_BLOCKS,)),
}


@dataclass(frozen=True)
class DemoRun:
    """What a stacking dataset is made from."""

    demos: int
    seed: int = 0
    per_chunk: int = 50

    def chunks(self) -> int:
        return -(-self.demos // self.per_chunk)

    def demos_in(self, index: int) -> int:
        return min(self.per_chunk, self.demos - index * self.per_chunk)


def demo_seed(seed: int, index: int) -> int:
    """The simulator seed of demonstration ``index`` of a run with ``seed``."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def record_demo(env: KukaStackingEnv, script: StackingScript, seed: int) -> dict[str, np.ndarray]:
    """One tower, built by the script in ``env``: the episode's arrays."""
    env.reset(seed, HOME)
    rng = np.random.default_rng(seed)
    order = env.goal_order.copy()
    obs, act, rew = [], [], []

    def record(state, joints, attach):
        obs.append(state)
        act.append(np.concatenate([joints, attach]))

    run_tower(env, script, order, rng, record)
    # rewards: the tower height reached after each step (the state after the last action is not kept)
    rew = [0.0] * len(obs)
    rew[-1] = float(env.reward())
    n = len(obs)
    timeouts = np.zeros(n, bool)
    timeouts[-1] = True
    return {"observations": np.asarray(obs, np.float32), "actions": np.asarray(act, np.float32),
            "rewards": np.asarray(rew, np.float32), "terminals": np.zeros(n, bool), "timeouts": timeouts,
            "infos/goal_order": np.repeat(order[None].astype(np.float32), n, 0)}


def collect_chunk(run: DemoRun, index: int) -> dict[str, np.ndarray]:
    """Chunk ``index`` of ``run``: its demonstrations concatenated. Each chunk gets a fresh simulator:
    PyBullet carries solver state from one episode to the next, so a simulator shared with earlier
    chunks would make a chunk depend on which chunks the same process ran before it."""
    env, script = KukaStackingEnv(StackingConfig()), StackingScript(ScriptConfig())
    try:
        first = index * run.per_chunk
        parts = [record_demo(env, script, demo_seed(run.seed, j))
                 for j in range(first, min(first + run.per_chunk, run.demos))]
    finally:
        env.close()
        script.kin.close()
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def chunk_file(folder: Path, index: int) -> Path:
    return folder / f"chunk-{index:05d}.npz"


def write_chunk(folder: Path, index: int, arrays: dict[str, np.ndarray]) -> Path:
    """Atomically write one chunk (temporary file, then rename)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = chunk_file(folder, index)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def chunk_demos(folder: Path, index: int) -> int:
    """Demonstrations held by a finished chunk (0 when there is none or it cannot be read)."""
    path = chunk_file(folder, index)
    if not path.is_file():
        return 0
    try:
        return int(read_chunk(path)["timeouts"].sum())
    except (OSError, ValueError, KeyError):
        return 0


def read_chunk(path: Path) -> dict[str, np.ndarray]:
    with np.load(path, allow_pickle=False) as f:
        return {k: f[k] for k in f.files}


def generate_stacking_dataset(demos: int, seed: int, out: str | os.PathLike, per_chunk: int = 50,
                              progress: bool = True, name: str = DATASET_NAME,
                              map_chunks=None) -> tuple[Path, dict]:
    """Collect (or resume) ``demos`` demonstrations and write ``<out>/<name>.npz``; (path, summary).

    ``map_chunks(run, indices, on_chunk)``, where given, computes the missing chunks elsewhere (Ray
    workers) and calls ``on_chunk(index, arrays)`` for each as it arrives; only this process writes."""
    if demos < 1:
        raise ValueError(f"demos must be >= 1, got {demos}")
    if per_chunk < 1:
        raise ValueError(f"per_chunk must be >= 1, got {per_chunk}")
    run = DemoRun(demos, seed, per_chunk)
    folder = Path(out) / f"{name}.chunks"
    folder.mkdir(parents=True, exist_ok=True)
    run_file = folder / "run.json"
    want = {"collector_version": COLLECTOR_VERSION, "seed": seed, "per_chunk": per_chunk}
    if run_file.is_file() and json.loads(run_file.read_text()) != want:
        raise ValueError(f"{folder} holds chunks of another run ({run_file.read_text().strip()}); "
                         f"move it away or use the same --seed and chunk size")
    run_file.write_text(json.dumps(want))
    t0 = time.perf_counter()
    todo = [i for i in range(run.chunks()) if chunk_demos(folder, i) < run.demos_in(i)]
    if map_chunks is not None:
        map_chunks(run, todo, lambda i, arrays: write_chunk(folder, i, arrays))
    else:
        for i in tqdm(todo, desc=f"collect {name}", unit="chunk", disable=not progress):
            write_chunk(folder, i, collect_chunk(run, i))
    seconds = time.perf_counter() - t0
    # a chunk finished by a larger earlier run holds more demonstrations than this run takes
    per_demo = ScriptConfig().move_steps * (N_BLOCKS - 1)
    parts = [read_chunk(chunk_file(folder, i)) for i in range(run.chunks())]
    arrays = {k: np.concatenate([p[k][: run.demos_in(i) * per_demo] for i, p in enumerate(parts)]) for k in SCHEMA}
    final = arrays["rewards"][arrays["timeouts"]]
    summary = {"demos": demos, "steps": int(len(arrays["observations"])), "seconds_collecting": round(seconds, 1),
               "full_towers": int((final >= N_BLOCKS - 1).sum()), "mean_final_height": float(final.mean())}
    params = {"env": name, "collector_version": COLLECTOR_VERSION, "seed": seed, "demos": demos,
              "per_chunk": per_chunk, "script": asdict(ScriptConfig()), "task": asdict(StackingConfig()),
              "collection": summary}
    return Path(save_dataset(out, name, arrays, params, schema=SCHEMA)), summary
