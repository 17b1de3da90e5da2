"""Small datasets laid out as the official ones, written with minari's and h5py's own APIs under a
temporary ``$MINARI_DATASETS_PATH`` (nothing is downloaded)."""
import warnings

import numpy as np
import pytest

HOPPER_ID = "mujoco/hopper/medium-v0"
UMAZE_ID = "D4RL/pointmaze/umaze-v2"
# reference returns unlike D4RL's tables, so a test can tell which normalized a score
HOPPER_REFS = (-5.0, 2500.0)
UMAZE_REFS = (10.0, 200.0)
UMAZE_EPISODE_STEPS = 300   # D4RL/pointmaze/umaze-v2's max_episode_steps


@pytest.fixture
def minari_root(tmp_path, monkeypatch):
    root = tmp_path / "minari"
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return root


def create(dataset_id, buffers, env, refs, **kwargs):
    import minari

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=UserWarning, module="minari")   # no permalink / e-mail
        return minari.create_dataset_from_buffers(dataset_id=dataset_id, buffer=buffers, env=env, eval_env=env,
                                                  algorithm_name="test", author="test", ref_min_score=refs[0],
                                                  ref_max_score=refs[1], **kwargs)


@pytest.fixture
def hopper_arrays(tiny_hopper_data):
    from sim_bridge.data.locomotion_datasets import load_locomotion_dataset

    return load_locomotion_dataset(tiny_hopper_data / "data" / "hopper-medium.npz")[0]


@pytest.fixture
def hopper_minari(minari_root, hopper_arrays):
    """``mujoco/hopper/medium-v0`` on Hopper-v5: the tiny Hopper rows as Minari episodes."""
    from sim_bridge.data.minari_export import episode_buffers

    create(HOPPER_ID, episode_buffers(hopper_arrays), "Hopper-v5", HOPPER_REFS)
    return HOPPER_ID


@pytest.fixture(scope="session")
def umaze_episodes():
    """Two episodes on D4RL/pointmaze/umaze-v2's env (PointMaze_UMaze-v3, continuing, sparse) under a
    noisy goal-seeking PD controller (a new goal on arrival), as dict observations: (env spec, [EpisodeBuffer])."""
    import gymnasium as gym
    import gymnasium_robotics
    from minari.data_collector import EpisodeBuffer

    gym.register_envs(gymnasium_robotics)
    env = gym.make("PointMaze_UMaze-v3", continuing_task=True, reset_target=True, reward_type="sparse",
                   max_episode_steps=UMAZE_EPISODE_STEPS)
    rng = np.random.default_rng(0)
    buffers = []
    for episode in range(2):
        obs, _ = env.reset(seed=episode)
        keys = ("observation", "achieved_goal", "desired_goal")
        rows = {k: [obs[k]] for k in keys}
        actions, rewards, terms, truncs = [], [], [], []
        for _ in range(UMAZE_EPISODE_STEPS):
            o = obs["observation"]
            a = np.clip(2.0 * (obs["desired_goal"] - o[:2]) - 0.5 * o[2:] + rng.normal(0, 1.0, 2), -1, 1)
            obs, r, term, trunc, _ = env.step(a.astype(np.float32))
            for k in keys:
                rows[k].append(obs[k])
            actions.append(a)
            rewards.append(r)
            terms.append(term)
            truncs.append(trunc)
            if term or trunc:
                break
        buffers.append(EpisodeBuffer(id=episode, observations={k: np.array(v) for k, v in rows.items()},
                                     actions=np.array(actions, np.float32), rewards=rewards,
                                     terminations=terms, truncations=truncs))
    spec = env.spec
    env.close()
    return spec, buffers


@pytest.fixture
def umaze_minari(minari_root, umaze_episodes):
    spec, buffers = umaze_episodes
    create(UMAZE_ID, buffers, spec, UMAZE_REFS)
    return UMAZE_ID


def write_hdf5(path, arrays: dict):
    import h5py

    with h5py.File(path, "w") as f:
        for key, a in arrays.items():
            f.create_dataset(key, data=a)
    return path


@pytest.fixture
def hopper_hdf5(tmp_path, hopper_arrays):
    """``hopper-medium-v2.hdf5`` in D4RL's layout (with an extra infos/qpos, as D4RL's has)."""
    extra = {"infos/qpos": np.zeros((len(hopper_arrays["observations"]), 6), np.float32)}
    return write_hdf5(tmp_path / "hopper-medium-v2.hdf5", {**hopper_arrays, **extra})
