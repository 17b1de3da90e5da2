import json
from argparse import Namespace

import numpy as np
import pytest
import torch

from rgg_ros.cli.train_cmd import model_config_from_args
from rgg_ros.diffusion.unet import UNetConfig
from rgg_ros.guidance.value_bundle import load_value_function
from rgg_ros.planner_factory import load_diffusion_bundle
from rgg_ros.training.train_diffuser import train_diffuser
from rgg_ros.training.train_value import train_value
from rgg_ros.training.trainer import TrainConfig


def args(**kw):
    base = dict(env="hopper-medium", horizon=None, stride=None, n_timesteps=None, dim=None, dim_mults=None,
                batch_size=None)
    return Namespace(**(base | kw))


def test_locomotion_models_default_to_diffusers_settings_and_flags_override_them():
    cfg, batch = model_config_from_args(args())
    assert (cfg.horizon, cfg.stride, cfg.action_dim, cfg.observation_dim) == (32, 1, 3, 11)
    assert cfg.unet.dim_mults == (1, 2, 4, 8) and cfg.diffusion.n_timesteps == 20 and batch == 32
    assert cfg.diffusion.action_weight == 10.0 and not cfg.diffusion.predict_epsilon and not cfg.diffusion.clip_denoised
    cheetah, _ = model_config_from_args(args(env="halfcheetah-medium", dim=16))
    assert (cheetah.horizon, cheetah.unet.dim_mults, cheetah.unet.dim) == (4, (1, 4, 8), 16)
    maze, maze_batch = model_config_from_args(args(env="maze2d-umaze"))
    assert (maze.horizon, maze.stride, maze.action_dim, maze.unet.dim_mults, maze_batch) == (128, 4, 0, (1, 2, 4), 64)


def test_a_diffuser_and_its_value_function_train_on_transition_windows(tiny_hopper_data, tmp_path):
    data = tiny_hopper_data / "data" / "hopper-medium.npz"
    cfg, _ = model_config_from_args(args(horizon=8, dim=8, dim_mults="1,2", n_timesteps=8))
    result, bundle = train_diffuser(data, cfg, TrainConfig(steps=3, batch_size=4, checkpoint_every=3),
                                    tmp_path / "run", tmp_path / "hop", progress=False)
    assert result.finished and bundle is not None
    saved = json.loads((bundle / "config.json").read_text())["model"]
    assert saved["normalizer"]["kind"] == "gaussian" and len(saved["normalizer"]["mean"]) == 14
    base = load_diffusion_bundle(bundle)
    vresult, vbundle, metrics = train_value(base, data, TrainConfig(steps=4, batch_size=4, checkpoint_every=2),
                                            tmp_path / "vrun", tmp_path / "hop-value", progress=False)
    assert vresult.finished and {"holdout_rmse", "holdout_correlation"} <= set(metrics)
    value, _ = load_value_function(vbundle, base)
    c = value.value_cfg
    assert (c.discount, c.termination_penalty) == (0.997, -100.0) and c.target_std > 0
    assert value.unet_cfg == UNetConfig(dim=8, dim_mults=(1, 2))
    out = value(torch.zeros(1, 8, 14), torch.zeros(1, dtype=torch.long))
    assert np.isfinite(out.item())
    with pytest.raises(ValueError, match="plans every step"):
        bad, _ = model_config_from_args(args(horizon=8, stride=2, dim=8, dim_mults="1,2"))
        train_diffuser(data, bad, TrainConfig(steps=1, batch_size=2), tmp_path / "bad", None, progress=False)


def test_a_run_refuses_to_resume_on_a_regenerated_dataset(tiny_hopper_data, tmp_path):
    import shutil

    from sim_bridge.data.dataset_io import save_dataset
    from sim_bridge.data.locomotion_datasets import load_locomotion_dataset, locomotion_schema

    data = tmp_path / "data" / "hopper-medium.npz"
    data.parent.mkdir()
    shutil.copy(tiny_hopper_data / "data" / "hopper-medium.npz", data)
    shutil.copy(tiny_hopper_data / "data" / "hopper-medium.json", data.with_suffix(".json"))
    cfg, _ = model_config_from_args(args(horizon=8, dim=8, dim_mults="1,2", n_timesteps=8))
    train = TrainConfig(steps=4, batch_size=2, checkpoint_every=1)
    train_diffuser(data, cfg, train, tmp_path / "run", None, stop_at=2, progress=False)
    arrays, _ = load_locomotion_dataset(data)
    arrays["rewards"] = arrays["rewards"] + 1.0          # the same name, other data
    save_dataset(data.parent, "hopper-medium", arrays, {"env": "hopper", "kind": "medium"},
                 schema=locomotion_schema("hopper"))
    cfg, _ = model_config_from_args(args(horizon=8, dim=8, dim_mults="1,2", n_timesteps=8))
    with pytest.raises(ValueError, match="the dataset changed"):
        train_diffuser(data, cfg, train, tmp_path / "run", None, resume=True, progress=False)
    # carried to another machine: resumed on purpose, and the run says what it replaced
    pinned = json.loads((tmp_path / "run" / "data.json").read_text())["content_sha256"]
    cfg, _ = model_config_from_args(args(horizon=8, dim=8, dim_mults="1,2", n_timesteps=8))
    result, bundle = train_diffuser(data, cfg, train, tmp_path / "run", tmp_path / "b", resume=True, progress=False,
                                    repin_data=True)
    assert result.finished and result.step == 4
    recorded = json.loads((bundle / "config.json").read_text())["training"]["data"]
    assert recorded["content_sha256"] != pinned and recorded["replaced"][0]["content_sha256"] == pinned


def test_init_from_continues_a_bundle_with_its_normalizer_and_step_count(tiny_hopper_data, tmp_path):
    data = tiny_hopper_data / "data" / "hopper-medium.npz"
    cfg, _ = model_config_from_args(args(horizon=8, dim=8, dim_mults="1,2", n_timesteps=8))
    _, first = train_diffuser(data, cfg, TrainConfig(steps=3, batch_size=4, checkpoint_every=3),
                              tmp_path / "run", tmp_path / "hop", progress=False)
    cfg2, _ = model_config_from_args(args(init_from=str(first)))      # the flags default to the bundle's
    assert (cfg2.horizon, cfg2.unet.dim, cfg2.unet.dim_mults, cfg2.diffusion.n_timesteps) == (8, 8, (1, 2), 8)
    result, longer = train_diffuser(data, cfg2, TrainConfig(steps=5, batch_size=4, checkpoint_every=5),
                                    tmp_path / "run2", tmp_path / "hop2", progress=False, init_from=first)
    assert result.finished and result.step == 5
    saved = json.loads((longer / "config.json").read_text())
    assert saved["model"]["normalizer"] == json.loads((first / "config.json").read_text())["model"]["normalizer"]
    assert saved["training"]["steps"] == 5 and saved["training"]["init_from"]["steps"] == 3
    with pytest.raises(ValueError, match="dim"):
        other, _ = model_config_from_args(args(horizon=8, dim=16, dim_mults="1,2", n_timesteps=8))
        train_diffuser(data, other, TrainConfig(steps=5, batch_size=4), tmp_path / "run3", None,
                       progress=False, init_from=first)
