"""Where a command's offline dataset comes from, the same for every command that reads one.

Without --data a command reads the default ``data/<env>.npz`` and generates it when it is absent
(``rgg data <env> --steps <--data-steps> --seed 0``: the same data every time, so nothing is lost by
not committing it). A dataset named with --data must exist: it may hold other data than the default
recipe, so it is never made silently; the error names the ``rgg data`` command that makes it.

``--dataset KIND:LOCATION`` (the product's commands) names it in one of three forms:
``npz:PATH`` (as --data), ``minari:ID`` (a Minari dataset under $MINARI_DATASETS_PATH, offline) or
``d4rl:PATH.hdf5``; a foreign one is converted once into our npz (``rgg_ros.datasets``) and its env
comes from it: --env may be left out, and where given it must agree.
"""
from __future__ import annotations

from pathlib import Path

from rgg_ros.cli.data_cmd import DEFAULT_OUT, DEFAULT_SEED, DEFAULT_STEPS


def add_dataset_arguments(p, what: str = "start/goal pairs", sources: bool = False) -> None:
    """--data and --data-steps; ``sources``: --dataset KIND:LOCATION too (the commands that read
    foreign datasets)."""
    group = p.add_mutually_exclusive_group() if sources else p
    group.add_argument("--data", help=f"dataset .npz for {what} (default {DEFAULT_OUT}/<env>.npz, generated if absent)")
    if sources:
        group.add_argument("--dataset", metavar="KIND:LOCATION",
                           help="the dataset as npz:PATH.npz, minari:ID (a Minari dataset under "
                                "$MINARI_DATASETS_PATH, read offline) or d4rl:PATH.hdf5 (D4RL's layout); its env "
                                "is the default --env")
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


def resolve_dataset(dataset: str, env: str | None = None, progress: bool = True):
    """``--dataset KIND:LOCATION`` as a ``rgg_ros.datasets.imported.ResolvedDataset`` (the npz to
    read, its env, its reference returns); ``env``, where given, must be the dataset's."""
    from rgg_ros.datasets.imported import ResolvedDataset, reference_of
    from rgg_ros.datasets.source import NPZ, parse_source

    source = parse_source(dataset)
    if source.kind == NPZ:
        path = Path(source.location)
        if env is not None:
            path = ensure_dataset(env, path)     # a missing file: the rgg data command that makes it
        elif not path.is_file():
            raise FileNotFoundError(f"{source}: dataset file not found")
        found = npz_env(path)
        if env is not None and found not in (None, env, default_dataset_path(env).stem):
            raise ValueError(f"{source}: the dataset is for {found}, not --env {env}")
        if found is None and env is None:
            raise ValueError(f"{source}: its sidecar names no env; pass --env")
        return ResolvedDataset(path, env or found, source, reference_of(path))
    from rgg_ros.datasets.resolve import resolve_foreign

    return resolve_foreign(source, env, log=print if progress else None)


def npz_env(path: Path) -> str | None:
    """The env our npz at ``path`` is for, from its sidecar (None where it names none)."""
    from rgg_ros.training.train_diffuser import dataset_name
    from sim_bridge.data.dataset_io import read_sidecar

    return dataset_name(read_sidecar(path.with_suffix(".json")))


def env_from_dataset(args) -> str:
    """--env, or the env of --dataset where --env is left out (set on ``args``, so workers see it)."""
    if getattr(args, "env", None) is None:
        if getattr(args, "dataset", None) is None:
            raise ValueError("--env is required unless --dataset names the dataset (and so its env)")
        args.env = resolve_dataset(args.dataset, None, progress=not getattr(args, "no_progress", False)).env
    return args.env


def ensure_dataset(env: str, data: str | Path | None = None, steps: int = DEFAULT_STEPS,
                   progress: bool = True, dataset: str | None = None) -> Path:
    """The dataset path to read: ``dataset`` (``KIND:LOCATION``, converted when foreign) or ``data``
    if given (it must exist), else the default one, generated here when absent."""
    if dataset is not None:
        return resolve_dataset(dataset, env, progress).path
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
