import torch


def test_resume_gives_the_same_weights_as_an_uninterrupted_run(tiny_trainer, tmp_path):
    whole = tiny_trainer(tmp_path / "whole")
    whole.train(progress=False)
    first = tiny_trainer(tmp_path / "split")
    first.train(stop_at=13, progress=False)         # "killed" after step 13 (checkpointed there)
    assert first.step == 13
    second = tiny_trainer(tmp_path / "split")            # a fresh process resumes from the file
    result = second.train(resume=True, progress=False)
    assert result.finished and second.step == 30
    for a, b in zip(whole.model.state_dict().values(), second.model.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    for a, b in zip(whole.ema.state_dict().values(), second.ema.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert not list((tmp_path / "split").glob("*.tmp"))


def test_the_time_budget_counts_this_call_only(tiny_trainer, tmp_path):
    """A run continued from a bundle trained for an hour still gets the minutes it is given."""
    t = tiny_trainer(tmp_path, steps=12)
    t.start_from(t.model.state_dict(), step=2, seconds=3600.0, losses=[])
    result = t.train(resume=True, time_budget_s=600.0, progress=False)
    assert result.finished and t.step == 12 and t.seconds > 3600.0


def test_resume_with_other_settings_is_refused(tiny_trainer, tmp_path):
    t = tiny_trainer(tmp_path, steps=10)
    t.train(progress=False)
    other = tiny_trainer(tmp_path, steps=20)
    other.cfg.learning_rate = 1e-3
    try:
        other.train(resume=True, progress=False)
    except ValueError as e:
        assert "same settings" in str(e)
    else:
        raise AssertionError("resume with a different config was accepted")


def _flip_byte(path, offset_from_end: int) -> None:
    data = bytearray(path.read_bytes())
    data[-offset_from_end] ^= 0x01
    path.write_bytes(bytes(data))


def test_a_bit_flipped_checkpoint_is_refused_on_resume(tiny_trainer, tmp_path):
    import pytest

    from rgg_ros.training.checkpoint import CheckpointError

    t = tiny_trainer(tmp_path, steps=10)
    t.train(stop_at=7, progress=False)
    _flip_byte(t.checkpoint_path, 5)  # inside the tensor data: the file still parses
    with pytest.raises(CheckpointError, match=r"checkpoint\.safetensors: content hash .* differs"):
        tiny_trainer(tmp_path, steps=10).train(resume=True, progress=False)


def test_checkpoint_metadata_edits_and_unhashed_checkpoints_are_refused(tiny_trainer, tmp_path):
    import json

    import pytest
    from safetensors import safe_open
    from safetensors.torch import load_file, save_file

    from rgg_ros.training.checkpoint import CheckpointError

    t = tiny_trainer(tmp_path, steps=10)
    t.train(stop_at=7, progress=False)
    with safe_open(str(t.checkpoint_path), framework="pt") as f:
        header = f.metadata()
    tensors = load_file(str(t.checkpoint_path))
    meta = json.loads(header["meta"])
    meta["step"] = 2  # claims fewer steps than the weights hold
    save_file(tensors, str(t.checkpoint_path), metadata=header | {"meta": json.dumps(meta)})
    with pytest.raises(CheckpointError, match="content hash"):
        tiny_trainer(tmp_path, steps=10).train(resume=True, progress=False)
    save_file(tensors, str(t.checkpoint_path), metadata={"meta": header["meta"]})
    with pytest.raises(CheckpointError, match="no content_sha256"):
        tiny_trainer(tmp_path, steps=10).train(resume=True, progress=False)
    t.checkpoint_path.write_bytes(b"\x00" * 40)
    with pytest.raises(CheckpointError, match="unreadable checkpoint"):
        tiny_trainer(tmp_path, steps=10).train(resume=True, progress=False)


def test_a_diverging_loss_stops_the_run_and_keeps_the_last_checkpoint(tiny_trainer, tmp_path):
    import pytest

    from rgg_ros.training.checkpoint import load_checkpoint
    from rgg_ros.training.trainer import TrainingDiverged

    t = tiny_trainer(tmp_path, steps=20)
    good_loss = t.loss_fn
    t.loss_fn = lambda m, x, g: good_loss(m, x, g) * (float("nan") if t.step >= 9 else 1.0)
    with pytest.raises(TrainingDiverged, match="step 10"):
        t.train(progress=False)
    tensors, meta = load_checkpoint(t.checkpoint_path)
    assert meta["step"] == 7 and all(torch.isfinite(v).all() for k, v in tensors.items() if k.startswith("model."))


def test_bad_train_config_values_are_refused_by_flag():
    import pytest

    from rgg_ros.training.trainer import TrainConfig

    for kwargs, flag in (({"batch_size": 0}, "--batch-size"), ({"steps": -1}, "--steps"), ({"steps": 0}, "--steps"),
                         ({"checkpoint_every": 0}, "--checkpoint-every"), ({"learning_rate": float("nan")}, "--lr"),
                         ({"learning_rate": 0.0}, "--lr"), ({"seed": -1}, "--seed"), ({"ema_every": 0}, "ema_every"),
                         ({"ema_decay": 1.5}, "ema_decay")):
        with pytest.raises(ValueError, match=flag):
            TrainConfig(**kwargs)


def test_a_checkpoint_split_into_capped_parts_resumes_exactly(tiny_trainer, tmp_path, monkeypatch):
    import rgg_ros.training.trainer as trainer_module

    whole = tiny_trainer(tmp_path / "whole")
    whole.train(progress=False)
    # a cap far below the checkpoint's size: every tensor group lands in a part file of its own
    cap = max(p.numel() * p.element_size() for p in whole.model.parameters()) * 2
    monkeypatch.setattr(trainer_module, "MAX_CHECKPOINT_FILE_BYTES", cap)
    first = tiny_trainer(tmp_path / "split")
    first.train(stop_at=13, progress=False)
    run = tmp_path / "split"
    parts = sorted(run.glob("checkpoint.step*.part*.safetensors"))
    assert len(parts) >= 2 and all(p.stat().st_size <= cap + 4096 for p in parts)
    assert all("step000000013" in p.name for p in parts)      # the step-7 parts were removed
    second = tiny_trainer(run)
    second.train(resume=True, progress=False)
    for a, b in zip(whole.ema.state_dict().values(), second.ema.state_dict().values()):
        torch.testing.assert_close(a, b, rtol=0, atol=0)


def test_a_missing_checkpoint_part_is_refused_by_name(tiny_trainer, tmp_path, monkeypatch):
    import pytest

    import rgg_ros.training.trainer as trainer_module
    from rgg_ros.training.checkpoint import CheckpointError

    monkeypatch.setattr(trainer_module, "MAX_CHECKPOINT_FILE_BYTES", 20_000)
    t = tiny_trainer(tmp_path, steps=7)
    t.train(progress=False)
    part = sorted(tmp_path.glob("checkpoint.step*.part*.safetensors"))[0]
    part.unlink()
    with pytest.raises(CheckpointError, match=part.name):
        tiny_trainer(tmp_path, steps=14).train(resume=True, progress=False)


def test_start_from_seeds_a_run_at_the_given_step_with_those_weights(tiny_trainer, tmp_path):
    donor = tiny_trainer(tmp_path / "donor", steps=12)
    donor.train(progress=False)
    weights = {k: v.clone() for k, v in donor.ema.state_dict().items()}
    t = tiny_trainer(tmp_path / "warm", steps=20)
    t.start_from(weights, step=12, seconds=5.0, losses=[0.5])
    again = tiny_trainer(tmp_path / "warm", steps=20)
    again.load()
    assert again.step == 12 and again.losses == [0.5]
    for k, v in again.model.state_dict().items():
        torch.testing.assert_close(v, weights[k], rtol=0, atol=0)
    result = again.train(resume=True, progress=False)
    assert result.finished and again.step == 20
