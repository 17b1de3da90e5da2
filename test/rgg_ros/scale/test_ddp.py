"""DistributedDataParallel training: 2 processes at half the batch each follow 1 process at the
full batch; a 2-process run resumes exactly; rank 0 alone writes the checkpoint and the bundle."""
import json

import numpy as np
import pytest
import torch

from rgg_ros.scale.ddp import run_ranks
from rgg_ros.training.checkpoint import load_checkpoint
from rgg_ros.training.train_diffuser import train_diffuser
from rgg_ros.training.trainer import TrainConfig

STEPS = 200   # 2 logged losses (one per 100 steps)


@pytest.fixture(scope="module")
def maze_data(tmp_path_factory):
    from rgg_ros.cli.main import main

    out = tmp_path_factory.mktemp("ddp-data")
    assert main(["data", "maze2d-umaze", "--steps", "3000", "--out", str(out), "--no-progress"]) == 0
    return out / "maze2d-umaze.npz"


def train(nproc, data, cfg, run_dir, steps=STEPS, **kw):
    kwargs = dict(data_path=data, model_cfg=cfg, train_cfg=TrainConfig(steps=steps, batch_size=16, checkpoint_every=100,
                                                                          ema_start=0, seed=0),
                  run_dir=run_dir, bundle_out=run_dir / "bundle", progress=False) | kw
    return run_ranks(train_diffuser, nproc, kwargs, threads=1)


def test_two_processes_at_half_batch_follow_one_at_the_full_batch_and_resume(maze_data, make_tiny_config,
                                                                              tmp_path):
    one, _ = train(1, maze_data, make_tiny_config(), tmp_path / "one")
    two, bundle = train(2, maze_data, make_tiny_config(), tmp_path / "two")
    assert len(one.losses) == len(two.losses) == 2 and two.finished and bundle is not None
    a, b = np.array(one.losses), np.array(two.losses)
    assert np.all(np.abs(a - b) / a < 0.10), (a, b)          # the same curve within 10% (measured: 3%)
    assert b[-1] < b[0] and a[-1] < a[0]
    _, meta = load_checkpoint(tmp_path / "two" / "checkpoint.safetensors")
    assert meta["world_size"] == 2 and len(meta["rank_numpy_rng"]) == 2
    assert json.loads((bundle / "config.json").read_text())["kind"] == "diffuser"
    # stopped at step 100 and resumed on 2 processes: the same weights as the uninterrupted run
    half, _ = train(2, maze_data, make_tiny_config(), tmp_path / "split", stop_at=100)
    assert half.step == 100
    whole, _ = train(2, maze_data, make_tiny_config(), tmp_path / "split", resume=True)
    assert whole.losses == two.losses
    t_split, _ = load_checkpoint(tmp_path / "split" / "checkpoint.safetensors")
    t_two, _ = load_checkpoint(tmp_path / "two" / "checkpoint.safetensors")
    for k in t_two:
        if k.startswith(("model.", "ema.")):
            torch.testing.assert_close(t_split[k], t_two[k], rtol=0, atol=0)
    # a 2-process checkpoint does not resume on 1 process
    with pytest.raises(ValueError, match="--nproc 2"):
        train(1, maze_data, make_tiny_config(), tmp_path / "split", steps=300, resume=True)
