import json

import numpy as np
import pytest
import torch

from rgg_ros.diffusion import GaussianNormalizer, LimitsNormalizer, normalizer_from_dict

RNG = np.random.default_rng(0)
DATA = (RNG.normal(size=(50, 7, 3)) * [1.0, 5.0, 0.1] + [0.0, -2.0, 3.0]).astype(np.float32)


@pytest.mark.parametrize("cls", [LimitsNormalizer, GaussianNormalizer])
def test_round_trip_numpy_and_torch(cls):
    norm = cls.fit(DATA)
    y = norm.normalize(DATA)
    assert y.dtype == np.float32 and y.shape == DATA.shape
    assert np.allclose(norm.unnormalize(y), DATA, atol=1e-5)
    yt = norm.normalize(torch.from_numpy(DATA))
    assert isinstance(yt, torch.Tensor) and yt.dtype == torch.float32
    assert np.allclose(yt.numpy(), y, atol=1e-6)
    assert torch.allclose(norm.unnormalize(yt), torch.from_numpy(DATA), atol=1e-5)


def test_limits_maps_to_unit_box():
    y = LimitsNormalizer.fit(DATA).normalize(DATA).reshape(-1, 3)
    assert np.allclose(y.min(axis=0), -1, atol=1e-6) and np.allclose(y.max(axis=0), 1, atol=1e-6)


def test_gaussian_standardizes():
    y = GaussianNormalizer.fit(DATA).normalize(DATA).reshape(-1, 3)
    assert np.allclose(y.mean(axis=0), 0, atol=1e-5) and np.allclose(y.std(axis=0), 1, atol=1e-4)


@pytest.mark.parametrize("cls", [LimitsNormalizer, GaussianNormalizer])
def test_constant_dimension_is_guarded(cls):
    data = np.stack([np.linspace(0, 1, 10), np.full(10, 4.0)], axis=-1)
    norm = cls.fit(data)
    y = norm.normalize(data)
    assert np.isfinite(y).all()
    assert np.allclose(y[:, 1], 0.0)
    assert np.allclose(norm.unnormalize(y), data)


@pytest.mark.parametrize("cls,kind", [(LimitsNormalizer, "limits"), (GaussianNormalizer, "gaussian")])
def test_dict_round_trip_through_json(cls, kind):
    norm = cls.fit(DATA)
    d = json.loads(json.dumps(norm.to_dict()))
    assert d["kind"] == kind
    back = normalizer_from_dict(d)
    assert type(back) is cls
    assert np.array_equal(back.normalize(DATA), norm.normalize(DATA))


def test_unknown_kind_is_rejected():
    with pytest.raises(ValueError, match="unknown normalizer kind"):
        normalizer_from_dict({"kind": "minmax"})
