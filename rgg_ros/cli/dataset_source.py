"""Where a command's offline dataset comes from, the same for every command that reads one.

Without --data a command reads the default ``data/<env>.npz`` and generates it when it is absent
(``rgg data <env> --steps <--data-steps> --seed 0``: the same data every time, so nothing is lost by
not committing it). A dataset named with --data must exist: it may hold other data than the default
recipe, so it is never made silently; the error names the ``rgg data`` command that makes it.
"""
from __future__ import annotations

from pathlib import Path

from rgg_ros.cli.data_cmd import DEFAULT_OUT, DEFAULT_SEED, DEFAULT_STEPS


def add_dataset_arguments(p, what: str = "start/goal pairs") -> None:
    p.add_argument("--data", help=f"dataset .npz for {what} (default {DEFAULT_OUT}/<env>.npz, generated if absent)")
    p.add_argument("--data-steps", type=int, default=DEFAULT_STEPS,
                   help=f"steps when generating the default dataset (default {DEFAULT_STEPS:,})")


def default_dataset_path(env: str) -> Path:
    """The env's default dataset (its domain's: ``kuka-stacking-conditional`` reads ``kuka-stacking``)."""
    from rgg_ros.domains import domain_for

    try:
        return Path(domain_for(env).default_dataset())
    except ValueError:       # no domain: the maze layer names the unknown env when generating
        return Path(DEFAULT_OUT) / f"{env}.npz"


def make_command(env: str, steps: int, out: Path) -> str:
    return f"rgg data {env} --steps {steps} --seed {DEFAULT_SEED} --out {out}"


def ensure_dataset(env: str, data: str | Path | None = None, steps: int = DEFAULT_STEPS,
                   progress: bool = True) -> Path:
    """The dataset path to read: ``data`` if given (it must exist), else the default one, generated
    here when absent."""
    if data is not None:
        path = Path(data)
        if not path.is_file():
            made = path.parent / f"{env}.npz"
            note = "" if made == path else f" (it writes {made}; pass --data {made})"
            raise FileNotFoundError(f"{path}: dataset file not found; make it with "
                                    f"`{make_command(env, steps, path.parent)}`{note}")
        return path
    path = default_dataset_path(env)
    if not path.is_file() and not env.startswith("maze2d"):
        raise FileNotFoundError(f"{path}: dataset file not found; make it with `rgg data {path.stem}`")
    if not path.is_file():
        from rgg_ros.cli.data_cmd import generate

        print(f"{path} not found: generating it ({make_command(env, steps, path.parent)})")
        generate(env, steps, DEFAULT_SEED, path.parent, progress=progress)
    return path
