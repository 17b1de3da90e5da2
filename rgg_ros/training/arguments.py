"""Up-front checks of ``rgg train`` arguments: a bad value is refused by its flag before any data
is read or any step is taken (a zero batch would train NaN, a zero stride divide by zero)."""
from __future__ import annotations

import math
from argparse import Namespace

# argparse attribute -> the smallest value it may take; None values are "not given"
MINIMUM_INTS = {"steps": 1, "batch_size": 1, "checkpoint_every": 1, "stride": 1, "horizon": 1,
                "n_timesteps": 1, "dim": 1, "data_steps": 1, "seed": 0, "threads": 0, "nproc": 1}
POSITIVE_FLOATS = ("lr", "time_budget_min")
FRACTIONS = ("low_t_fraction",)


def flag(attr: str) -> str:
    return "--" + attr.replace("_", "-")


def check_train_arguments(args: Namespace) -> None:
    """Raise ValueError naming the first argument out of range (only those ``args`` has)."""
    for attr, minimum in MINIMUM_INTS.items():
        v = getattr(args, attr, None)
        if v is not None and v < minimum:
            raise ValueError(f"{flag(attr)} must be an integer >= {minimum}, got {v}")
    for attr in POSITIVE_FLOATS:
        v = getattr(args, attr, None)
        if v is not None and not (math.isfinite(v) and v > 0):
            raise ValueError(f"{flag(attr)} must be a finite number > 0, got {v}")
    for attr in FRACTIONS:
        v = getattr(args, attr, None)
        if v is not None and not 0.0 <= v <= 1.0:
            raise ValueError(f"{flag(attr)} must be in [0, 1], got {v}")
    mults = getattr(args, "dim_mults", None)
    if mults is not None:
        try:
            values = [int(m) for m in str(mults).split(",")]
        except ValueError:
            values = []
        if not values or min(values) < 1:
            raise ValueError(f"--dim-mults must be comma-separated integers >= 1 (e.g. 1,2,4), got {mults!r}")
    horizon, stride = getattr(args, "horizon", None), getattr(args, "stride", None)
    if horizon is not None and stride is not None and horizon % stride:
        raise ValueError(f"--horizon {horizon} must be a multiple of --stride {stride}")
