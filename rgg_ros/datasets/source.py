"""The ``KIND:LOCATION`` form of ``--dataset``."""
from __future__ import annotations

from dataclasses import dataclass

NPZ = "npz"
MINARI = "minari"
D4RL = "d4rl"
KINDS = (NPZ, MINARI, D4RL)
FORMS = "npz:PATH.npz, minari:DATASET_ID or d4rl:PATH.hdf5"


@dataclass(frozen=True)
class DatasetSource:
    kind: str        # one of KINDS
    location: str    # a path (npz, d4rl) or a Minari dataset id

    def __str__(self) -> str:
        return f"{self.kind}:{self.location}"


def parse_source(text: str) -> DatasetSource:
    """``minari:D4RL/pointmaze/large-v2`` -> DatasetSource("minari", "D4RL/pointmaze/large-v2");
    anything without a known kind and a location is refused with the forms it may take."""
    kind, sep, location = str(text).partition(":")
    if not sep or kind not in KINDS or not location.strip():
        raise ValueError(f"--dataset {text!r}: expected {FORMS}")
    return DatasetSource(kind, location.strip())
