"""--device on every command that trains or plans: accepted by each parser (default cpu), and an
unavailable device refused by name before any data is read or model loaded."""
import pytest
import torch

from rgg_ros.cli.main import build_parser, main

# argv of each command that takes --device, with its other required flags
COMMANDS = {
    "train diffuser": ["train", "diffuser", "--env", "maze2d-umaze"],
    "train gap-predictor": ["train", "gap-predictor", "--bundle", "b", "--labels", "l"],
    "train value": ["train", "value", "--bundle", "b"],
    "train pair-classifier": ["train", "pair-classifier", "--bundle", "b"],
    "label": ["label", "--bundle", "b", "--out", "o"],
    "eval": ["eval", "--env", "maze2d-umaze", "--out", "o.json"],
    "bench plan": ["bench", "plan"],
    "bench scale": ["bench", "scale"],
    "bench node": ["bench", "node"],
    "bench fuzz": ["bench", "fuzz"],
    "reproduce": ["reproduce", "hopper-medium", "--out", "o"],
}


@pytest.fixture
def no_cuda(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)


@pytest.mark.parametrize("command", list(COMMANDS))
def test_each_command_accepts_device_cpu_and_defaults_to_it(command):
    parser = build_parser()
    assert parser.parse_args(COMMANDS[command] + ["--device", "cpu"]).device == "cpu"
    assert parser.parse_args(COMMANDS[command]).device == "cpu"
    assert parser.parse_args(COMMANDS[command] + ["--device", "auto"]).device == "auto"


def test_the_research_gap_predictor_shares_the_flag():
    from argparse import ArgumentParser

    from rgg_ros.cli.train_cmd import add_gap_predictor_arguments

    p = ArgumentParser()
    add_gap_predictor_arguments(p)
    assert p.parse_args(["--bundle", "b", "--labels", "l", "--device", "cpu"]).device == "cpu"


@pytest.mark.parametrize("command", list(COMMANDS))
def test_an_unavailable_device_is_refused_by_name_before_anything_is_loaded(command, no_cuda, capsys, tmp_path,
                                                                          monkeypatch):
    monkeypatch.chdir(tmp_path)   # nothing may be written: no dataset generated, no run folder
    assert main(COMMANDS[command] + ["--device", "cuda"]) == 2
    err = capsys.readouterr().err
    assert f"--device cuda: torch reports no CUDA device on this machine (torch {torch.__version__})" in err
    assert list(tmp_path.iterdir()) == []


def test_a_malformed_device_is_refused_by_name(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(COMMANDS["train diffuser"] + ["--device", "gpu"]) == 2
    assert "--device 'gpu': not a device name; expected one of auto, cpu, cuda, cuda:N, mps" in capsys.readouterr().err


def test_several_training_processes_on_a_gpu_are_refused(monkeypatch, capsys, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    assert main(COMMANDS["train diffuser"] + ["--device", "cuda", "--nproc", "2"]) == 2
    assert "--nproc 2 with --device cuda: several training processes train on CPU only" in capsys.readouterr().err


def test_pair_classifier_training_stays_on_the_cpu_for_now(monkeypatch, capsys, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)
    assert main(COMMANDS["train pair-classifier"] + ["--device", "cuda"]) == 2
    assert "--device cuda: pair-classifier training runs on cpu only for now" in capsys.readouterr().err
