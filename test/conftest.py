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
    from sim_bridge.envs.geometry import MazeGeometry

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
    from rgg_ros.planner import Planner

    folder = tmp_path_factory.mktemp("gapped") / "tiny-umaze"
    shutil.copytree(tiny_bundle, folder)
    planner = Planner.from_bundle(folder)
    torch.manual_seed(0)
    save_gap_bundle(default_gap_bundle(str(folder)), GapPredictor(planner.diffusion.model), planner.bundle_id,
                    {"command": "test fixture"})
    return folder
