"""rgg_ros.device: device names, refusals that name the device, the argparse flag, the helpers."""
import argparse
import functools
import pickle

import pytest
import torch

from rgg_ros import device as dv
from rgg_ros.device import DeviceError, resolve_device


@pytest.fixture
def no_accelerators(monkeypatch):
    """This machine as torch sees it without CUDA or MPS (whatever it really has)."""
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(dv, "_mps_available", lambda: False)


@pytest.fixture
def one_cuda_device(monkeypatch):
    """A machine with one CUDA device, as torch would report it (nothing is put on it)."""
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "device_count", lambda: 1)


def test_cpu_is_the_default_and_resolves_to_the_cpu(no_accelerators):
    assert resolve_device() == torch.device("cpu")
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device(None) == torch.device("cpu")
    assert resolve_device(torch.device("cpu")) == torch.device("cpu")
    assert dv.DEFAULT_DEVICE == "cpu"


def test_auto_is_the_cpu_on_a_machine_without_accelerators(no_accelerators):
    assert resolve_device("auto") == torch.device("cpu")


def test_auto_prefers_cuda_then_mps(monkeypatch, one_cuda_device):
    assert resolve_device("auto") == torch.device("cuda")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(dv, "_mps_available", lambda: True)
    assert resolve_device("auto") == torch.device("mps")


def test_auto_here_is_what_torch_reports():
    expected = "cuda" if torch.cuda.is_available() else ("mps" if dv._mps_available() else "cpu")
    assert resolve_device("auto").type == expected


@pytest.mark.parametrize("name, kind", [("cuda", "CUDA"), ("cuda:0", "CUDA"), ("cuda:3", "CUDA"), ("mps", "MPS")])
def test_an_unavailable_device_is_refused_naming_it(no_accelerators, name, kind):
    with pytest.raises(DeviceError) as e:
        resolve_device(name)
    assert str(e.value) == f"--device {name}: torch reports no {kind} device on this machine (torch {torch.__version__})"
    assert isinstance(e.value, ValueError)     # the CLI prints a ValueError as one line, exit code 2


def test_a_cuda_index_beyond_the_devices_is_refused_with_the_count(one_cuda_device):
    assert resolve_device("cuda") == torch.device("cuda")
    assert resolve_device("cuda:0") == torch.device("cuda:0")
    with pytest.raises(DeviceError, match=r"--device cuda:1: torch reports 1 CUDA device\(s\) on this machine \(cuda:0\)"):
        resolve_device("cuda:1")


@pytest.mark.parametrize("name", ["gpu", "cuda:x", "cuda:-1", "cuda0", "tpu", "", "cpu:0", "mps:1"])
def test_a_malformed_name_is_refused_naming_it_and_the_choices(name):
    with pytest.raises(DeviceError) as e:
        resolve_device(name)
    assert str(e.value) == f"--device {name!r}: not a device name; expected one of auto, cpu, cuda, cuda:N, mps"


def test_the_refusal_names_the_flag_it_came_from(no_accelerators):
    with pytest.raises(DeviceError, match="^device cuda: torch reports no CUDA device"):
        resolve_device("cuda", flag="device")
    assert dv.device_problem("cpu") is None and dv.device_problem("auto") is None
    assert dv.device_problem("cuda").startswith("cuda: torch reports no CUDA device")
    assert dv.device_problem(7) == "7: a device name must be a string, one of auto, cpu, cuda, cuda:N, mps"


def test_the_flag_defaults_to_cpu_and_stays_a_string():
    p = argparse.ArgumentParser()
    dv.add_device_argument(p)
    assert p.parse_args([]).device == "cpu"
    assert p.parse_args(["--device", "cuda:1"]).device == "cuda:1"   # resolved by the command, not the parser
    assert dv.device_from_args(p.parse_args(["--device", "cpu"])) == torch.device("cpu")
    assert dv.device_from_args(argparse.Namespace()) == torch.device("cpu")   # a command without the flag
    assert "auto, cpu, cuda, cuda:N, mps" in p.format_help().replace("\n", " ").replace("  ", " ")


def test_several_training_processes_are_refused_off_the_cpu():
    dv.check_processes(torch.device("cpu"), 4)
    dv.check_processes(torch.device("cuda"), 1)
    with pytest.raises(DeviceError, match="--nproc 2 with --device cuda: several training processes train on CPU only"):
        dv.check_processes(torch.device("cuda"), 2)


def test_to_device_moves_every_tensor_of_a_batch_and_leaves_the_rest():
    x, y = torch.zeros(2, 3), torch.ones(2)
    moved = dv.to_device((x, {"y": y, "n": 3}, [y], "label"), torch.device("cpu"))
    assert moved[0] is x and moved[1]["y"] is y and moved[1]["n"] == 3 and moved[2][0] is y and moved[3] == "label"
    assert dv.to_device(x, torch.device("meta")).device.type == "meta"


def test_module_device_reads_parameters_then_buffers():
    assert dv.module_device(torch.nn.Linear(2, 2)) == torch.device("cpu")
    assert dv.module_device(torch.nn.Linear(2, 2, device="meta")).type == "meta"
    assert dv.module_device(object()) == torch.device("cpu")


def test_using_device_sets_the_current_device_for_the_block_only(no_accelerators):
    assert dv.current_device() == torch.device("cpu")
    with dv.using_device("auto") as d:
        assert d == torch.device("cpu") == dv.current_device()
    with pytest.raises(DeviceError, match="--device cuda"):
        with dv.using_device("cuda"):
            pass
    assert dv.current_device() == torch.device("cpu")


def _device_type_now(offset):
    return dv.current_device().type, offset


def test_call_on_device_is_picklable_and_runs_inside_the_block():
    fn = functools.partial(dv.call_on_device, "cpu", _device_type_now)
    assert pickle.loads(pickle.dumps(fn))(offset=1) == ("cpu", 1)
