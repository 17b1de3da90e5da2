"""A bundle loads only as it was written: config and weights hashed together, every field in
range, every file inside the bundle folder, the folder inside the allowed roots."""
import json
import math
import os
import shutil
from pathlib import Path

import pytest
import torch
from safetensors.torch import load_file

from rgg_ros import atomic_folder
from rgg_ros.bundle import (ROOTS_ENV, SHIPPED_DIR, BundleError, bundle_hash, config_content_hash, read_config,
                            resolve_bundle, save_bundle, shipped_bundles, sign_bundle)
from rgg_ros.planner_factory import load_planner

REPO = Path(__file__).resolve().parents[2]
COMMITTED = sorted(SHIPPED_DIR.iterdir()) + sorted((REPO / "results" / "bundles").glob("*"))


def _copy(src, dst):
    shutil.copytree(src, dst)
    return Path(dst)


def _edit(bundle: Path, mutate, resign: bool = True) -> None:
    """Change config.json; with ``resign`` its content hash is recomputed, so only the field
    checks stand between the edited value and the planner."""
    cfg = json.loads((bundle / "config.json").read_text())
    mutate(cfg)
    if resign:
        cfg["content_sha256"] = config_content_hash(cfg)
    (bundle / "config.json").write_text(json.dumps(cfg))


def _set(path: str, value):
    def mutate(cfg):
        keys = path.split(".")
        d = cfg
        for k in keys[:-1]:
            d = d[int(k)] if isinstance(d, list) else d[k]
        last = keys[-1]
        if isinstance(d, list):
            d[int(last)] = value
        elif value is DELETE:
            del d[last]
        else:
            d[last] = value
    return mutate


DELETE = object()


def test_an_edited_env_is_refused_by_the_content_hash(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path / "b")
    _edit(b, _set("model.env", "maze2d-large"), resign=False)  # same weights, another map's walls
    with pytest.raises(BundleError, match=r"b/config\.json: content hash .* differs"):
        load_planner(b)


def test_nan_normalizer_bounds_are_refused_by_field(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path / "b")
    _edit(b, _set("model.normalizer.mins.0", float("nan")), resign=False)
    with pytest.raises(BundleError, match=r"config\.json: model\.normalizer\.mins\[0\]: is NaN"):
        load_planner(b)


@pytest.mark.parametrize("field, value", [
    ("model.horizon", 0),
    ("model.stride", 0),
    ("model.stride", -4),
    ("model.horizon", 30),                       # not a multiple of the stride
    ("model.env", "maze2d-nowhere"),
    ("model.diffusion.n_timesteps", 0),
    ("model.diffusion.loss_discount", 0.0),
    ("model.unet.dim", 0),
    ("model.unet.dim_mults", []),
    ("model.unet.groups", 0),
    ("model.unet.kernel_size", 4),
    ("model.observation_dim", "4"),
    ("model.normalizer.mins.1", 99.0),           # lo >= hi
    ("model.normalizer.maxs", [1.0, 2.0]),       # one bound per planned dimension
    ("model.normalizer.kind", "quantile"),
    ("model.normalizer", DELETE),
    ("model.horizon", DELETE),
    ("model.unet.extra", 1),
    ("weights.file", "../model.safetensors"),
    ("weights.file", "/etc/passwd"),
    ("weights.sha256", 12),
    ("weights.dtype", "int8"),
    ("weights", DELETE),
    ("kind", "policy"),
    ("metrics.gap_threshold", "high"),
    ("metrics.gap_threshold", -1.0),             # b <= 0 would refuse every plan
    ("model.horizon", 1_000_000_000),            # sizes past what the planner serves, refused before allocating
    ("model.unet.dim", 100_000),
    ("model.unet.dim_mults", [1] * 12),
    ("model.unet.dim_mults.1", 1000),
    ("model.unet.kernel_size", 99),
    ("model.diffusion.n_timesteps", 10 ** 9),
    ("model.observation_dim", 10 ** 6),
])
def test_every_field_is_range_checked_and_named(tiny_bundle, tmp_path, field, value):
    b = _copy(tiny_bundle, tmp_path / "b")
    _edit(b, _set(field, value))
    named = field.rsplit(".", 1)[0] if field.split(".")[-1].isdigit() else field
    with pytest.raises(BundleError) as e:
        load_planner(b)
    msg = str(e.value)
    assert "config.json" in msg and named.replace(".extra", "") in msg, msg


def test_weights_symlinked_out_of_the_bundle_are_refused(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path / "b")
    outside = tmp_path / "elsewhere.safetensors"
    (b / "model.safetensors").rename(outside)
    (b / "model.safetensors").symlink_to(outside)
    with pytest.raises(BundleError, match="outside its bundle folder"):
        load_planner(b)


def test_allowed_roots_and_the_environment_confine_loads(tiny_bundle, tmp_path, monkeypatch):
    root, other = tmp_path / "root", tmp_path / "other"
    inside = _copy(tiny_bundle, root / "tiny")
    outside = _copy(tiny_bundle, other / "tiny")
    assert resolve_bundle(inside, allowed_roots=[root]) == inside
    with pytest.raises(BundleError, match="outside the folders bundles may be loaded from"):
        resolve_bundle(outside, allowed_roots=[root])
    (root / "link").symlink_to(outside)  # a symlink inside the root does not widen it
    with pytest.raises(BundleError, match="outside the folders"):
        resolve_bundle(root / "link", allowed_roots=str(root))

    monkeypatch.setenv(ROOTS_ENV, os.pathsep.join([str(tmp_path / "nowhere"), str(root)]))
    assert load_planner(inside).config.env == "maze2d-umaze"
    with pytest.raises(BundleError, match=ROOTS_ENV):
        load_planner(outside)
    with pytest.raises(BundleError, match=ROOTS_ENV):
        bundle_hash(outside)
    if shipped_bundles():  # shipped names obey the limit too
        with pytest.raises(BundleError, match=ROOTS_ENV):
            resolve_bundle(shipped_bundles()[0])
    monkeypatch.setenv(ROOTS_ENV, "")  # empty: no limit
    assert resolve_bundle(outside) == outside


def test_identity_covers_the_config_not_only_the_weights(tiny_bundle, tmp_path, make_tiny_config):
    weights = load_file(str(tiny_bundle / "model.safetensors"))
    umaze = make_tiny_config("maze2d-umaze")
    medium = make_tiny_config("maze2d-medium")
    medium.normalizer = umaze.normalizer
    a = save_bundle(tmp_path / "a", "diffuser", umaze.to_dict(), weights)
    b = save_bundle(tmp_path / "b", "diffuser", medium.to_dict(), weights)
    assert read_config(a)["weights"]["sha256"] == read_config(b)["weights"]["sha256"]
    assert bundle_hash(a) != bundle_hash(b)
    assert load_planner(a).bundle_id == bundle_hash(a)


def test_saving_refuses_invalid_configs_and_nan_weights_and_keeps_the_old_bundle(tiny_bundle, tmp_path,
                                                                                  make_tiny_config):
    b = _copy(tiny_bundle, tmp_path / "b")
    before = bundle_hash(b)
    cfg = make_tiny_config().to_dict()
    weights = load_file(str(b / "model.safetensors"))
    bad = json.loads(json.dumps(cfg))
    bad["normalizer"]["maxs"][0] = math.nan
    with pytest.raises(BundleError, match=r"model\.normalizer\.maxs\[0\]"):
        save_bundle(b, "diffuser", bad, weights)
    nan_weights = dict(weights)
    first = sorted(nan_weights)[0]
    nan_weights[first] = torch.full_like(nan_weights[first], math.nan)
    with pytest.raises(BundleError, match=f"{first} holds NaN"):
        save_bundle(b, "diffuser", cfg, nan_weights)
    assert bundle_hash(b) == before and not list(tmp_path.glob(".b.*"))
    # a NaN in a free-form record (a loss never measured) is written as null
    out = save_bundle(tmp_path / "c", "diffuser", cfg, weights, training={"final_loss": math.nan})
    assert read_config(out)["training"]["final_loss"] is None


def test_a_folder_that_is_not_a_bundle_is_never_replaced(tiny_bundle, tmp_path, make_tiny_config):
    keep = tmp_path / "notes"
    keep.mkdir()
    (keep / "thesis.tex").write_text("precious")
    with pytest.raises(BundleError, match="not a bundle folder"):
        save_bundle(keep, "diffuser", make_tiny_config().to_dict(), load_file(str(tiny_bundle / "model.safetensors")))
    assert (keep / "thesis.tex").read_text() == "precious"


class Killed(BaseException):
    """Stands for the process dying at that instant."""


@pytest.mark.parametrize("exchange_available", [True, False])
def test_a_kill_while_swapping_in_a_new_bundle_leaves_a_whole_bundle(tiny_bundle, tmp_path, make_tiny_config,
                                                                      monkeypatch, exchange_available):
    b = _copy(tiny_bundle, tmp_path / "b")
    before = bundle_hash(b)
    torch.manual_seed(7)
    from rgg_ros.diffuser_model import build_diffusion
    new_weights = build_diffusion(make_tiny_config()).state_dict()
    after = bundle_hash(save_bundle(tmp_path / "new", "diffuser", make_tiny_config().to_dict(), new_weights))
    assert after != before
    if not exchange_available:
        monkeypatch.setattr(atomic_folder, "exchange", lambda a, c: False)
    real_replace, calls = os.replace, []

    def replace_then_die(src, dst):
        calls.append(dst)
        if Path(dst) == b and Path(src).name != ".b.previous":  # the new folder taking the bundle's name
            raise Killed
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", replace_then_die)
    try:
        save_bundle(b, "diffuser", make_tiny_config().to_dict(), new_weights)
    except Killed:
        pass
    monkeypatch.setattr(os, "replace", real_replace)
    assert bundle_hash(b) in (before, after)  # whole: the old bundle or the new one, nothing between
    load_planner(b)
    if exchange_available:
        assert bundle_hash(b) != before  # swapped in one step, no rename onto the name needed
    else:
        assert bundle_hash(b) == before  # the old one was put back
    assert not list(tmp_path.glob(".b.*"))


def test_unsigned_bundles_are_refused_until_signed(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path / "b")

    def unsign(cfg):
        cfg["format"] = "rgg_ros.bundle/1"
        del cfg["content_sha256"]
    _edit(b, unsign, resign=False)
    with pytest.raises(BundleError, match="re-sign"):
        load_planner(b)
    sign_bundle(b)
    load_planner(b)
    _edit(b, _set("model.stride", 0), resign=False)
    with pytest.raises(BundleError, match=r"model\.stride"):
        sign_bundle(b)  # signing checks the fields first


@pytest.mark.parametrize("folder", COMMITTED, ids=lambda p: p.name)
def test_committed_bundles_are_signed_and_whole(folder):
    from rgg_ros.bundle import file_sha256, weights_path

    cfg = read_config(folder)
    assert file_sha256(weights_path(folder, cfg)) == cfg["weights"]["sha256"]
    diffusers = [f for f in COMMITTED if read_config(f)["kind"] == "diffuser"]
    if cfg["kind"] in ("value_function", "pair_classifier"):  # tied to a committed diffusion bundle's plan space
        from rgg_ros.guidance.value_bundle import plan_space_hash
        from rgg_ros.model_config import DiffuserConfig

        spaces = {plan_space_hash(DiffuserConfig.from_dict(read_config(f)["model"])) for f in diffusers}
        assert cfg["model"]["plan_space_sha256"] in spaces
    elif cfg["kind"] != "diffuser":  # tied to a committed diffusion bundle by its identity
        assert cfg["model"]["diffusion_bundle_sha256"] in {bundle_hash(f) for f in diffusers}


def test_a_forged_horizon_is_refused_by_name_before_anything_is_allocated(tiny_bundle, tmp_path):
    """Its hash recomputed to match, a horizon of 1e9 passes the integrity check; the range check
    refuses it, naming the field, with the process far below 1 GB."""
    import subprocess
    import sys

    b = _copy(tiny_bundle, tmp_path / "b")
    _edit(b, _set("model.horizon", 1_000_000_000))
    # VmHWM, the peak RSS of this process's own memory: getrusage's ru_maxrss survives exec, so a
    # child of a large test process would report its parent's peak
    code = ("import re, sys\nfrom rgg_ros.planner_factory import load_planner\n"
            "try:\n    load_planner(sys.argv[1])\nexcept Exception as e:\n    print(e)\n"
            "print(re.search(r'VmHWM:\\s+(\\d+) kB', open('/proc/self/status').read()).group(1))")
    out = subprocess.run([sys.executable, "-c", code, str(b)], capture_output=True, text=True, timeout=120)
    lines = out.stdout.strip().splitlines()
    assert "model.horizon" in lines[0] and "more than the 65536 this planner serves" in lines[0], out
    assert int(lines[-1]) < 1024 * 1024     # KiB: peak RSS under 1 GB


def test_outside_the_roots_a_missing_and_an_existing_path_answer_alike(tiny_bundle, tmp_path, monkeypatch):
    root = tmp_path / "root"
    _copy(tiny_bundle, root / "tiny")
    forbidden = _copy(tiny_bundle, tmp_path / "other" / "tiny")
    not_a_bundle = tmp_path / "other" / "plain"
    not_a_bundle.mkdir()
    monkeypatch.setenv(ROOTS_ENV, str(root))
    answers = []
    for path in (forbidden, not_a_bundle, tmp_path / "other" / "missing", "/etc/passwd", "/nonexistent/x"):
        with pytest.raises(BundleError) as e:
            resolve_bundle(path)
        answers.append(str(e.value).replace(str(path), "<path>"))
    assert len(set(answers)) == 1 and "outside the folders bundles may be loaded from" in answers[0]


@pytest.mark.parametrize("value", [":", f"{os.sep}a{os.pathsep}", f"{os.pathsep}{os.sep}a", f"{os.sep}a{os.pathsep}{os.pathsep}{os.sep}b"])
def test_an_empty_roots_entry_is_refused_not_read_as_no_limit(tiny_bundle, monkeypatch, value):
    monkeypatch.setenv(ROOTS_ENV, value)
    with pytest.raises(BundleError, match="has an empty entry"):
        resolve_bundle(tiny_bundle)


def test_a_gap_predictor_outside_the_roots_is_reported_not_dropped_silently(tmp_path, monkeypatch):
    import shutil

    from rgg_ros.planner_factory import available_methods, refused_beside

    bundle = tmp_path / "maze2d-umaze"
    shutil.copytree(SHIPPED_DIR / "maze2d-umaze", bundle)
    shutil.copytree(SHIPPED_DIR / "maze2d-umaze-gap", tmp_path / "maze2d-umaze-gap")
    assert refused_beside(bundle) == []          # no limit: nothing refused
    monkeypatch.setenv(ROOTS_ENV, str(bundle))  # the Diffuser's own folder only: its -gap lies outside
    (reason,) = refused_beside(bundle)
    assert "maze2d-umaze-gap: bundle is outside the folders" in reason and "unavailable" in reason
    assert "rgg" not in available_methods(bundle)
    monkeypatch.setenv(ROOTS_ENV, str(tmp_path))
    assert refused_beside(bundle) == [] and "rgg" in available_methods(bundle)
