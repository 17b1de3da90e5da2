"""The Trainer's device: CPU by default (the same weights as before devices), the device of an
enclosing ``using_device`` block, CPU checkpoints, and a checkpoint of another device resumed."""
import warnings

import pytest
import torch

from rgg_ros.device import using_device
from rgg_ros.training.checkpoint import load_checkpoint, save_checkpoint
from rgg_ros.training.trainer import MAX_CHECKPOINT_FILE_BYTES, Trainer


def _same_weights(a: Trainer, b: Trainer) -> None:
    for x, y in zip(a.model.state_dict().values(), b.model.state_dict().values()):
        torch.testing.assert_close(x, y, rtol=0, atol=0)
    for x, y in zip(a.ema.state_dict().values(), b.ema.state_dict().values()):
        torch.testing.assert_close(x, y, rtol=0, atol=0)


def test_device_cpu_trains_the_same_weights_as_the_default(tiny_trainer, tmp_path):
    default = tiny_trainer(tmp_path / "default", steps=12)
    default.train(progress=False)
    on_cpu = tiny_trainer(tmp_path / "cpu", steps=12, device="cpu")
    on_cpu.train(progress=False)
    assert default.device == on_cpu.device == torch.device("cpu")
    assert on_cpu.gen.device == torch.device("cpu")
    _same_weights(default, on_cpu)


def test_the_device_of_an_enclosing_block_is_the_trainers(tiny_trainer, tmp_path):
    with using_device("cpu"):
        t = tiny_trainer(tmp_path)
    assert t.device == torch.device("cpu")
    with using_device("cpu"):
        assert tiny_trainer(tmp_path, device="cpu").device == torch.device("cpu")


def test_an_unavailable_device_is_refused_by_name(tiny_trainer, tmp_path, monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ValueError, match="--device cuda: torch reports no CUDA device"):
        tiny_trainer(tmp_path, device="cuda")


def test_checkpoints_hold_cpu_tensors_and_name_the_generators_device(tiny_trainer, tmp_path):
    t = tiny_trainer(tmp_path, steps=7)
    t.train(progress=False)
    tensors, meta = load_checkpoint(t.checkpoint_path)
    assert {v.device.type for v in tensors.values()} == {"cpu"}
    assert meta["torch_rng_device"] == "cpu"


def test_a_checkpoint_of_another_device_resumes_with_a_reseeded_noise_stream(tiny_trainer, tmp_path):
    first = tiny_trainer(tmp_path, steps=30)
    first.train(stop_at=13, progress=False)
    tensors, meta = load_checkpoint(first.checkpoint_path)
    # what a CUDA run writes: its generator's state (seed and offset, 16 bytes) and the device's name
    tensors["torch_rng"] = torch.Generator().manual_seed(1).get_state()[:16].clone()
    meta["torch_rng_device"] = "cuda"
    save_checkpoint(first.checkpoint_path, tensors, meta, max_file_bytes=MAX_CHECKPOINT_FILE_BYTES)

    second = tiny_trainer(tmp_path, steps=30)
    with pytest.warns(UserWarning, match="written on cuda, this run trains on cpu: weights, EMA, optimizer"):
        second.load()
    assert second.step == 13 and second.rng.bit_generator.state == meta["numpy_rng"]   # batch order exact
    for k, v in second.model.state_dict().items():
        torch.testing.assert_close(v, tensors[f"model.{k}"], rtol=0, atol=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")    # its own checkpoints are CPU ones again: no warning on the next resume
        result = second.train(progress=False)
    assert result.finished and load_checkpoint(second.checkpoint_path)[1]["torch_rng_device"] == "cpu"

    # the reseed is a function of (seed, rank, step): a second resume of the same file repeats it
    again = tiny_trainer(tmp_path / "again", steps=30)
    (tmp_path / "again").mkdir()
    save_checkpoint(again.checkpoint_path, tensors, meta, max_file_bytes=MAX_CHECKPOINT_FILE_BYTES)
    with pytest.warns(UserWarning):
        again.train(resume=True, progress=False)
    _same_weights(second, again)


def test_a_checkpoint_from_before_devices_resumes_exactly(tiny_trainer, tmp_path):
    whole = tiny_trainer(tmp_path / "whole")
    whole.train(progress=False)
    first = tiny_trainer(tmp_path / "split")
    first.train(stop_at=13, progress=False)
    tensors, meta = load_checkpoint(first.checkpoint_path)
    del meta["torch_rng_device"]            # written before the key existed: a CPU generator's state
    save_checkpoint(first.checkpoint_path, tensors, meta, max_file_bytes=MAX_CHECKPOINT_FILE_BYTES)
    second = tiny_trainer(tmp_path / "split")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        second.train(resume=True, progress=False)
    _same_weights(whole, second)
