"""The command each stage runs for each preset, parsed by `rgg`'s own parser (the commands
themselves are replaced by a recorder here; the smoke test runs them for real): the preset's
settings reach the flags, and the scale-out flags reach the stages that take them."""
import pytest

from rgg_ros.cli.main import build_parser
from rgg_ros.reproduce import stages as stages_module
from rgg_ros.reproduce.budgets import CPU, PRESETS, REFERENCE
from rgg_ros.reproduce.stages import Execution, locomotion_stages


def commands(monkeypatch, tmp_path, budget, execution=Execution()) -> dict[str, list[str]]:
    seen = {}

    def record(argv):
        build_parser().parse_args(argv)          # a flag the command lacks fails here
        seen[current] = argv
        return "rgg " + " ".join(argv)

    monkeypatch.setattr(stages_module, "run_rgg", record)
    for stage in locomotion_stages("hopper-medium", budget, tmp_path / "out", None, execution)[:-1]:
        current = stage.name
        stage.run(False)
    return seen


def flag(argv: list[str], name: str) -> str:
    return argv[argv.index(name) + 1]


@pytest.mark.parametrize("name", list(PRESETS))
def test_every_stage_command_of_every_preset_parses(name, monkeypatch, tmp_path):
    got = commands(monkeypatch, tmp_path, PRESETS[name])
    assert list(got) == ["data", "diffuser", "value", "labels", "gap", "eval-diffuser", "eval-rgg", "eval-rgg+"]
    assert [flag(got[f"eval-{m}"], "--planner") for m in ("diffuser", "rgg", "rgg+")] == ["diffuser", "rgg", "rgg+"]


def test_the_cpu_preset_reaches_the_flags(monkeypatch, tmp_path):
    got = commands(monkeypatch, tmp_path, CPU)
    assert flag(got["data"], "--steps") == "1000000"
    assert (flag(got["diffuser"], "--dim"), flag(got["diffuser"], "--steps")) == ("16", "38980")
    assert flag(got["value"], "--steps") == "22909" and flag(got["gap"], "--steps") == "20000"
    assert (flag(got["labels"], "--plans"), flag(got["labels"], "--gap-reading")) == ("12000", "fast")
    e = got["eval-rgg"]
    assert (flag(e, "--episodes"), flag(e, "--seed")) == ("15", "100")
    assert "--n-samples" not in e and "--sampler" not in e and "--max-steps" not in e   # the domain's defaults


def test_the_reference_preset_plans_as_the_paper(monkeypatch, tmp_path):
    from rgg_ros.domains import domain_for

    got = commands(monkeypatch, tmp_path, REFERENCE)
    assert (flag(got["diffuser"], "--dim"), flag(got["diffuser"], "--steps")) == ("32", "1000000")
    for method in ("diffuser", "rgg", "rgg+"):
        e = got[f"eval-{method}"]
        reference = domain_for("hopper-medium").planner_defaults(method, latency_bound=False).guidance
        assert (flag(e, "--sampler"), flag(e, "--n-samples"), flag(e, "--n-guide-steps")) == ("ddpm", "64", "2")
        assert float(flag(e, "--alpha")) == reference.alpha


def test_scale_out_and_device_flags_pass_through_to_the_stages_that_take_them(monkeypatch, tmp_path):
    got = commands(monkeypatch, tmp_path, CPU, Execution(threads=2, workers=3, ray_address="auto", nproc=2))
    for name in ("labels", "eval-diffuser", "eval-rgg", "eval-rgg+"):
        assert (flag(got[name], "--workers"), flag(got[name], "--ray-address")) == ("3", "auto")
    assert flag(got["diffuser"], "--nproc") == "2" and flag(got["gap"], "--nproc") == "2"
    assert all(flag(argv, "--threads") == "2" for name, argv in got.items() if name != "data")
    assert all(flag(argv, "--device") == "cpu" for name, argv in got.items() if name != "data")
