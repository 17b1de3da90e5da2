"""Shared fixtures. Everything here is small: the suite must stay fast on 2 cores."""
import os
import shutil

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402
import torch  # noqa: E402


@pytest.fixture(autouse=True)
def one_torch_thread():
    # Test models are tiny: a second thread only adds contention (measured 30x slower on the
    # 2-core box while a trainer ran). Restore afterwards.
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def tiny_diffuser_config(env: str = "maze2d-umaze", horizon: int = 32, stride: int = 4):
    """A Diffuser config small enough to build, train a few steps and sample in milliseconds."""
    from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
    from rgg_ros.diffusion.normalizers import LimitsNormalizer
    from rgg_ros.diffusion.unet import UNetConfig
    from rgg_ros.model_config import DiffuserConfig
    from rgg_ros.tasks.maze_geometry import MazeGeometry

    xmin, xmax, ymin, ymax = MazeGeometry(env).bounds
    norm = LimitsNormalizer(mins=[xmin + 1, ymin + 1, -5, -5], maxs=[xmax - 1, ymax - 1, 5, 5])
    return DiffuserConfig(env=env, horizon=horizon, stride=stride,
                          unet=UNetConfig(dim=8, dim_mults=(1, 2)),
                          diffusion=DiffusionConfig(n_timesteps=8), normalizer=norm.to_dict())


@pytest.fixture(scope="session")
def tiny_bundle(tmp_path_factory):
    """A random-weight Diffuser bundle for U-Maze, written with the real bundle code."""
    from rgg_ros.bundle import save_bundle
    from rgg_ros.diffuser_model import build_diffusion

    cfg = tiny_diffuser_config()
    torch.manual_seed(0)
    model = build_diffusion(cfg)
    return save_bundle(tmp_path_factory.mktemp("bundles") / "tiny-umaze", "diffuser", cfg.to_dict(),
                       model.state_dict(), training={"command": "test fixture"})


@pytest.fixture(scope="session")
def make_tiny_config():
    return tiny_diffuser_config


@pytest.fixture(scope="session")
def tiny_bundle_with_gap(tiny_bundle, tmp_path_factory):
    """The tiny Diffuser bundle with a random-weight gap predictor beside it (RGG, RGG+ available)."""
    from rgg_ros.guidance.gap_bundle import default_gap_bundle, save_gap_bundle
    from rgg_ros.guidance.gap_predictor import GapPredictor
    from rgg_ros.planner_factory import load_planner

    folder = tmp_path_factory.mktemp("gapped") / "tiny-umaze"
    shutil.copytree(tiny_bundle, folder)
    planner = load_planner(folder)
    torch.manual_seed(0)
    save_gap_bundle(default_gap_bundle(str(folder)), GapPredictor(planner.diffusion.model), planner.bundle_id,
                    {"command": "test fixture"})
    return folder


# ---------------------------------------------------------------------- locomotion (Hopper)
TINY_HOPPER_HORIZON = 8


@pytest.fixture(scope="session")
def tiny_hopper_data(tmp_path_factory):
    """A few hundred rows of Hopper under random actions, saved as ``data/hopper-medium.npz`` in
    a folder of its own (the locomotion domain reads its default dataset from ``data/``)."""
    import numpy as np

    from sim_bridge.data.dataset_io import save_dataset
    from sim_bridge.data.locomotion_datasets import locomotion_schema
    from sim_bridge.envs.locomotion import LocomotionEnv

    env, rng = LocomotionEnv("hopper"), np.random.default_rng(0)
    rows = {k: [] for k in ("observations", "actions", "rewards", "terminals", "timeouts", "next_observations")}
    episode = 0
    while len(rows["rewards"]) < 400:
        obs = env.reset(episode)
        for t in range(60):
            a = rng.uniform(-0.3, 0.3, 3)   # gentle: episodes last tens of steps
            step = env.step(a)
            last = t == 59 and not step.terminated
            for k, v in (("observations", obs), ("actions", a), ("rewards", step.reward),
                         ("terminals", step.terminated), ("timeouts", last), ("next_observations", step.observation)):
                rows[k].append(v)
            obs = step.observation
            if step.terminated or last:
                break
        episode += 1
    env.close()
    schema = locomotion_schema("hopper")
    arrays = {k: np.asarray(v, dtype=schema[k][0]) for k, v in rows.items()}
    root = tmp_path_factory.mktemp("hopper-data")
    save_dataset(root / "data", "hopper-medium", arrays, {"env": "hopper", "kind": "medium"}, schema=schema)
    return root


@pytest.fixture(scope="session")
def tiny_hopper_bundle(tiny_hopper_data, tmp_path_factory):
    """A random-weight Hopper Diffuser bundle (actions + observations, horizon 8) with a
    random-weight value function beside it (``<bundle>-value``)."""
    from rgg_ros.bundle import save_bundle
    from rgg_ros.data.transition_windows import TransitionWindows
    from rgg_ros.diffuser_model import build_diffusion
    from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
    from rgg_ros.diffusion.normalizers import GaussianNormalizer
    from rgg_ros.diffusion.unet import UNetConfig
    from rgg_ros.guidance.value_bundle import default_value_bundle, plan_space_hash, save_value_bundle
    from rgg_ros.guidance.value_function import ValueConfig, ValueFunction
    from rgg_ros.model_config import DiffuserConfig
    from sim_bridge.data.locomotion_datasets import load_locomotion_dataset

    arrays, _ = load_locomotion_dataset(tiny_hopper_data / "data" / "hopper-medium.npz")
    windows = TransitionWindows(arrays, TINY_HOPPER_HORIZON)
    cfg = DiffuserConfig(env="hopper-medium", horizon=TINY_HOPPER_HORIZON, stride=1, observation_dim=11, action_dim=3,
                         unet=UNetConfig(dim=8, dim_mults=(1, 2)),
                         diffusion=DiffusionConfig(n_timesteps=8, clip_denoised=False),
                         normalizer=GaussianNormalizer.fit(windows.transitions).to_dict())
    torch.manual_seed(0)
    folder = save_bundle(tmp_path_factory.mktemp("hopper-bundles") / "tiny-hopper", "diffuser", cfg.to_dict(),
                         build_diffusion(cfg).state_dict(), training={"command": "test fixture"})
    value = ValueFunction(cfg.transition_dim, cfg.knots, cfg.unet, ValueConfig(target_mean=100.0, target_std=50.0))
    save_value_bundle(default_value_bundle(str(folder)), value, plan_space_hash(cfg), {"command": "test fixture"})
    return folder


@pytest.fixture
def in_hopper_data_dir(tiny_hopper_data, monkeypatch):
    """Run in the folder whose data/hopper-medium.npz is the tiny dataset."""
    monkeypatch.chdir(tiny_hopper_data)
    return tiny_hopper_data


# ---------------------------------------------------------------------- Ray (scale-out tests)
@pytest.fixture(scope="session")
def ray_local():
    """One local Ray of 2 CPUs for every scale-out test (starting one takes seconds); shut down at
    the end of the session. Commands given --workers 2 join it instead of starting their own."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="ERROR",
             runtime_env={"env_vars": {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}})
    yield ray
    ray.shutdown()


# ---------------------------------------------------------------------- Kuka block stacking
@pytest.fixture(scope="session")
def tiny_stacking_data(tmp_path_factory):
    """Two scripted demonstrations (``kuka-stacking.npz``, about a second to collect)."""
    from sim_bridge.data.stacking_datasets import generate_stacking_dataset

    path, _ = generate_stacking_dataset(demos=2, seed=0, out=tmp_path_factory.mktemp("stacking-data"), per_chunk=2,
                                        progress=False)
    return path


@pytest.fixture(scope="session")
def tiny_stacking_bundle(tiny_stacking_data, tmp_path_factory):
    """A random-weight kuka-stacking Diffuser bundle (32 knots at stride 4, as the domain plans),
    its normalizer the tiny dataset's limits widened to the whole task."""
    return _tiny_stacking_bundle("kuka-stacking", tiny_stacking_data, tmp_path_factory)


@pytest.fixture(scope="session")
def tiny_conditional_stacking_bundle(tiny_stacking_data, tmp_path_factory):
    """As ``tiny_stacking_bundle``, for kuka-stacking-conditional."""
    return _tiny_stacking_bundle("kuka-stacking-conditional", tiny_stacking_data, tmp_path_factory)


def _tiny_stacking_bundle(env, data, tmp_path_factory):
    from rgg_ros.bundle import save_bundle
    from rgg_ros.diffuser_model import build_diffusion
    from rgg_ros.diffusion.gaussian_diffusion import DiffusionConfig
    from rgg_ros.diffusion.unet import UNetConfig
    from rgg_ros.domains import domain_for
    import numpy as np

    from rgg_ros.diffusion.normalizers import LimitsNormalizer
    from rgg_ros.model_config import DiffuserConfig

    domain = domain_for(env)
    arrays, _ = domain.read_dataset(data)
    fitted = domain.fit_normalizer(None, arrays).to_dict()
    # widened to the whole task (two demonstrations do not cover other episodes' blocks): joints
    # within their limits, blocks anywhere on the table, any orientation, either flag
    block = ([-1.0, -1.0, 0.0, -1.0, -1.0, -1.0, -1.0, 0.0], [1.0, 1.0, 0.6, 1.0, 1.0, 1.0, 1.0, 1.0])
    mins, maxs = [-3.05] * 7 + block[0] * 4, [3.05] * 7 + block[1] * 4
    normalizer = LimitsNormalizer(np.minimum(mins, fitted["mins"]), np.maximum(maxs, fitted["maxs"]))
    cfg = DiffuserConfig(env=env, horizon=128, stride=4, observation_dim=39, action_dim=0,
                         unet=UNetConfig(dim=8, dim_mults=(1, 2)), diffusion=DiffusionConfig(n_timesteps=8),
                         normalizer=normalizer.to_dict())
    torch.manual_seed(0)
    return save_bundle(tmp_path_factory.mktemp("stacking-bundles") / f"tiny-{env}", "diffuser", cfg.to_dict(),
                       build_diffusion(cfg).state_dict(), training={"command": "test fixture"})


# ---------------------------------------------------------------------- ROS topics (node tests)
# A subscription's depth where a test reads as an outside node with default QoS would
# (``create_subscription(type, topic, 10)``).
DEFAULT_QOS_DEPTH = 10


class Inbox:
    """Messages of one topic as they arrive; ``wait(predicate)`` blocks until they satisfy it,
    ``stamped(stamp_ns)`` picks those of one stamp."""

    def __init__(self, node, msg_type, topic, qos=DEFAULT_QOS_DEPTH):
        import threading

        self.messages = []
        self._cond = threading.Condition()
        node.create_subscription(msg_type, topic, self._on, qos)

    def _on(self, msg):
        with self._cond:
            self.messages.append(msg)
            self._cond.notify_all()

    def wait(self, predicate=lambda msgs: bool(msgs), timeout_s=30.0):
        with self._cond:
            assert self._cond.wait_for(lambda: predicate(self.messages), timeout_s), "timed out waiting for messages"
            return list(self.messages)

    def stamped(self, stamp_ns, stamp_of=None):
        """The messages whose stamp (``stamp_of(msg)``, by default its header's) is ``stamp_ns``."""
        from rgg_ros.interface.messages import stamp_to_ns

        stamp_of = stamp_of or (lambda m: stamp_to_ns(m.header.stamp))
        with self._cond:
            return [m for m in self.messages if stamp_of(m) == stamp_ns]


@pytest.fixture
def topic_inbox():
    """``topic_inbox(node, msg_type, topic, qos=10)``: an Inbox subscribed on ``node``."""
    return Inbox


# ---------------------------------------------------------------------- the inverted pendulum (a family added by docs/new-task.md)
PENDULUM_ID = "mujoco/invertedpendulum/medium-v0"
TINY_PENDULUM = ["--dim", "8", "--dim-mults", "1,2", "--horizon", "8", "--n-timesteps", "8", "--steps", "20",
                 "--batch-size", "8", "--checkpoint-every", "20", "--threads", "1", "--no-progress"]


@pytest.fixture(scope="session")
def pendulum_trained(tmp_path_factory):
    """``mujoco/invertedpendulum/medium-v0`` written with minari's API under a temporary datasets
    folder (a few episodes of the scripted controller), and a Diffuser trained on it for a few steps
    by ``rgg train diffuser --dataset minari:...`` run in a folder of its own (its conversion lands
    in that folder's data/imported). Returns (work folder, minari root, bundle)."""
    from rgg_ros.cli.main import main
    from sim_bridge.data.pendulum_minari import write_pendulum_minari

    work = tmp_path_factory.mktemp("pendulum")
    root = work / "minari"
    write_pendulum_minari("medium", 2000, 0, root)
    bundle = work / "bundles" / "invertedpendulum-medium"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        mp.chdir(work)
        assert main(["train", "diffuser", "--dataset", f"minari:{PENDULUM_ID}", "--bundle-out", str(bundle),
                     "--run-dir", str(work / "run"), *TINY_PENDULUM]) == 0
    return work, root, bundle


@pytest.fixture
def in_pendulum_work(pendulum_trained, monkeypatch):
    """In the pendulum's work folder with its Minari datasets folder set."""
    work, root, _ = pendulum_trained
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    monkeypatch.chdir(work)
    return work
