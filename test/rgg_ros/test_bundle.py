import json

import numpy as np
import pytest
from safetensors.torch import load_file, save_file

from rgg_ros.bundle import BundleError, resolve_bundle, save_bundle, sign_bundle
from rgg_ros.planner_factory import load_planner


def test_save_load_gives_the_same_plan_for_the_same_seed(tiny_bundle):
    a = load_planner(tiny_bundle).plan([-1.0, -1.0, 0.0, 0.0], [-1.0, 1.0], seed=5)
    b = load_planner(tiny_bundle).plan([-1.0, -1.0, 0.0, 0.0], [-1.0, 1.0], seed=5)
    c = load_planner(tiny_bundle).plan([-1.0, -1.0, 0.0, 0.0], [-1.0, 1.0], seed=6)
    np.testing.assert_array_equal(a.states, b.states)
    assert not np.allclose(a.states, c.states)


def _copy(src, dst):
    import shutil
    shutil.copytree(src, dst)
    return dst


def test_weights_that_disagree_with_the_config_are_refused(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path / "b")
    cfg = json.loads((b / "config.json").read_text())
    cfg["model"]["unet"]["dim"] = 16  # the config now describes a wider network
    (b / "config.json").write_text(json.dumps(cfg))
    sign_bundle(b)  # a consistent, signed config that still does not describe these weights
    with pytest.raises(BundleError, match="config and weights disagree: shape mismatch"):
        load_planner(b)


def test_replaced_weights_are_refused_by_their_hash(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path / "b")
    w = load_file(str(b / "model.safetensors"))
    first = next(iter(w))
    w[first] = w[first] + 1
    save_file(w, str(b / "model.safetensors"))
    with pytest.raises(BundleError, match="sha256 differs"):
        load_planner(b)


def test_missing_tensors_are_named(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path / "b")
    w = load_file(str(b / "model.safetensors"))
    dropped = sorted(w)[0]
    del w[dropped]
    cfg = json.loads((b / "config.json").read_text())
    save_bundle(b, "diffuser", cfg["model"], w)
    with pytest.raises(BundleError, match=f"missing.*{dropped}"):
        load_planner(b)


def test_malformed_and_unknown_bundles(tiny_bundle, tmp_path):
    b = _copy(tiny_bundle, tmp_path / "b")
    (b / "config.json").write_text("{not json")
    with pytest.raises(BundleError, match="unreadable bundle config"):
        load_planner(b)
    with pytest.raises(BundleError, match="not found.*shipped"):
        resolve_bundle("maze2d-nowhere")


@pytest.mark.parametrize("bundle", ["hopper-medium-gap", "hopper-medium-value", "maze2d-large-dg"])
def test_a_network_beside_a_diffuser_is_refused_by_its_kind(bundle):
    from rgg_ros.bundle import BundleError, diffuser_env
    from rgg_ros.nodes.planner_parameters import bundle_planner_defaults

    for call in (lambda: diffuser_env(bundle), lambda: bundle_planner_defaults(bundle)):
        with pytest.raises(BundleError, match=r"bundle, not a Diffuser; give the Diffuser bundle it belongs to"):
            call()
    assert diffuser_env(bundle.rsplit("-", 1)[0]) == bundle.rsplit("-", 1)[0]
