"""A foreign dataset converted into our npz layout, kept beside the other datasets.

The conversion is written once, as ``data/imported/<kind>/<location>/<env>.npz`` with the sidecar
our npz readers verify (content hash, shapes, parameters), and read from there by every stage:
training pins its hash, labelling and evaluation read its arrays, exactly as for a dataset made by
``rgg data``. The sidecar records where it came from and that source's fingerprint (Minari's
metadata and file sizes, an hdf5 file's size and time stamp), so a changed source is converted again.
"""
from __future__ import annotations

import json
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from rgg_ros.datasets.source import DatasetSource

DEFAULT_IMPORT_DIR = "data/imported"


@dataclass(frozen=True)
class ReferenceReturns:
    """The returns a normalized score maps to 0 and 100, and where they come from."""

    random: float
    expert: float
    source: str

    def normalized(self, episode_return: float) -> float:
        return 100.0 * (episode_return - self.random) / (self.expert - self.random)

    @classmethod
    def from_dict(cls, d: dict) -> "ReferenceReturns":
        return cls(float(d["random"]), float(d["expert"]), str(d["source"]))


@dataclass(frozen=True)
class DatasetHeader:
    """What a foreign dataset says about itself before its arrays are read."""

    source: DatasetSource
    env: str                               # our env name (hopper-medium, maze2d-large)
    fingerprint: dict                      # identifies the source's content; a change re-converts
    reference: ReferenceReturns | None     # the dataset's own reference returns, where it has them
    details: dict = field(default_factory=dict)   # recorded in the sidecar (gymnasium id, ...)


@dataclass(frozen=True)
class ResolvedDataset:
    """The npz a command reads, the env it is for and the reference returns it carries."""

    path: Path
    env: str
    source: DatasetSource
    reference: ReferenceReturns | None = None


def conversion_path(header: DatasetHeader, root: str | Path = DEFAULT_IMPORT_DIR) -> Path:
    slug = re.sub(r"[^A-Za-z0-9._-]+", "_", header.source.location.strip("/")).strip("_") or "dataset"
    return Path(root) / header.source.kind / slug / f"{header.env}.npz"


def sidecar_params(header: DatasetHeader) -> dict:
    """The sidecar's ``params``: the env in the form our readers expect (locomotion: robot and
    kind), the source, its fingerprint and reference returns."""
    from rgg_ros.tasks.families import LOCOMOTION, PENDULUM, family_of
    from rgg_ros.tasks.mujoco_specs import body_of

    if family_of(header.env) in (LOCOMOTION, PENDULUM):
        body = body_of(header.env)
        env = {"env": body, "kind": header.env[len(body) + 1:]}
    else:
        env = {"env": header.env}
    return {**env, **header.details,
            "imported_from": {"source": str(header.source), "fingerprint": header.fingerprint},
            "reference_returns": None if header.reference is None else asdict(header.reference)}


def is_current(npz: Path, header: DatasetHeader) -> bool:
    """Whether ``npz`` is the conversion of this source as it is now (same fingerprint)."""
    sidecar = npz.with_suffix(".json")
    if not (npz.is_file() and sidecar.is_file()):
        return False
    try:
        params = json.loads(sidecar.read_text())["params"]
    except (OSError, ValueError, KeyError, TypeError):
        return False
    return params == json.loads(json.dumps(sidecar_params(header)))


def write_conversion(header: DatasetHeader, arrays: dict[str, np.ndarray], root: str | Path = DEFAULT_IMPORT_DIR) -> Path:
    """Save ``arrays`` (already in ``npz_schema(header.env)``'s layout) as our npz and sidecar."""
    from rgg_ros.datasets.env_names import npz_schema
    from sim_bridge.data.dataset_io import save_dataset

    target = conversion_path(header, root)
    return save_dataset(target.parent, target.stem, arrays, sidecar_params(header), schema=npz_schema(header.env))


def reference_of(npz: str | Path) -> ReferenceReturns | None:
    """The reference returns an imported dataset's sidecar carries (None for ours)."""
    sidecar = Path(npz).with_suffix(".json")
    try:
        refs = json.loads(sidecar.read_text())["params"].get("reference_returns")
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
    return None if refs is None else ReferenceReturns.from_dict(refs)
